// The pure geometry the view measurers share: three-view line matches, the expansion of a
// pattern between two views, and the place along an edge from the expansion of pairs of
// features (lines' bearings, corners' azimuths and elevations) or from MI's zoom.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "libmap/features/lines.h"

namespace vmap {

// A key image's line matched into two other views: (key line, other view's, current view's).
struct JoinedLine {
  int key = -1, other = -1, a = -1;
};
// Joins matches of a key image's lines into another view (`key_to_other`) and into the current
// one (`key_to_a`); both sorted by their `a` (MatchLines' order).
std::vector<JoinedLine> JoinLineMatches(const std::vector<LineMatch>& key_to_other, const std::vector<LineMatch>& key_to_a);
// Three-view lines verified by the trifocal tensor with RANSAC (6.2.1); below 13 triplets the
// tensor cannot be estimated and the chained triplets count unverified (as in key selection).
std::vector<JoinedLine> VerifyThreeView(const std::vector<JoinedLine>& j, const DetectedLines& key,
                                        const DetectedLines& other, const DetectedLines& a);

// How much larger the inliers' pattern is in the second view than in the first: the median, over
// pairs of inliers (each with the ones a third and a half of the list away, 20 px apart at
// least), of their distance ratio; 0 below 4 inliers or 8 pairs. Driving forward the view
// expands; a rotation hardly changes it, a sideways step neither.
double PatternExpansion(const std::vector<cv::Point2f>& first_px, const std::vector<cv::Point2f>& second_px,
                        const std::vector<uint8_t>& mask);

// The place along the edge (I_P, I_N) from one pair of features seen in I_P, I_N and I_a, d_*
// their bearing differences: two features at depth Z lie D / Z apart, so 1/d falls linearly as
// the camera drives towards them and (1/d_P - 1/d_a) / (1/d_P - 1/d_N) is the fraction of the
// edge driven. Appended to `f` where the pair is in the same order in all three views,
// kPairMinDistance apart in each and expanding by kPairMinExpansion at least from I_P to I_N.
inline constexpr double kPairMinDistance = 0.02;   // rad (normalized units: about 10 px)
inline constexpr double kPairMinExpansion = 0.02;  // |d_N / d_P - 1|
void AddPairFraction(double dp, double dn, double da, std::vector<double>& f);
// The median of the pairs' places; nullopt below 8 pairs or when they disagree (median absolute
// deviation over 0.2: an edge of a turn, a few features mismatched). Reorders `f`.
std::optional<double> AgreedFraction(std::vector<double>& f);

// MI's place along the edge from the view's zoom towards I_N (z_aN) and the edge's own (z_PN):
// facing a plane at depth Z_N from I_N, z_aN = 1 + (L - x) / Z_N and z_PN = 1 + L / Z_N, so
// x / L = 1 - (z_aN - 1) / (z_PN - 1).
inline double MiEdgeFraction(double z_an, double z_pn) { return 1 - (z_an - 1) / (z_pn - 1); }
// The same from the view's zoom towards I_P (z_aP = Z_a / Z_P) and towards I_N (z_aN = Z_a /
// Z_N): x / L = (1 / z_aP - 1) / (1 / z_aP - 1 / z_aN). nullopt where the two hardly differ.
std::optional<double> MiEdgeFractionBothKeys(double z_ap, double z_an);

}  // namespace vmap
