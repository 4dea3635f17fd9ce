// The trifocal tensor of three views estimated from line correspondences (thesis 2.1.3.3-2.1.3.4,
// eqs. 2.19-2.22; Hartley & Zisserman ch. 15-16): the geometric check of three-view line matches
// (thesis ch. 6 and 7).
//
// Convention: view 1 is the reference. For corresponding lines l <-> l' <-> l'' (views 1, 2, 3)
//   l_i = l'^T T_i l''   (2.19),  i = 1..3,
// up to scale. The tensor is expressed in the coordinates of the segments given to the estimator
// (pixels in vmap), so transferred lines are in those coordinates too.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "libmap/core/status.h"
#include "libmap/geometry/line2.h"

namespace vmap {

// One line seen in the three views (segments, pixel coordinates of each image).
struct LineTriplet {
  std::array<LineSegment2, 3> view;
};

struct TrifocalTensor {
  std::array<Eigen::Matrix3d, 3> t = {Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(),
                                      Eigen::Matrix3d::Zero()};

  // The line of view `target` (0, 1 or 2) predicted from the lines of the two other views
  // (given in view order, e.g. for target 1: lines of views 0 and 2). Any scale; zero when the
  // configuration is degenerate (the 3D line through the baseline).
  Eigen::Vector3d Transfer(int target, const Eigen::Vector3d& first, const Eigen::Vector3d& second) const;
};

// Geometric error of a triplet (pixels): the Sampson (first-order) approximation of the smallest
// displacement of the six endpoints that makes the three segments consistent with the tensor
// (thesis 2.1.3.4 b). Infinity for degenerate configurations.
double TrifocalLineError(const TrifocalTensor& tensor, const LineTriplet& triplet);

// Linear estimate (2.21-2.22) from >= 13 triplets: endpoints normalized per view ([Har97]:
// centroid at the origin, mean distance sqrt(2)), 2 independent equations per triplet (both
// endpoints of view 1 on the line transferred from views 2 and 3) stacked in A t = 0, t = right singular vector of the smallest singular value, then de-normalized.
// InvalidArgument with fewer than 13 triplets or degenerate segments.
// With `prior` (a previous estimate, e.g. from a subset), each equation is weighted by the inverse
// of its Sampson standard deviation under the prior: an iteratively reweighted step towards the
// geometric-error fit.
StatusOr<TrifocalTensor> EstimateTrifocalLinear(std::span<const LineTriplet> triplets,
                                                const TrifocalTensor* prior = nullptr);

struct TrifocalRansacOptions {
  double threshold_px = 2.0;    // inlier when TrifocalLineError <= threshold (about 4 sigma of 0.5 px endpoints)
  int max_iterations = 20000;   // upper bound; usually stops earlier (2.20)
  double confidence = 0.999;    // p of (2.20)
  int refinement_rounds = 3;    // re-estimate on the inliers, re-classify
  uint64_t seed = 42;           // the random generator is local to each call

  Status Validate() const;
};

struct TrifocalRansacResult {
  TrifocalTensor tensor;
  std::vector<int> inliers;     // indices into the input, ascending
  int iterations = 0;           // random samples drawn
};

// RANSAC over minimal samples of 13 triplets, scored by TrifocalLineError. FailedPrecondition when
// fewer than 13 triplets are given or no sample reaches 13 inliers.
StatusOr<TrifocalRansacResult> EstimateTrifocalRansac(std::span<const LineTriplet> triplets,
                                                      const TrifocalRansacOptions& options = {});

}  // namespace vmap
