#include "libmap/geometry/essential.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "libmap/geometry/synthetic_scene_test_util.h"

namespace vmap {
namespace {

Camera TestCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500;
  c.cx = 320;
  c.cy = 240;
  return c;
}

TEST(EssentialTest, NormalizePointsUndoesDistortion) {
  Camera c = TestCamera();
  c.distortion = {-0.29, 0.08, 0.0, 0.0};
  std::vector<cv::Point3d> rays = {{0.1, -0.2, 1.0}, {-0.4, 0.3, 1.0}, {0.0, 0.0, 1.0}};
  std::vector<cv::Point2d> px;
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, c.distortion, px);
  std::vector<cv::Point2f> pxf(px.begin(), px.end());
  const auto n = NormalizePoints(pxf, c);
  ASSERT_EQ(n.size(), rays.size());
  for (size_t i = 0; i < rays.size(); ++i) {
    EXPECT_NEAR(n[i].x, rays[i].x, 1e-4);
    EXPECT_NEAR(n[i].y, rays[i].y, 1e-4);
  }
}

// Out to a wide lens's image corners: the desk sequence's camera (fx 420.5, k1 -0.297, k2 0.081),
// whose 752x480 image's corner pixels see rays at a normalized radius of 1.03-1.09. OpenCV's
// default iterations were 0.43 px off at 1.03.
TEST(EssentialTest, NormalizePointsUndoesDistortionToTheImageCorners) {
  Camera c;
  c.width = 752;
  c.height = 480;
  c.fx = 420.506712;
  c.fy = 420.610940;
  c.cx = 355.208298;
  c.cy = 250.336787;
  c.distortion = {-0.296609, 0.080818, 0.0, 0.0};
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  std::vector<cv::Point3d> rays;
  for (double r : {0.2, 0.5, 0.8, 0.95, 1.03, 1.09}) {
    for (double a : {0.3, 2.0, 3.5, 5.5}) rays.emplace_back(r * std::cos(a), r * std::sin(a), 1.0);
  }
  std::vector<cv::Point2d> px;
  cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, c.distortion, px);
  const auto n = NormalizePoints(std::vector<cv::Point2f>(px.begin(), px.end()), c);
  ASSERT_EQ(n.size(), rays.size());
  for (size_t i = 0; i < rays.size(); ++i) {
    // 1e-5 of the focal length: about 0.004 px (float pixels carry about 3e-5 px).
    EXPECT_NEAR(n[i].x, rays[i].x, 1e-5) << "ray " << i;
    EXPECT_NEAR(n[i].y, rays[i].y, 1e-5) << "ray " << i;
  }
}

