// The simulated camera: a pinhole with optional radial-tangential distortion (OpenCV model),
// mounted on the robot with its optical axis horizontal, pointing forward, at `height` above the
// floor and `delta` ahead of the rotation centre (the mounting of thesis Fig. 4.4 and (4.6):
// u_c = (-delta omega, 0, v, 0, -omega, 0)). Camera frame: x right, y down, z forward (OpenCV).
// Pixel (0, 0) is the centre of the top-left pixel, as in OpenCV.
#pragma once

#include <Eigen/Geometry>
#include <optional>

#include "libmap/core/types.h"

namespace vmap::sim {

struct CameraMount {
  double height = 0.45;  // m above the floor
  double delta = 0.10;   // m ahead of the robot's rotation centre, on its x axis
};

struct SimCamera {
  Camera intrinsics;
  CameraMount mount;
};

// 640x480, fx = fy = 520, principal point at the image centre, no distortion (a Pike 032C with
// a 4.8 mm lens has about this field of view: 63 deg horizontally).
SimCamera DefaultSimCamera();

// The transform taking world points into the camera frame for a robot at `world_from_base`.
Eigen::Isometry3d CamFromWorld(const Pose2& world_from_base, const CameraMount& mount);

// Pixel of a world point, with distortion when the camera has some; nullopt behind the camera
// (z <= 1 mm). The pixel may lie outside the image.
std::optional<Eigen::Vector2d> ProjectPoint(const SimCamera& camera,
                                            const Eigen::Isometry3d& cam_from_world,
                                            const Eigen::Vector3d& x_in_world);

}  // namespace vmap::sim
