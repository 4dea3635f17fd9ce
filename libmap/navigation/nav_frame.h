// A camera frame prepared once for every comparison the navigator makes with it (lines, the
// corners' tracking pyramid, MI's reduced images), and the route camera's normalization
// (pixels to K^-1 x with the lens model).
#pragma once

#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/features/lines.h"
#include "libmap/mapping/trackers.h"
#include "libmap/navigation/control.h"
#include "libmap/navigation/nav_route.h"
#include "libmap/similarity/mutual_information.h"

namespace vmap {

struct NavFrame {
  cv::Mat gray;
  DetectedLines lines;                     // lines families
  std::optional<TrackingImage> tracking;   // lines + points
  // MI: the reduced image (mi_image: through NormalizeMiGain where the route's are) and its
  // self-MI; mi_score the reduced image as it is, for initial localization (see
  // NavRouteOptions::mi_gain_normalize), and its self-MI.
  cv::Mat mi_image, mi_score;
  double mi_self = 0;
  mutable double mi_score_self = -1;  // < 0: not computed yet (the localizer computes it)
};

// InvalidArgument for an image that is not 8-bit gray or BGR of the route camera's size.
// `detector` is used by the lines families (may be null for MI).
StatusOr<NavFrame> PrepareFrame(const NavRoute& route, LineDetector* detector, const cv::Mat& image);

// The route camera's pixels in normalized coordinates (K^-1 x, the lens model where it has one).
class NavCamera {
 public:
  explicit NavCamera(const Camera& camera);
  Eigen::Vector2d Normalize(const Eigen::Vector2d& px) const;
  double NormalizeX(const cv::Point2f& px) const { return Normalize({px.x, px.y}).x(); }
  PolarLine Polar(const LineSegment2& s) const { return PolarLine::FromPoints(Normalize(s.start), Normalize(s.end)); }
  const Camera& camera() const { return camera_; }

 private:
  Camera camera_;
  bool distorted_;
};

// The camera of images reduced by `downscale` (pixel centres kept), without lens distortion.
Camera ReducedCamera(const Camera& camera, int downscale);

// MI registration as the navigator runs it: `coarse` for the per-frame terms, fine for scoring.
MiRegistrationOptions NavRegistrationOptions(bool coarse);

}  // namespace vmap
