// Test helper: three pinhole cameras looking at random 3D segments, projected with each view
// seeing its own portion of every 3D line (as real detectors do). Header-only, tests only.
#pragma once

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "libmap/geometry/trifocal.h"

namespace vmap::testing {

struct SyntheticCamera {
  Eigen::Matrix3d k;
  Eigen::Matrix3d cam_from_world_r;
  Eigen::Vector3d cam_from_world_t;
  Eigen::Vector2d Project(const Eigen::Vector3d& x_in_world) const {
    const Eigen::Vector3d x = cam_from_world_r * x_in_world + cam_from_world_t;
    return (k * x).hnormalized();
  }
  double Depth(const Eigen::Vector3d& x_in_world) const {
    return (cam_from_world_r * x_in_world + cam_from_world_t).z();
  }
};

inline std::array<SyntheticCamera, 3> ThreeCameras() {
  Eigen::Matrix3d k;
  k << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  auto make = [&](double yaw_deg, double pitch_deg, const Eigen::Vector3d& centre) {
    SyntheticCamera c;
    c.k = k;
    c.cam_from_world_r = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
                          Eigen::AngleAxisd(pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                             .toRotationMatrix();
    c.cam_from_world_t = -c.cam_from_world_r * centre;
    return c;
  };
  return {make(0, 0, {0, 0, 0}), make(8, 2, {1.0, 0.3, 0.8}), make(-6, -2, {-0.9, -0.4, 1.6})};
}

// A random 3D segment in front of the cameras whose per-view portions all project inside a
// 640x480 image with at least 30 px length. Returns false when the draw failed (try again).
inline bool RandomTriplet(const std::array<SyntheticCamera, 3>& cams, std::mt19937_64& rng, double noise_px,
                          LineTriplet* out) {
  std::uniform_real_distribution<double> ux(-3, 3), uy(-2, 2), uz(6, 12), ul(0.8, 2.0), u01(0, 1);
  std::normal_distribution<double> noise(0.0, noise_px);
  const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
  const Eigen::Vector3d d = Eigen::Vector3d(u01(rng) - 0.5, u01(rng) - 0.5, u01(rng) - 0.5).normalized();
  const double half = ul(rng);
  for (int v = 0; v < 3; ++v) {
    const double s0 = -1.0 + 0.3 * u01(rng), s1 = 1.0 - 0.3 * u01(rng);
    const Eigen::Vector3d a = p + s0 * half * d, b = p + s1 * half * d;
    if (cams[v].Depth(a) < 1.0 || cams[v].Depth(b) < 1.0) return false;
    Eigen::Vector2d pa = cams[v].Project(a), pb = cams[v].Project(b);
    for (const auto& q : {pa, pb}) {
      if (q.x() < 0 || q.x() > 640 || q.y() < 0 || q.y() > 480) return false;
    }
    if ((pa - pb).norm() < 30) return false;
    if (noise_px > 0) {
      pa += Eigen::Vector2d(noise(rng), noise(rng));
      pb += Eigen::Vector2d(noise(rng), noise(rng));
    }
    out->view[v] = {pa, pb};
  }
  return true;
}

inline LineTriplet DrawTriplet(const std::array<SyntheticCamera, 3>& cams, std::mt19937_64& rng, double noise_px) {
  LineTriplet t;
  while (!RandomTriplet(cams, rng, noise_px, &t)) {
  }
  return t;
}

}  // namespace vmap::testing

namespace vmap::testing {

// Angle (degrees) between the planes back-projected from views 2 and 3 of a triplet: below a few
// degrees the line transfer into view 1 is ill-conditioned for any tensor (the two planes nearly
// coincide), so transfer accuracy is only meaningful above it.
inline double TransferConditioningDeg(const std::array<SyntheticCamera, 3>& cams, const LineTriplet& t) {
  Eigen::Vector3d n[2];
  for (int v = 1; v <= 2; ++v) {
    Eigen::Matrix<double, 3, 4> rt;
    rt << cams[v].cam_from_world_r, cams[v].cam_from_world_t;
    const Eigen::Matrix<double, 3, 4> p = cams[v].k * rt;
    const Eigen::Vector4d plane = p.transpose() * LineOf(t.view[v]);
    n[v - 1] = plane.head<3>().normalized();
  }
  const double c = std::min(1.0, std::abs(n[0].dot(n[1])));
  return std::acos(c) * 180.0 / M_PI;
}

}  // namespace vmap::testing
