// Outlier rejection of two-view point correspondences with the 5-point essential matrix [Nis04]
// and RANSAC (thesis 2.1.3.1, 2.1.3.4 a, ch. 7).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"

namespace vmap {

// Pixel coordinates -> normalized coordinates K^-1 x with the camera's lens distortion removed.
std::vector<cv::Point2d> NormalizePoints(const std::vector<cv::Point2f>& pixels, const Camera& camera);

// Where pixels of an image land in the image of the same camera turned by `angle` rad about its
// vertical (y) axis, to the left for angle > 0 (a bearing right of the optical axis grows by
// angle): each pixel's ray with the lens distortion removed, turned, projected back through it.
// A pixel the turn takes behind the camera, or nearly beside it, stays where it was.
std::vector<cv::Point2f> TurnPixelsAboutVertical(const std::vector<cv::Point2f>& pixels, double angle,
                                                const Camera& camera);

// The bearing (rad, right of the optical axis) of the pixel `dx` to the right of the principal
// point, through the lens model: the rotation about the vertical that moves the image's centre
// by dx.
double BearingOfShift(double dx, const Camera& camera);

struct EssentialRansacOptions {
  double threshold_px = 1.5;  // Sampson distance threshold, pixels (divided by the mean focal)
  double confidence = 0.999;
  // OpenCV's USAC framework (cv::USAC_FAST: local optimization of the best model, its own seeded
  // generator) instead of the classic cv::RANSAC, whose 5-point solver finds the roots of a
  // degree-10 polynomial iteratively and costs about 0.2 ms per sample: on the lines+points
  // benchmark's tracks (95 correspondences, 84 % inliers on average) a call took 8.95 ms on
  // average and up to 186 ms (690 samples at 40 % inliers) against 1.74 ms with USAC, and
  // Navigator::Step 28.6 -> 19.8 ms of CPU per frame. Either way the inliers are the
  // correspondences within `threshold_px` of the estimate by the Sampson distance.
  bool usac = true;
  Status Validate() const;
};

struct EssentialRansacResult {
  Eigen::Matrix3d essential = Eigen::Matrix3d::Zero();  // x_b^T E x_a = 0, normalized coords (2.13)
  std::vector<uint8_t> inlier_mask;                     // one entry per correspondence
  int num_inliers = 0;
};

// OpenCV's RANSAC estimators (cv::findEssentialMat) draw their samples from cv::theRNG(), the
// thread's global generator, so a result depended on every random draw made before it in the
// thread (the same simulator run gave 8 cm or 91 cm lateral error depending on whether the teach
// map had just been recorded in the process). While an object of this class lives, the
// generator starts from a fixed state: the estimate depends on its inputs only. The previous
// state is restored at the end of the scope.
class ScopedOpenCvRngSeed {
 public:
  explicit ScopedOpenCvRngSeed(uint64_t seed = 0x5eed5eedULL);
  ~ScopedOpenCvRngSeed();
  ScopedOpenCvRngSeed(const ScopedOpenCvRngSeed&) = delete;
  ScopedOpenCvRngSeed& operator=(const ScopedOpenCvRngSeed&) = delete;

 private:
  uint64_t saved_;
};

// The Sampson distance of the correspondence (xa, xb), normalized coordinates (NormalizePoints),
// to the epipolar geometry x_b^T e x_a = 0, in normalized units (times the focal length: about
// pixels); infinity where e leaves it undefined (both epipolar lines degenerate).
double SampsonDistance(const Eigen::Matrix3d& e, const cv::Point2d& xa, const cv::Point2d& xb);

// `a` and `b` are corresponding pixel points in two images of the same camera. The same inputs
// always give the same result (ScopedOpenCvRngSeed). FailedPrecondition
// with fewer than 5 correspondences or when no model is found; InvalidArgument when the sizes
// differ or the camera has no focal length.
StatusOr<EssentialRansacResult> EstimateEssentialRansac(const std::vector<cv::Point2f>& a,
                                                        const std::vector<cv::Point2f>& b,
                                                        const Camera& camera,
                                                        const EssentialRansacOptions& options = {});

}  // namespace vmap
