#include "libmap/geometry/essential.h"

#include <cmath>
#include <limits>
#include <string>

#include <opencv2/calib3d.hpp>

namespace vmap {

ScopedOpenCvRngSeed::ScopedOpenCvRngSeed(uint64_t seed) : saved_(cv::theRNG().state) { cv::theRNG().state = seed; }

ScopedOpenCvRngSeed::~ScopedOpenCvRngSeed() { cv::theRNG().state = saved_; }

std::vector<cv::Point2d> NormalizePoints(const std::vector<cv::Point2f>& pixels, const Camera& camera) {
  std::vector<cv::Point2d> out;
  if (pixels.empty()) return out;
  const cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  std::vector<cv::Point2d> in(pixels.begin(), pixels.end());
  if (camera.distortion.empty()) {
    cv::undistortPoints(in, out, k, camera.distortion);
    return out;
  }
  // OpenCV's default of 5 fixed-point iterations leaves a wide lens's image corners off: with
  // k1 = -0.29, k2 = 0.08 (about the desk sequence's camera) 0.1 px at a normalized radius of 0.8
  // and 0.43 px at 1.0; that camera's image corners are at 1.03-1.09. Iterated to convergence.
  const cv::TermCriteria converged(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12);
  cv::undistortPoints(in, out, k, camera.distortion, cv::noArray(), cv::noArray(), converged);
  return out;
}

std::vector<cv::Point2f> TurnPixelsAboutVertical(const std::vector<cv::Point2f>& pixels, double angle,
                                                const Camera& camera) {
  std::vector<cv::Point2f> out = pixels;
  if (pixels.empty()) return out;
  const double ca = std::cos(angle), sa = std::sin(angle);
  const std::vector<cv::Point2d> rays = NormalizePoints(pixels, camera);
  std::vector<cv::Point3d> turned;
  std::vector<size_t> which;
  turned.reserve(rays.size());
  for (size_t i = 0; i < rays.size(); ++i) {
    const double depth = ca - rays[i].x * sa;
    if (!(depth > 0.1)) continue;
    turned.emplace_back((rays[i].x * ca + sa) / depth, rays[i].y / depth, 1.0);
    which.push_back(i);
  }
  if (turned.empty()) return out;
  const cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  std::vector<cv::Point2d> px;
  cv::projectPoints(turned, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, camera.distortion, px);
  for (size_t j = 0; j < which.size(); ++j) out[which[j]] = cv::Point2f(float(px[j].x), float(px[j].y));
  return out;
}

double BearingOfShift(double dx, const Camera& camera) {
  const std::vector<cv::Point2d> ray = NormalizePoints({cv::Point2f(float(camera.cx + dx), float(camera.cy))}, camera);
  return std::atan(ray[0].x);
}

Status EssentialRansacOptions::Validate() const {
  if (!(threshold_px > 0.0)) return InvalidArgument("essential RANSAC: threshold_px must be positive");
  if (!(confidence > 0.0 && confidence < 1.0)) {
    return InvalidArgument("essential RANSAC: confidence must be in (0, 1)");
  }
  return Status::Ok();
}

double SampsonDistance(const Eigen::Matrix3d& e, const cv::Point2d& xa, const cv::Point2d& xb) {
  const Eigen::Vector3d a(xa.x, xa.y, 1.0), b(xb.x, xb.y, 1.0);
  const Eigen::Vector3d ea = e * a, eb = e.transpose() * b;
  const double d = ea.x() * ea.x() + ea.y() * ea.y() + eb.x() * eb.x() + eb.y() * eb.y();
  if (!(d > 0)) return std::numeric_limits<double>::infinity();
  return std::abs(b.dot(ea)) / std::sqrt(d);
}

StatusOr<EssentialRansacResult> EstimateEssentialRansac(const std::vector<cv::Point2f>& a,
                                                        const std::vector<cv::Point2f>& b,
                                                        const Camera& camera,
                                                        const EssentialRansacOptions& options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  if (a.size() != b.size()) {
    return InvalidArgument("essential RANSAC: " + std::to_string(a.size()) + " points against " +
                           std::to_string(b.size()));
  }
  if (!(camera.fx > 0.0 && camera.fy > 0.0)) {
    return InvalidArgument("essential RANSAC: the camera has no focal length");
  }
  if (a.size() < 5) {
    return FailedPrecondition("essential RANSAC needs at least 5 correspondences, got " + std::to_string(a.size()));
  }
  const std::vector<cv::Point2d> na = NormalizePoints(a, camera);
  const std::vector<cv::Point2d> nb = NormalizePoints(b, camera);
  const double focal = 0.5 * (camera.fx + camera.fy);
  cv::Mat mask;
  const ScopedOpenCvRngSeed seeded;
  // Normalized coordinates: identity intrinsics, threshold scaled from pixels.
  cv::Mat e;
  try {
    e = cv::findEssentialMat(na, nb, 1.0, cv::Point2d(0, 0), options.usac ? cv::USAC_FAST : cv::RANSAC,
                             options.confidence, options.threshold_px / focal, 1000, mask);
  } catch (const cv::Exception& x) {
    return FailedPrecondition("essential RANSAC on " + std::to_string(a.size()) + " correspondences: " + x.what());
  }
  if (e.rows < 3 || e.cols != 3 || mask.empty()) {
    return FailedPrecondition("essential RANSAC: no essential matrix fits " + std::to_string(a.size()) +
                              " correspondences");
  }
  EssentialRansacResult result;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) result.essential(r, c) = e.at<double>(r, c);  // first solution
  }
  // The inliers are the correspondences within the threshold of the estimate by the Sampson
  // distance, whichever sampler found it (USAC's own mask is stricter: 79 inliers of 95 where
  // RANSAC's held 83 and this test 81, on the lines+points benchmark's tracks).
  const double thr = options.threshold_px / focal;
  result.inlier_mask.assign(a.size(), 0);
  for (size_t i = 0; i < a.size(); ++i) {
    if (SampsonDistance(result.essential, na[i], nb[i]) <= thr) {
      result.inlier_mask[i] = 1;
      ++result.num_inliers;
    }
  }
  return result;
}

}  // namespace vmap
