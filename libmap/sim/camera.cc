#include "libmap/sim/camera.h"

#include <cmath>

namespace vmap::sim {

SimCamera DefaultSimCamera() {
  SimCamera c;
  c.intrinsics.width = 640;
  c.intrinsics.height = 480;
  c.intrinsics.fx = c.intrinsics.fy = 520.0;
  c.intrinsics.cx = 319.5;
  c.intrinsics.cy = 239.5;
  c.intrinsics.name = "vmap-sim";
  return c;
}

Eigen::Isometry3d CamFromWorld(const Pose2& p, const CameraMount& mount) {
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  Eigen::Matrix3d r;
  r << s, -c, 0,  // camera x: the robot's right
      0, 0, -1,   // camera y: down
      c, s, 0;    // camera z: the robot's forward direction
  const Eigen::Vector3d centre(p.x + mount.delta * c, p.y + mount.delta * s, mount.height);
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
  cam_from_world.linear() = r;
  cam_from_world.translation() = -r * centre;
  return cam_from_world;
}

std::optional<Eigen::Vector2d> ProjectPoint(const SimCamera& camera,
                                            const Eigen::Isometry3d& cam_from_world,
                                            const Eigen::Vector3d& x_in_world) {
  const Eigen::Vector3d x = cam_from_world * x_in_world;
  if (x.z() <= 1e-3) return std::nullopt;
  double xn = x.x() / x.z(), yn = x.y() / x.z();
  const auto& d = camera.intrinsics.distortion;
  if (!d.empty()) {
    const auto k = [&](size_t i) { return i < d.size() ? d[i] : 0.0; };
    const double r2 = xn * xn + yn * yn, r4 = r2 * r2, r6 = r4 * r2;
    const double radial =
        (1 + k(0) * r2 + k(1) * r4 + k(4) * r6) / (1 + k(5) * r2 + k(6) * r4 + k(7) * r6);
    const double p1 = k(2), p2 = k(3);
    const double xd = xn * radial + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn * xn);
    const double yd = yn * radial + p1 * (r2 + 2 * yn * yn) + 2 * p2 * xn * yn;
    xn = xd;
    yn = yd;
  }
  const Camera& k = camera.intrinsics;
  return Eigen::Vector2d(k.fx * xn + k.cx, k.fy * yn + k.cy);
}

}  // namespace vmap::sim
