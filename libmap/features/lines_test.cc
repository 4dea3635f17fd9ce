#include "libmap/features/lines.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/line_descriptor.hpp>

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

// The descriptors OpenCV's BinaryDescriptor computes for the detected segments, as keylines of
// octave 0 (what LineDetector used before it had its own LBD).
cv::Mat OpenCvLbd(const cv::Mat& gray, const DetectedLines& lines) {
  std::vector<cv::line_descriptor::KeyLine> keylines;
  for (int i = 0; i < lines.size(); ++i) {
    const LineSegment2& s = lines.segments[size_t(i)];
    cv::line_descriptor::KeyLine k;
    k.startPointX = k.sPointInOctaveX = static_cast<float>(s.start.x());
    k.startPointY = k.sPointInOctaveY = static_cast<float>(s.start.y());
    k.endPointX = k.ePointInOctaveX = static_cast<float>(s.end.x());
    k.endPointY = k.ePointInOctaveY = static_cast<float>(s.end.y());
    k.pt = cv::Point2f(static_cast<float>(s.Midpoint().x()), static_cast<float>(s.Midpoint().y()));
    k.lineLength = static_cast<float>(s.Length());
    k.angle = static_cast<float>(s.Angle());
    k.octave = 0;
    k.class_id = i;
    k.response = k.lineLength / static_cast<float>(std::max(gray.cols, gray.rows));
    k.size = k.lineLength;
    k.numOfPixels = static_cast<int>(k.lineLength);
    keylines.push_back(k);
  }
  cv::Mat desc;
  cv::line_descriptor::BinaryDescriptor::createBinaryDescriptor()->compute(gray, keylines, desc);
  return desc;
}

void ExpectOpenCvDescriptors(const cv::Mat& gray, bool simd) {
  LineDetectorOptions options;
  options.simd = simd;
  LineDetector detector(options);
  auto lines = detector.Detect(gray);
  ASSERT_TRUE(lines.ok()) << lines.status().ToString();
  ASSERT_GT(lines->size(), 10);
  const cv::Mat reference = OpenCvLbd(gray, *lines);
  ASSERT_EQ(reference.rows, lines->size());
  ASSERT_EQ(reference.cols, 32);
  int differing = 0;
  for (int i = 0; i < lines->size(); ++i) {
    if (cv::norm(reference.row(i), lines->descriptors.row(i), cv::NORM_HAMMING) != 0) ++differing;
  }
  EXPECT_EQ(differing, 0) << "of " << lines->size() << " lines";
}

// A synthetic scene: shaded rectangles, lines at many angles, some running off the image (the
// support region is clamped at the border), noise.
cv::Mat SyntheticScene() {
  cv::Mat img(480, 640, CV_8U, cv::Scalar(90));
  cv::RNG rng(7);
  for (int k = 0; k < 40; ++k) {
    const cv::Point a(rng.uniform(-60, 700), rng.uniform(-60, 540));
    const cv::Point b(rng.uniform(-60, 700), rng.uniform(-60, 540));
    if (k % 2 == 0) {
      cv::rectangle(img, a, b, cv::Scalar(rng.uniform(0, 255)), cv::FILLED);
    } else {
      cv::line(img, a, b, cv::Scalar(rng.uniform(0, 255)), rng.uniform(2, 6), cv::LINE_AA);
    }
  }
  cv::Mat noise(img.size(), CV_8U);
  rng.fill(noise, cv::RNG::NORMAL, 0, 4);
  img += noise;
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

TEST(LinesTest, DescriptorsAreThoseOfOpenCvsBinaryDescriptor) {
  for (bool simd : {true, false}) {
    SCOPED_TRACE(simd ? "simd" : "portable");
    ExpectOpenCvDescriptors(SyntheticScene(), simd);
    if (std::filesystem::exists(OfficeFrame(50))) {
      for (int f : {10, 50, 120}) ExpectOpenCvDescriptors(LoadGray(OfficeFrame(f)), simd);
    }
  }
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
