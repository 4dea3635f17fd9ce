#include "libmap/features/lines.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "libmap/features/test_images_test_util.h"
#include "libmap/geometry/trifocal.h"

namespace vmap {
namespace {

using testing::LoadGray;
using testing::OfficeFrame;

TEST(LinesTest, DetectsAndDescribesLinesOnARealFrame) {
  VMAP_REQUIRE_FILE(OfficeFrame(50));
  const cv::Mat img = LoadGray(OfficeFrame(50));
  LineDetector detector;
  auto lines = detector.Detect(img);
  ASSERT_TRUE(lines.ok()) << lines.status().ToString();
  EXPECT_GT(lines->size(), 40);
  EXPECT_LE(lines->size(), 250);
  EXPECT_EQ(lines->descriptors.rows, lines->size());
  EXPECT_EQ(lines->descriptors.cols, 32);
  for (const auto& s : lines->segments) EXPECT_GE(s.Length(), 25.0);
}

TEST(LinesTest, RejectsBadImages) {
  LineDetector detector;
  EXPECT_EQ(detector.Detect(cv::Mat()).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(detector.Detect(cv::Mat(10, 10, CV_32F)).status().code(), StatusCode::kInvalidArgument);
  auto none = detector.Detect(cv::Mat(120, 160, CV_8U, cv::Scalar(128)));
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->size(), 0);
  EXPECT_TRUE(MatchLines(*none, *none).empty());
}

// A known similarity warp: every match must map onto its partner's line.
TEST(LinesTest, MatchesAreGeometricallyCorrectUnderAKnownWarp) {
  VMAP_REQUIRE_FILE(OfficeFrame(80));
  const cv::Mat a = LoadGray(OfficeFrame(80));
  const cv::Mat warp = cv::getRotationMatrix2D(cv::Point2f(320, 240), 3.0, 1.05) +
                       (cv::Mat_<double>(2, 3) << 0, 0, 12, 0, 0, -7);
  cv::Mat b;
  cv::warpAffine(a, b, warp, a.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  LineDetector detector;
  auto la = detector.Detect(a);
  auto lb = detector.Detect(b);
  ASSERT_TRUE(la.ok() && lb.ok());
  const auto matches = MatchLines(*la, *lb);
  int correct = 0;
  for (const auto& m : matches) {
    const LineSegment2& s = la->segments[m.a];
    auto map = [&](const Eigen::Vector2d& p) {
      return Eigen::Vector2d(warp.at<double>(0, 0) * p.x() + warp.at<double>(0, 1) * p.y() + warp.at<double>(0, 2),
                             warp.at<double>(1, 0) * p.x() + warp.at<double>(1, 1) * p.y() + warp.at<double>(1, 2));
    };
    const LineSegment2 mapped{map(s.start), map(s.end)};
    if (SegmentLineError(LineOf(lb->segments[m.b]), mapped) < 3.0) ++correct;
  }
  std::printf("lines %d / %d, matches %zu, correct %d\n", la->size(), lb->size(), matches.size(), correct);
  EXPECT_GT(matches.size(), 40u);
  EXPECT_GT(static_cast<double>(correct) / matches.size(), 0.9);
}

TEST(LinesTest, ThreeViewMatchesOfARealSequencePassTheTrifocalCheck) {
  VMAP_REQUIRE_FILE(OfficeFrame(60));
  LineDetector detector;
  std::vector<DetectedLines> views;
  for (int f : {60, 62, 64}) {
    auto l = detector.Detect(LoadGray(OfficeFrame(f)));
    ASSERT_TRUE(l.ok());
    views.push_back(*l);
  }
  const auto triplets = MatchThreeViews(views[0], views[1], views[2]);
  std::vector<LineTriplet> segs;
  for (const auto& t : triplets) {
    segs.push_back({{views[0].segments[t.i0], views[1].segments[t.i1], views[2].segments[t.i2]}});
  }
  ASSERT_GE(segs.size(), 20u);
  auto r = EstimateTrifocalRansac(segs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  std::printf("three-view %zu, trifocal inliers %zu\n", segs.size(), r->inliers.size());
  EXPECT_GT(static_cast<double>(r->inliers.size()) / segs.size(), 0.5);
}

}  // namespace
}  // namespace vmap
