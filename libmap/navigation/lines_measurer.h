// The view measurer of the lines families (6.2.3, 7.2.2): lines matched with I_P, I_N and I_NN
// (two-view and trifocal-verified three-view), for lines + points the corners tracked into the
// view as well; the lines' and points' laws combined by the weighted (7.7) or least-squares
// (7.10) law; the place along the edge by the expansion of near-vertical lines, else corners.
#pragma once

#include <memory>
#include <optional>

#include "libmap/navigation/view_geometry.h"
#include "libmap/navigation/view_measure.h"

namespace vmap {

std::unique_ptr<ViewMeasurer> MakeLinesMeasurer(const NavRoute& route, const NavigatorOptions& options);

// The place along (I_P, I_N) by the lines' expansion: near-vertical lines (|sin| of their angle
// to the image's vertical at most 0.17) seen in I_P, I_N and I_a, their bearings at the principal
// row, every pair's place (AddPairFraction) and their agreement (AgreedFraction). Bearings, not
// abscissae: a rotation of the robot shifts bearings alike. `three`: I_N's lines (key) joined
// with I_P's (other) and the view's (a).
std::optional<double> LinesEdgeFraction(const std::vector<JoinedLine>& three, const DetectedLines& kn,
                                        const DetectedLines& kp, const DetectedLines& a, const NavCamera& camera);

}  // namespace vmap
