// The view measurer of the MI family (5.2.3): normalized MI with I_N and I_NN (the switching
// and lost rules), the rotation maximizing MI with each at a reduced "control" level (the law,
// 5.23), and the place along the edge from the view's zoom (RegisterMiZoom) towards I_N and I_P.
#pragma once

#include <memory>

#include "libmap/navigation/view_measure.h"

namespace vmap {

std::unique_ptr<ViewMeasurer> MakeMiMeasurer(const NavRoute& route, const NavigatorOptions& options);

}  // namespace vmap