// Scene points seen by a camera with barrel distortion, then by the same camera turned about its
// vertical axis: TurnPixelsAboutVertical takes the first image's pixels to the second's.
TEST(EssentialTest, TurnPixelsAboutVerticalFollowsTheLens) {
  Camera c = TestCamera();
  c.distortion = {-0.29, 0.08, 0.0, 0.0};
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  std::vector<cv::Point3d> scene;
  for (double x = -1.5; x <= 1.5; x += 0.5) {
    for (double y = -0.8; y <= 0.8; y += 0.4) scene.emplace_back(x, y, 4.0 + 0.5 * x);
  }
  for (double angle : {0.25, -0.25, 0.05}) {
    // The camera turned left by angle: a point's bearing grows by angle (x towards z).
    const double ca = std::cos(angle), sa = std::sin(angle);
    std::vector<cv::Point3d> turned;
    for (const auto& p : scene) turned.emplace_back(p.x * ca + p.z * sa, p.y, -p.x * sa + p.z * ca);
    std::vector<cv::Point2d> before, after;
    cv::projectPoints(scene, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, c.distortion, before);
    cv::projectPoints(turned, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, c.distortion, after);
    const std::vector<cv::Point2f> px(before.begin(), before.end());
    const std::vector<cv::Point2f> got = TurnPixelsAboutVertical(px, angle, c);
    Camera pinhole = c;
    pinhole.distortion.clear();
    const std::vector<cv::Point2f> no_lens = TurnPixelsAboutVertical(px, angle, pinhole);
    ASSERT_EQ(got.size(), px.size());
    double worst = 0, worst_no_lens = 0;
    for (size_t i = 0; i < px.size(); ++i) {
      worst = std::max(worst, cv::norm(cv::Point2d(got[i]) - after[i]));
      worst_no_lens = std::max(worst_no_lens, cv::norm(cv::Point2d(no_lens[i]) - after[i]));
    }
    EXPECT_LT(worst, 0.01) << "angle " << angle;
    // Ignoring the lens is pixels off: the test tells the two apart.
    EXPECT_GT(worst_no_lens, 2.0) << "angle " << angle;
  }
  // Without distortion: the pinhole formula, and nothing moves at angle 0.
  Camera pinhole = TestCamera();
  const std::vector<cv::Point2f> q = {{100, 50}, {320, 240}, {600, 400}};
  const auto same = TurnPixelsAboutVertical(q, 0.0, pinhole);
  for (size_t i = 0; i < q.size(); ++i) EXPECT_NEAR(cv::norm(same[i] - q[i]), 0.0, 1e-3);
  const auto turned = TurnPixelsAboutVertical({cv::Point2f(320, 240)}, 0.1, pinhole);
  EXPECT_NEAR(turned[0].x, 320 + 500 * std::tan(0.1), 1e-3);
  EXPECT_NEAR(turned[0].y, 240, 1e-3);
  // A turn that takes a pixel behind the camera leaves it.
  const auto behind = TurnPixelsAboutVertical({cv::Point2f(0, 240)}, -1.5, pinhole);
  EXPECT_NEAR(behind[0].x, 0, 1e-6);
  EXPECT_TRUE(TurnPixelsAboutVertical({}, 0.3, pinhole).empty());
}

TEST(EssentialTest, BearingOfShiftFollowsTheLens) {
  Camera c = TestCamera();
  EXPECT_NEAR(BearingOfShift(0, c), 0, 1e-9);
  EXPECT_NEAR(BearingOfShift(100, c), std::atan(100.0 / 500), 1e-6);
  EXPECT_NEAR(BearingOfShift(-100, c), -std::atan(100.0 / 500), 1e-6);
  // Barrel distortion: the pixel 200 px right of the centre sees a ray further out than 200 / fx.
  c.distortion = {-0.29, 0.08, 0.0, 0.0};
  const double b = BearingOfShift(200, c);
  std::vector<cv::Point2d> px;
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::projectPoints(std::vector<cv::Point3d>{{std::tan(b), 0, 1}}, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k,
                    c.distortion, px);
  EXPECT_NEAR(px[0].x, c.cx + 200, 0.05);
  EXPECT_GT(b, std::atan(200.0 / 500) + 0.01);
}

