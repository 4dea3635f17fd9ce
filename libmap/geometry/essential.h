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

struct EssentialRansacOptions {
  double threshold_px = 1.5;  // Sampson distance threshold, pixels (divided by the mean focal)
  double confidence = 0.999;
  Status Validate() const;
};

struct EssentialRansacResult {
  Eigen::Matrix3d essential = Eigen::Matrix3d::Zero();  // x_b^T E x_a = 0, normalized coords (2.13)
  std::vector<uint8_t> inlier_mask;                     // one entry per correspondence
  int num_inliers = 0;
};

// `a` and `b` are corresponding pixel points in two images of the same camera. FailedPrecondition
// with fewer than 5 correspondences or when no model is found; InvalidArgument when the sizes
// differ or the camera has no focal length.
StatusOr<EssentialRansacResult> EstimateEssentialRansac(const std::vector<cv::Point2f>& a,
                                                        const std::vector<cv::Point2f>& b,
                                                        const Camera& camera,
                                                        const EssentialRansacOptions& options = {});

}  // namespace vmap
