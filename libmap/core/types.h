// Plain value types shared by every module: strong ids of stored records, planar poses and the
// pinhole camera model. Ids are database row ids (persistent); they are never dense indices.
#pragma once

#include <compare>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vmap {

#define VMAP_DEFINE_ID(Name)                                        \
  struct Name {                                                     \
    int64_t value = 0;                                              \
    friend auto operator<=>(const Name&, const Name&) = default;    \
  }

VMAP_DEFINE_ID(CameraId);
VMAP_DEFINE_ID(SequenceId);
VMAP_DEFINE_ID(FrameId);
VMAP_DEFINE_ID(KeyId);
VMAP_DEFINE_ID(EdgeId);
VMAP_DEFINE_ID(RouteId);
#undef VMAP_DEFINE_ID

// A robot pose in the plane of the odometry frame: metres and radians (counter-clockwise).
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
  friend bool operator==(const Pose2&, const Pose2&) = default;
};

// Pinhole camera with optional lens distortion (OpenCV's radial-tangential coefficients
// k1 k2 p1 p2 [k3 [k4 k5 k6]], the ROS "plumb_bob" model).
struct Camera {
  int width = 0;   // pixels
  int height = 0;  // pixels
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // pixels
  std::vector<double> distortion;                  // 0, 4, 5 or 8 coefficients
  std::string name;                                // free text, may be empty

  friend bool operator==(const Camera&, const Camera&) = default;
};

}  // namespace vmap
