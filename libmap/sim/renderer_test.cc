#include "libmap/sim/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "libmap/core/files.h"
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

TEST(SimRenderer, DecalAppearsWhereTheCameraProjectsIt) {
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
  const auto px = ProjectPoint(r.camera(), CamFromWorld(robot, r.camera().mount),
                               Eigen::Vector3d(10 - 0.005, 2, 1));
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR(m.m10 / m.m00, px->x(), 0.5);
  EXPECT_NEAR(m.m01 / m.m00, px->y(), 0.5);
  // The corners of the decal give its size: 0.2 m at the decal's depth.
  const double z = (CamFromWorld(robot, r.camera().mount) * Eigen::Vector3d(10, 2, 1)).z();
  EXPECT_NEAR(std::sqrt(m.m00), 520 * 0.2 / z, 2.0);
}

TEST(SimRenderer, DistortedCameraDrawsWhereTheDistortedProjectionSays) {
  const World world = TestWorld();
  SimCamera cam = DefaultSimCamera();
  cam.intrinsics.distortion = {-0.3, 0.1, 0.0, 0.0, 0.0};
  Renderer r(world, cam);
  const Pose2 robot{5.0, 1.7, 0.25};  // the decal lands far from the image centre
  const cv::Mat img = r.Render(robot, 0.0, Clean());
  const cv::Moments m = cv::moments(img > 128, true);
  ASSERT_GT(m.m00, 50);
  const auto px =
      ProjectPoint(cam, CamFromWorld(robot, cam.mount), Eigen::Vector3d(10 - 0.005, 2, 1));
  ASSERT_TRUE(px.has_value());
  EXPECT_GT(std::abs(px->x() - 319.5), 90);
  EXPECT_NEAR(m.m10 / m.m00, px->x(), 1.0);
  EXPECT_NEAR(m.m01 / m.m00, px->y(), 1.0);
}

TEST(SimRenderer, ImageFileTextures) {
  const std::string dir = testing::TempDir();
  cv::Mat checker(64, 64, CV_8UC3, cv::Scalar(0, 0, 255));  // red with a blue quarter
  checker(cv::Rect(0, 0, 32, 32)).setTo(cv::Scalar(255, 0, 0));
  auto png = EncodePng(checker);
  ASSERT_TRUE(png.ok());
  const std::string file = dir + "/vmap_sim_texture.png";
  ASSERT_TRUE(WriteFileAtomic(file, *png).ok());
  std::string text = kTestWorld;
  text.insert(text.find("paths:"),
              "  - {wall: w.1, at: 2.0, bottom: 0.5, width: 1.0, height: 1.0, material: photo}\n");
  auto w = ParseWorld(text, "render-test.yaml", dir);
  ASSERT_FALSE(w.ok());  // 'photo' is not defined yet
  text.insert(text.find("materials:\n") + 11,
              "  photo: {type: image, file: vmap_sim_texture.png}\n");
  w = ParseWorld(text, "render-test.yaml", dir);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  FrameEffects fx = Clean();
  fx.color = true;
  Renderer r(*w, DefaultSimCamera());
  const cv::Mat img = r.Render({7.0, 2.0, 0.0}, 0.0, fx);
  // Seen from the front the image's top-left quarter (blue) is at the top left.
  const auto px = [&](double y, double z) {
    return *ProjectPoint(r.camera(), CamFromWorld({7.0, 2.0, 0.0}, r.camera().mount),
                         Eigen::Vector3d(9.99, y, z));
  };
  const Eigen::Vector2d top_left = px(2.25, 1.25), bottom_right = px(1.75, 0.75);
  const cv::Vec3b a = img.at<cv::Vec3b>(int(top_left.y()), int(top_left.x()));
  const cv::Vec3b b = img.at<cv::Vec3b>(int(bottom_right.y()), int(bottom_right.x()));
  EXPECT_GT(a[0], 200);  // blue
  EXPECT_LT(a[2], 50);
  EXPECT_GT(b[2], 200);  // red
  EXPECT_LT(b[0], 50);
}

