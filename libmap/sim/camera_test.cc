#include "libmap/sim/camera.h"

#include <gtest/gtest.h>

#include <numbers>
#include <opencv2/calib3d.hpp>
#include <vector>

namespace vmap::sim {
namespace {

TEST(SimCamera, KnownPointProjectsToExpectedPixel) {
  const SimCamera cam = DefaultSimCamera();  // fx = fy = 520, c = (319.5, 239.5), h 0.45, delta 0.1
  // Robot at (1, 2) facing +y: the camera centre is at (1, 2.1, 0.45), its right is +x.
  const Pose2 robot{1.0, 2.0, std::numbers::pi / 2};
  const Eigen::Isometry3d cam_from_world = CamFromWorld(robot, cam.mount);
  // 2 m ahead, 0.3 m right, 0.2 m below the optical centre: (0.3, 0.2, 2.0) in the camera frame.
  const Eigen::Vector3d x_in_world(1.3, 4.1, 0.25);
  const Eigen::Vector3d x_in_cam = cam_from_world * x_in_world;
  EXPECT_NEAR(x_in_cam.x(), 0.3, 1e-12);
  EXPECT_NEAR(x_in_cam.y(), 0.2, 1e-12);
  EXPECT_NEAR(x_in_cam.z(), 2.0, 1e-12);
  const auto px = ProjectPoint(cam, cam_from_world, x_in_world);
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR(px->x(), 520 * 0.15 + 319.5, 1e-9);
  EXPECT_NEAR(px->y(), 520 * 0.1 + 239.5, 1e-9);
  // Behind the camera: no pixel.
  EXPECT_FALSE(ProjectPoint(cam, cam_from_world, Eigen::Vector3d(1.0, 1.0, 0.45)).has_value());
}

TEST(SimCamera, RotationCentreOffsetFollowsEq46) {
  // Turning in place moves the camera centre sideways by delta * omega (4.6): after a small
  // rotation d theta, the centre moved by delta * d theta along the robot's left (-x_cam).
  const CameraMount mount{0.45, 0.1};
  const double dth = 1e-6;
  const Eigen::Vector3d c0 = CamFromWorld({0, 0, 0}, mount).inverse().translation();
  const Eigen::Isometry3d cam1_from_world = CamFromWorld({0, 0, dth}, mount);
  const Eigen::Vector3d c1_in_cam0 =
      CamFromWorld({0, 0, 0}, mount) * cam1_from_world.inverse().translation();
  EXPECT_NEAR(c1_in_cam0.x() / dth, -0.1, 1e-6);  // v_cx = -delta omega
  EXPECT_NEAR(c1_in_cam0.z() / dth, 0.0, 1e-6);   // v_cz = v = 0
  EXPECT_NEAR((c0 - Eigen::Vector3d(0.1, 0, 0.45)).norm(), 0.0, 1e-12);
}

TEST(SimCamera, DistortionMatchesOpenCv) {
  SimCamera cam = DefaultSimCamera();
  cam.intrinsics.distortion = {-0.25, 0.08, 0.001, -0.0005, 0.0};
  const Pose2 robot{0, 0, 0};
  const Eigen::Isometry3d cam_from_world = CamFromWorld(robot, cam.mount);
  std::vector<cv::Point3d> pts_cam;
  std::vector<Eigen::Vector3d> pts_world;
  for (double y : {-0.8, 0.0, 0.7}) {
    for (double z : {-0.5, 0.3, 0.9}) {
      pts_world.emplace_back(3.0, y, 0.45 + z);
      const Eigen::Vector3d c = cam_from_world * pts_world.back();
      pts_cam.emplace_back(c.x(), c.y(), c.z());
    }
  }
  const cv::Mat k = (cv::Mat_<double>(3, 3) << 520, 0, 319.5, 0, 520, 239.5, 0, 0, 1);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(pts_cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, cam.intrinsics.distortion,
                    expected);
  for (size_t i = 0; i < pts_world.size(); ++i) {
    const auto px = ProjectPoint(cam, cam_from_world, pts_world[i]);
    ASSERT_TRUE(px.has_value());
    EXPECT_NEAR(px->x(), expected[i].x, 1e-6);
    EXPECT_NEAR(px->y(), expected[i].y, 1e-6);
  }
}

}  // namespace
}  // namespace vmap::sim
