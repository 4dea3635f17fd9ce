#include "libmap/features/points.h"

#include <algorithm>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "libmap/features/test_images_test_util.h"
#include "libmap/geometry/essential.h"

namespace vmap {
namespace {

using testing::LoadGray;
using testing::OfficeFrame;

TEST(PointsTest, FastCornersCoverTheImage) {
  VMAP_REQUIRE_FILE(OfficeFrame(50));
  const cv::Mat img = LoadGray(OfficeFrame(50));
  const auto corners = DetectCorners(img);
  EXPECT_LE(corners.size(), 500u);
  EXPECT_GT(corners.size(), 300u);
  std::vector<int> cells(64, 0);
  for (const auto& p : corners) cells[static_cast<int>(p.y * 8 / img.rows) * 8 + static_cast<int>(p.x * 8 / img.cols)]++;
  // This frame has large textureless areas; the grid still spreads the corners over them.
  EXPECT_GT(std::count_if(cells.begin(), cells.end(), [](int c) { return c > 0; }), 24);
  EXPECT_TRUE(DetectCorners(cv::Mat()).empty());
}

struct TrackStats {
  int tracked = 0;
  int accurate = 0;  // within 0.5 px of the truth
};

TrackStats Evaluate(const std::vector<TrackedPoint>& tracks, const std::vector<cv::Point2f>& truth) {
  TrackStats s;
  for (const auto& t : tracks) {
    ++s.tracked;
    if (cv::norm(t.position - truth[t.index]) < 0.5) ++s.accurate;
  }
  return s;
}

// A real frame against itself magnified by 15 % (the robot a few metres closer to the key image's
// scene) with auto-exposure changing gain and offset: the [DSRC11] model keeps the tracks accurate
// where plain LK loses or biases them.
TEST(PointsTest, ScaleAndContrastModelTracksWherePlainLkDegrades) {
  VMAP_REQUIRE_FILE(OfficeFrame(100));
  const cv::Mat ref = LoadGray(OfficeFrame(100));
  const cv::Mat warp = cv::getRotationMatrix2D(cv::Point2f(320, 240), 0.0, 1.15) +
                       (cv::Mat_<double>(2, 3) << 0, 0, 5, 0, 0, 3);
  cv::Mat cur;
  cv::warpAffine(ref, cur, warp, ref.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cur.convertTo(cur, CV_8U, 0.6, 40);
  const auto corners = DetectCorners(ref);
  std::vector<cv::Point2f> truth;
  cv::transform(corners, truth, warp);
  TrackOptions model, plain;
  plain.scale_contrast_model = false;
  const TrackStats m = Evaluate(TrackCorners(ref, cur, corners, model), truth);
  const TrackStats p = Evaluate(TrackCorners(ref, cur, corners, plain), truth);
  std::printf("corners %zu: model tracked %d accurate %d; plain LK tracked %d accurate %d\n", corners.size(),
              m.tracked, m.accurate, p.tracked, p.accurate);
  EXPECT_GT(m.accurate, 0.5 * corners.size());
  EXPECT_GT(m.accurate, p.accurate);
  EXPECT_GT(static_cast<double>(m.accurate) / m.tracked, 0.8);
}

TEST(PointsTest, ConsecutiveRealFramesTrackWithBothModels) {
  VMAP_REQUIRE_FILE(OfficeFrame(100));
  const cv::Mat a = LoadGray(OfficeFrame(100)), b = LoadGray(OfficeFrame(101));
  const auto corners = DetectCorners(a);
  TrackOptions plain;
  plain.scale_contrast_model = false;
  const auto tm = TrackCorners(a, b, corners);
  const auto tp = TrackCorners(a, b, corners, plain);
  std::printf("frame-to-frame: model %zu, plain %zu of %zu\n", tm.size(), tp.size(), corners.size());
  EXPECT_GT(tm.size(), 0.5 * corners.size());
  EXPECT_GT(tp.size(), 0.5 * corners.size());
}

Camera DeskCamera() {
  Camera c;
  c.width = 752;
  c.height = 480;
  std::ifstream k(testing::SharedData() / "desk_checkerboard" / "K.txt");
  double m[9] = {};
  for (double& v : m) k >> v;
  c.fx = m[0];
  c.cx = m[2];
  c.fy = m[4];
  c.cy = m[5];
  std::ifstream d(testing::SharedData() / "desk_checkerboard" / "D.txt");
  double k1 = 0, k2 = 0;
  d >> k1 >> k2;
  c.distortion = {k1, k2, 0.0, 0.0};
  return c;
}

TEST(PointsTest, WideBaselineOrbMatchesPassTheFivePointCheck) {
  VMAP_REQUIRE_FILE(testing::DeskFrame(1));
  const cv::Mat a = LoadGray(testing::DeskFrame(1)), b = LoadGray(testing::DeskFrame(6));
  const Camera cam = DeskCamera();
  ASSERT_GT(cam.fx, 400);
  const auto pa = DetectOrb(a), pb = DetectOrb(b);
  const auto matches = MatchDescribedPoints(pa, pb);
  std::vector<cv::Point2f> xa, xb;
  for (const auto& m : matches) {
    xa.push_back(pa.points[m.a]);
    xb.push_back(pb.points[m.b]);
  }
  ASSERT_GE(matches.size(), 50u);
  auto e = EstimateEssentialRansac(xa, xb, cam);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  std::printf("orb %d / %d, matched %zu, 5-point inliers %d\n", pa.size(), pb.size(), matches.size(), e->num_inliers);
  EXPECT_GT(e->num_inliers, 0.5 * matches.size());
}

}  // namespace
}  // namespace vmap
