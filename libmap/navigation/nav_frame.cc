#include "libmap/navigation/nav_frame.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "libmap/geometry/essential.h"

namespace vmap {

StatusOr<NavFrame> PrepareFrame(const NavRoute& route, LineDetector* detector, const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    return InvalidArgument("navigation needs an 8-bit gray or BGR image");
  }
  if (image.cols != route.camera.width || image.rows != route.camera.height) {
    return InvalidArgument("image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + ", the route's camera " +
                           std::to_string(route.camera.width) + "x" + std::to_string(route.camera.height));
  }
  NavFrame c;
  if (image.channels() == 3) {
    cv::cvtColor(image, c.gray, cv::COLOR_BGR2GRAY);
  } else {
    c.gray = image;
  }
  if (route.family == KeyFamily::kMi) {
    if (route.mi_downscale == 1) {
      c.mi_score = c.gray;
    } else {
      cv::resize(c.gray, c.mi_score, cv::Size(), 1.0 / route.mi_downscale, 1.0 / route.mi_downscale, cv::INTER_AREA);
    }
    c.mi_image = c.mi_score;
    if (route.mi_gain_normalized) {
      VMAP_ASSIGN_OR_RETURN(c.mi_image, NormalizeMiGain(c.mi_score));
    }
    VMAP_ASSIGN_OR_RETURN(c.mi_self, MutualInformation(c.mi_image, c.mi_image));
    if (!route.mi_gain_normalized) c.mi_score_self = c.mi_self;
    return c;
  }
  if (!detector) return InvalidArgument("the lines families need a line detector");
  VMAP_ASSIGN_OR_RETURN(c.lines, detector->Detect(c.gray));
  if (route.family == KeyFamily::kLinesPoints) c.tracking = PrepareCurrentTracking(c.gray);
  return c;
}

NavCamera::NavCamera(const Camera& camera)
    : camera_(camera),
      distorted_(!camera.distortion.empty() &&
                 std::any_of(camera.distortion.begin(), camera.distortion.end(), [](double d) { return d != 0; })) {}

Eigen::Vector2d NavCamera::Normalize(const Eigen::Vector2d& px) const {
  if (!distorted_) return {(px.x() - camera_.cx) / camera_.fx, (px.y() - camera_.cy) / camera_.fy};
  const auto n = NormalizePoints({cv::Point2f(float(px.x()), float(px.y()))}, camera_);
  return {n[0].x, n[0].y};
}

Camera ReducedCamera(const Camera& camera, int downscale) {
  Camera k = camera;
  const double s = 1.0 / downscale;
  k.width = int(std::lround(k.width * s));
  k.height = int(std::lround(k.height * s));
  k.fx *= s;
  k.fy *= s;
  k.cx = (k.cx + 0.5) * s - 0.5;
  k.cy = (k.cy + 0.5) * s - 0.5;
  k.distortion.clear();
  return k;
}

MiRegistrationOptions NavRegistrationOptions(bool coarse) {
  MiRegistrationOptions r;
  r.levels = coarse ? 2 : 3;
  r.max_iterations_per_level = coarse ? 4 : 10;
  r.tolerance_px = 0.05;
  return r;
}

}  // namespace vmap
