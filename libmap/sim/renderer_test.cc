#include "libmap/sim/renderer.h"

#include <cmath>
#include <numbers>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "libmap/core/image_io.h"

namespace vmap::sim {
namespace {

// A dark 10 x 4 m room with a white square decal (0.2 m) centred at (5, 0.2, 1.0) on the wall
// x = ... : the east wall is x = 10; the decal sits on it at y = 2, z = 1.
const char* kTestWorld = R"(name: render-test
ambient: 1.0
materials:
  black: {type: plain, color: [10, 10, 10], variation: 0}
  white: {type: plain, color: [250, 250, 250], variation: 0}
  grey: {type: plain, color: [128, 128, 128], variation: 0}
areas:
  - {min: [0, 0], max: [10, 4], floor: black, ceiling: black}
walls:
  - {name: w, polyline: [[0, 0], [10, 0], [10, 4], [0, 4]], closed: true, material: black, skirting: 0}
decals:
  - {wall: w.1, at: 2.0, bottom: 0.9, width: 0.2, height: 0.2, material: white}
paths:
  - {name: p, waypoints: [[1, 2], [9, 2]]}
)";

World TestWorld(const std::string& extra = "") {
  auto w = ParseWorld(std::string(kTestWorld) + extra, "render-test.yaml", ".");
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

FrameEffects Clean() {
  FrameEffects fx;
  fx.noise_sigma = 0;
  return fx;
}

TEST(Renderer, DecalAppearsWhereTheCameraProjectsIt) {
  const World world = TestWorld();
  Renderer r(world, DefaultSimCamera());
  // Robot at (4, 1.7) facing +x, turned a little: the decal centre (10, 2, 1) is off-centre.
  const Pose2 robot{4.0, 1.7, 0.05};
  const cv::Mat img = r.Render(robot, 0.0, Clean());
  ASSERT_EQ(img.type(), CV_8UC1);
  ASSERT_EQ(img.cols, 640);
  ASSERT_EQ(img.rows, 480);
  cv::Mat mask = img > 128;
  const cv::Moments m = cv::moments(mask, true);
  ASSERT_GT(m.m00, 50);
  const auto px = ProjectPoint(r.camera(), CamFromWorld(robot, r.camera().mount), Eigen::Vector3d(10 - 0.005, 2, 1));
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR(m.m10 / m.m00, px->x(), 0.5);
  EXPECT_NEAR(m.m01 / m.m00, px->y(), 0.5);
  // The corners of the decal give its size: 0.2 m at the decal's depth.
  const double z = (CamFromWorld(robot, r.camera().mount) * Eigen::Vector3d(10, 2, 1)).z();
  EXPECT_NEAR(std::sqrt(m.m00), 520 * 0.2 / z, 2.0);
}

TEST(Renderer, DepthBufferHoldsInverseDepthAndNearerBoxesHide) {
  const World world = TestWorld("boxes:\n  - {center: [7, 2], size: [0.4, 0.4, 2.0], material: grey}\n");
  Renderer r(world, DefaultSimCamera());
  const cv::Mat img = r.Render({1.0, 2.0, 0.0}, 0.0, Clean());
  // The centre pixel looks at the box's near face at x = 6.8 from the camera at x = 1.1.
  const size_t centre = 240 * 640 + 320;
  EXPECT_NEAR(1.0 / r.inverse_depth()[centre], 6.8 - 1.1, 1e-3);
  // The box hides the white decal behind it and is drawn grey (128 at light 1).
  EXPECT_NEAR(img.at<uint8_t>(240, 320), 128, 2);
  EXPECT_EQ(cv::countNonZero(img > 200), 0);
}

TEST(Renderer, SameSeedSameBytesOtherSeedOtherBytes) {
  const World world = [] {
    auto w = LoadWorld(std::string(VMAP_SOURCE_DIR) + "/data/worlds/room.yaml");
    EXPECT_TRUE(w.ok()) << w.status().ToString();
    return std::move(w).value();
  }();
  FrameEffects fx;
  fx.seed = 7;
  fx.frame = 3;
  fx.omega = 0.4;
  fx.exposure = 0.02;
  fx.color = true;
  const Pose2 pose{2.0, 1.5, 0.3};
  Renderer a(world, DefaultSimCamera()), b(world, DefaultSimCamera());
  auto png_a = EncodePng(a.Render(pose, 1.0, fx));
  b.Render({5, 4, 2}, 3.0, fx);  // a different earlier frame must not matter
  auto png_b = EncodePng(b.Render(pose, 1.0, fx));
  ASSERT_TRUE(png_a.ok() && png_b.ok());
  EXPECT_EQ(*png_a, *png_b);
  fx.seed = 8;
  auto png_c = EncodePng(b.Render(pose, 1.0, fx));
  ASSERT_TRUE(png_c.ok());
  EXPECT_NE(*png_a, *png_c);
}

TEST(Renderer, LightGainDeadBulbAndNoise) {
  const std::string lit =
      "lights:\n  - {name: l1, at: [2, 2], intensity: 0.8}\n  - {name: l2, at: [8, 2], intensity: 0.8}\n";
  // A grey mat on the black floor, lit by two bulbs.
  World grey = TestWorld(lit + "boxes:\n  - {center: [5, 2], size: [8, 3.6, 0.01], material: grey}\n");
  grey.ambient = 0.3;
  Renderer g(grey, DefaultSimCamera());
  const Pose2 pose{1.0, 2.0, 0.0};
  const cv::Mat both = g.Render(pose, 0.0, Clean());
  grey.bulbs[1].dead_from = 5.0;  // dies at 5 s
  const cv::Mat before = g.Render(pose, 4.9, Clean());
  const cv::Mat after = g.Render(pose, 5.0, Clean());
  EXPECT_EQ(cv::norm(both, before, cv::NORM_INF), 0.0);
  // Rows 270-285 see the mat 4.9 to 7.9 m ahead, under the far bulb.
  const cv::Rect far_floor(200, 270, 240, 15);
  EXPECT_LT(cv::mean(after(far_floor))[0], cv::mean(before(far_floor))[0] - 10);

  FrameEffects half = Clean();
  half.gain = 0.5;
  const cv::Mat dim = g.Render(pose, 0.0, half);
  EXPECT_NEAR(cv::mean(dim)[0], 0.5 * cv::mean(both)[0], 1.0);

  FrameEffects noisy = Clean();
  noisy.noise_sigma = 3.0;
  const cv::Mat n = g.Render(pose, 0.0, noisy);
  const cv::Rect mat(100, 300, 440, 150);  // grey mat: no clipping at 0 or 255
  cv::Mat diff;
  cv::subtract(n(mat), both(mat), diff, cv::noArray(), CV_32F);
  cv::Scalar mean, sd;
  cv::meanStdDev(diff, mean, sd);
  EXPECT_NEAR(mean[0], 0.0, 0.2);
  EXPECT_NEAR(sd[0], 3.0, 0.4);
}

TEST(Renderer, ColourAndMotionBlur) {
  auto w = LoadWorld(std::string(VMAP_SOURCE_DIR) + "/data/worlds/room.yaml");
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  Renderer r(*w, DefaultSimCamera());
  FrameEffects fx = Clean();
  fx.color = true;
  const Pose2 pose{1.5, 1.2, 0.0};
  const cv::Mat colour = r.Render(pose, 0.0, fx);
  EXPECT_EQ(colour.type(), CV_8UC3);
  fx.color = false;
  const cv::Mat sharp = r.Render(pose, 0.0, fx);
  fx.omega = 1.0;
  fx.exposure = 0.02;  // about 10 px of blur
  const cv::Mat blurred = r.Render(pose, 0.0, fx);
  auto gradient_energy = [](const cv::Mat& img) {
    cv::Mat gx;
    cv::Sobel(img, gx, CV_32F, 1, 0);
    return cv::norm(gx, cv::NORM_L1);
  };
  EXPECT_LT(gradient_energy(blurred), 0.5 * gradient_energy(sharp));
  // Blur is horizontal (rotation about the vertical axis): vertical gradients mostly stay.
  cv::Mat gy_sharp, gy_blur;
  cv::Sobel(sharp, gy_sharp, CV_32F, 0, 1);
  cv::Sobel(blurred, gy_blur, CV_32F, 0, 1);
  EXPECT_GT(cv::norm(gy_blur, cv::NORM_L1), 0.3 * cv::norm(gy_sharp, cv::NORM_L1));
}

TEST(Renderer, PeopleMoveAcrossTheImage) {
  const World world = TestWorld("people:\n  - {from: [6, 0.6], to: [6, 3.4], speed: 1.0, material: white}\n");
  Renderer r(world, DefaultSimCamera());
  const Pose2 pose{1.0, 2.0, 0.0};
  const cv::Mat t0 = r.Render(pose, 0.5, Clean());
  const cv::Mat t1 = r.Render(pose, 2.0, Clean());
  const double x0 = cv::moments(t0 > 200, true).m10 / cv::moments(t0 > 200, true).m00;
  const double x1 = cv::moments(t1 > 200, true).m10 / cv::moments(t1 > 200, true).m00;
  // Walking towards +y is walking to the left of a camera facing +x.
  EXPECT_GT(x0 - x1, 50);
}

}  // namespace
}  // namespace vmap::sim