TEST(SimRenderer, DepthBufferHoldsInverseDepthAndNearerBoxesHide) {
  const World world =
      TestWorld("boxes:\n  - {center: [7, 2], size: [0.4, 0.4, 2.0], material: grey}\n");
  Renderer r(world, DefaultSimCamera());
  const cv::Mat img = r.Render({1.0, 2.0, 0.0}, 0.0, Clean());
  // The centre pixel looks at the box's near face at x = 6.8 from the camera at x = 1.1.
  const size_t centre = 240 * 640 + 320;
  EXPECT_NEAR(1.0 / r.inverse_depth()[centre], 6.8 - 1.1, 1e-3);
  // The box hides the white decal behind it and is drawn grey (128 at light 1).
  EXPECT_NEAR(img.at<uint8_t>(240, 320), 128, 2);
  EXPECT_EQ(cv::countNonZero(img > 200), 0);
}

TEST(SimRenderer, SameSeedSameBytesOtherSeedOtherBytes) {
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

TEST(SimRenderer, LightGainDeadBulbAndNoise) {
  const std::string lit =
      "lights:\n  - {name: l1, at: [2, 2], intensity: 0.8}\n  - {name: l2, at: [8, 2], intensity: "
      "0.8}\n";
  // A grey mat on the black floor, lit by two bulbs.
  World grey =
      TestWorld(lit + "boxes:\n  - {center: [5, 2], size: [8, 3.6, 0.01], material: grey}\n");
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

TEST(SimRenderer, ColourAndMotionBlur) {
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

// What the feature code of later issues needs: corners, long straight edges, and plain walls.
TEST(SimRenderer, FramesHaveCornersStraightEdgesAndPlainWalls) {
  struct View {
    const char* world;
    Pose2 pose;
    int min_corners, min_lines;
  };
  for (const View& v :
       {View{"room", {1.5, 1.2, 0.35}, 300, 30}, View{"corridor", {0.5, 0.0, 0.0}, 60, 12},
        View{"junction", {10.0, -8.0, 1.5708}, 60, 12}}) {
    SCOPED_TRACE(v.world);
    auto w = LoadWorld(std::string(VMAP_SOURCE_DIR) + "/data/worlds/" + v.world + ".yaml");
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    Renderer r(*w, DefaultSimCamera());
    FrameEffects fx;  // default noise
    const cv::Mat img = r.Render(v.pose, 0.0, fx);
    std::vector<cv::KeyPoint> corners;
    cv::FAST(img, corners, 20, true);
    EXPECT_GE(int(corners.size()), v.min_corners);
    cv::Mat edges;
    cv::Canny(img, edges, 50, 150);
    std::vector<cv::Vec4i> lines;
    cv::HoughLinesP(edges, lines, 1, CV_PI / 180, 60, 60, 3);
    EXPECT_GE(int(lines.size()), v.min_lines);
  }
  // The corridor's walls are plain: a patch of wall has only sensor noise and faint shading.
  auto corridor = LoadWorld(std::string(VMAP_SOURCE_DIR) + "/data/worlds/corridor.yaml");
  ASSERT_TRUE(corridor.ok());
  Renderer r(*corridor, DefaultSimCamera());
  const cv::Mat img =
      r.Render({8.0, 0.0, std::numbers::pi / 2}, 0.0, FrameEffects{});  // facing the north wall
  cv::Scalar mean, sd;
  cv::meanStdDev(img(cv::Rect(200, 150, 240, 80)), mean, sd);
  EXPECT_LT(sd[0], 4.0);
  EXPECT_GT(mean[0], 60.0);
}

TEST(SimRenderer, PeopleMoveAcrossTheImage) {
  const World world =
      TestWorld("people:\n  - {from: [6, 0.6], to: [6, 3.4], speed: 1.0, material: white}\n");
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