TEST(EssentialTest, SampsonDistanceOfASidewaysTranslation) {
  // Camera b is camera a moved along x: E = [t]x with t = (1, 0, 0), the epipolar lines are the
  // rows, and a correspondence off its row by dy is dy / sqrt(2) from the geometry (half of the
  // offset corrected in each image, to first order).
  Eigen::Matrix3d e;
  e << 0, 0, 0, 0, 0, -1, 0, 1, 0;
  EXPECT_NEAR(SampsonDistance(e, {0.2, 0.1}, {0.5, 0.1}), 0.0, 1e-12);
  EXPECT_NEAR(SampsonDistance(e, {0.2, 0.1}, {0.5, 0.11}), 0.01 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(SampsonDistance(e, {0.2, 0.1}, {-0.3, 0.07}), 0.03 / std::sqrt(2.0), 1e-12);
  // The scale of E does not change it; a zero E leaves it undefined.
  EXPECT_NEAR(SampsonDistance(-3.0 * e, {0.2, 0.1}, {0.5, 0.11}), 0.01 / std::sqrt(2.0), 1e-12);
  EXPECT_TRUE(std::isinf(SampsonDistance(Eigen::Matrix3d::Zero(), {0.2, 0.1}, {0.5, 0.11})));
}

TEST(EssentialTest, RansacSeparatesOutliers) {
  const auto cams = testing::ThreeCameras();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ux(-4, 4), uy(-3, 3), uz(4, 12), upx(0, 640), upy(0, 480);
  std::normal_distribution<double> noise(0, 0.3);
  std::vector<cv::Point2f> a, b;
  std::vector<bool> outlier;
  while (a.size() < 300) {
    const Eigen::Vector3d x(ux(rng), uy(rng), uz(rng));
    Eigen::Vector2d pa = cams[0].Project(x), pb = cams[2].Project(x);
    if (pa.x() < 0 || pa.x() > 640 || pa.y() < 0 || pa.y() > 480) continue;
    if (pb.x() < 0 || pb.x() > 640 || pb.y() < 0 || pb.y() > 480) continue;
    const bool out = a.size() % 10 < 4;  // 40 %
    if (out) pb = Eigen::Vector2d(upx(rng), upy(rng));
    a.emplace_back(pa.x() + noise(rng), pa.y() + noise(rng));
    b.emplace_back(pb.x() + noise(rng), pb.y() + noise(rng));
    outlier.push_back(out);
  }
  for (bool usac : {true, false}) {
    SCOPED_TRACE(usac ? "USAC" : "RANSAC");
    EssentialRansacOptions o;
    o.usac = usac;
    auto r = EstimateEssentialRansac(a, b, TestCamera(), o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    int tp = 0, fp = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      if (r->inlier_mask[i]) (outlier[i] ? fp : tp)++;
    }
    EXPECT_GT(static_cast<double>(tp) / 180.0, 0.95);
    EXPECT_LT(static_cast<double>(fp) / (tp + fp), 0.05);
    EXPECT_EQ(r->num_inliers, tp + fp);
    // The same input gives the same answer (no global random state).
    auto again = EstimateEssentialRansac(a, b, TestCamera(), o);
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again->inlier_mask, r->inlier_mask);
  }
}

// A handful of correspondences, or all of them the same point: an answer or a clear error, never
// an exception out of OpenCV.
TEST(EssentialTest, FewOrDegenerateCorrespondences) {
  const auto cams = testing::ThreeCameras();
  std::vector<cv::Point2f> a, b;
  for (int i = 0; i < 7; ++i) {
    const Eigen::Vector3d x(-2.0 + 0.7 * i, 1.5 - 0.45 * i, 5.0 + 0.9 * i);
    const Eigen::Vector2d pa = cams[0].Project(x), pb = cams[2].Project(x);
    a.emplace_back(pa.x(), pa.y());
    b.emplace_back(pb.x(), pb.y());
  }
  for (bool usac : {true, false}) {
    EssentialRansacOptions o;
    o.usac = usac;
    for (size_t n = 5; n <= a.size(); ++n) {
      const std::vector<cv::Point2f> an(a.begin(), a.begin() + long(n)), bn(b.begin(), b.begin() + long(n));
      auto r = EstimateEssentialRansac(an, bn, TestCamera(), o);
      if (r.ok()) {
        EXPECT_EQ(r->inlier_mask.size(), n);
      } else {
        EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition) << r.status().ToString();
      }
    }
    const std::vector<cv::Point2f> same(20, cv::Point2f(320, 240));
    auto r = EstimateEssentialRansac(same, same, TestCamera(), o);
    if (!r.ok()) {
      EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition) << r.status().ToString();
    }
  }
}

TEST(EssentialTest, RejectsBadInput) {
  std::vector<cv::Point2f> a(4), b(4);
  EXPECT_EQ(EstimateEssentialRansac(a, b, TestCamera()).status().code(), StatusCode::kFailedPrecondition);
  std::vector<cv::Point2f> c(5);
  EXPECT_EQ(EstimateEssentialRansac(a, c, TestCamera()).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(EstimateEssentialRansac(c, c, Camera{}).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vmap
