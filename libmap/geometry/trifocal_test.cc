#include "libmap/geometry/trifocal.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "libmap/geometry/synthetic_scene_test_util.h"

namespace vmap {
namespace {

using testing::DrawTriplet;
using testing::ThreeCameras;

TEST(TrifocalTest, LinearSolutionIsExactOnNoiseFreeLines) {
  const auto cams = ThreeCameras();
  std::mt19937_64 rng(1);
  std::vector<LineTriplet> triplets;
  for (int i = 0; i < 13; ++i) triplets.push_back(DrawTriplet(cams, rng, 0.0));
  auto t = EstimateTrifocalLinear(triplets);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  for (int i = 0; i < 30; ++i) {
    const LineTriplet held_out = DrawTriplet(cams, rng, 0.0);
    EXPECT_LT(TrifocalLineError(*t, held_out), 1e-3);
  }
}

TEST(TrifocalTest, TransferPredictsEachViewFromTheOtherTwo) {
  const auto cams = ThreeCameras();
  std::mt19937_64 rng(2);
  std::vector<LineTriplet> triplets;
  for (int i = 0; i < 40; ++i) triplets.push_back(DrawTriplet(cams, rng, 0.0));
  auto t = EstimateTrifocalLinear(triplets);
  ASSERT_TRUE(t.ok());
  const LineTriplet x = DrawTriplet(cams, rng, 0.0);
  const Eigen::Vector3d l0 = LineOf(x.view[0]), l1 = LineOf(x.view[1]), l2 = LineOf(x.view[2]);
  EXPECT_LT(SegmentLineError(t->Transfer(0, l1, l2), x.view[0]), 1e-4);
  EXPECT_LT(SegmentLineError(t->Transfer(1, l0, l2), x.view[1]), 1e-4);
  EXPECT_LT(SegmentLineError(t->Transfer(2, l0, l1), x.view[2]), 1e-4);
  // A line of another 3D line is not predicted.
  const LineTriplet y = DrawTriplet(cams, rng, 0.0);
  EXPECT_GT(SegmentLineError(t->Transfer(0, l1, l2), y.view[0]), 5.0);
}

TEST(TrifocalTest, TooFewTripletsIsAnError) {
  const auto cams = ThreeCameras();
  std::mt19937_64 rng(3);
  std::vector<LineTriplet> triplets;
  for (int i = 0; i < 12; ++i) triplets.push_back(DrawTriplet(cams, rng, 0.0));
  EXPECT_EQ(EstimateTrifocalLinear(triplets).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(EstimateTrifocalRansac(triplets).status().code(), StatusCode::kFailedPrecondition);
  TrifocalRansacOptions bad;
  bad.confidence = 1.0;
  EXPECT_EQ(EstimateTrifocalRansac(triplets, bad).status().code(), StatusCode::kInvalidArgument);
}

class TrifocalRansacTest : public ::testing::TestWithParam<double> {};

// Noisy lines (sigma 0.5 px on every endpoint) with a fraction of wrong triplets: one view's
// segment replaced by the segment of another 3D line, as a wrong match does. A replacement that
// happens to agree with the true geometry (error under the threshold for the exact tensor) is
// labelled an inlier: no geometric test could call it wrong.
TEST_P(TrifocalRansacTest, FindsInliersAndTransfersHeldOutLinesWithinAPixel) {
  const double outlier_fraction = GetParam();
  const auto cams = ThreeCameras();
  std::mt19937_64 rng(7);
  const int n = 160;
  std::vector<LineTriplet> triplets;
  std::vector<bool> is_outlier;
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<LineTriplet> exact;
  for (int i = 0; i < 40; ++i) exact.push_back(DrawTriplet(cams, rng, 0.0));
  const auto truth = EstimateTrifocalLinear(exact);
  ASSERT_TRUE(truth.ok());
  const double threshold = TrifocalRansacOptions().threshold_px;
  int outliers = 0;
  for (int i = 0; i < n; ++i) {
    LineTriplet t = DrawTriplet(cams, rng, 0.5);
    bool outlier = false;
    if (i < static_cast<int>(outlier_fraction * n)) {
      const int view = static_cast<int>(u01(rng) * 3) % 3;
      t.view[view] = DrawTriplet(cams, rng, 0.5).view[view];
      outlier = TrifocalLineError(*truth, t) > threshold;
    }
    outliers += outlier ? 1 : 0;
    triplets.push_back(t);
    is_outlier.push_back(outlier);
  }
  // Shuffle so that the outliers are not a prefix.
  std::vector<int> perm(n);
  for (int i = 0; i < n; ++i) perm[i] = i;
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<LineTriplet> shuffled;
  std::vector<bool> shuffled_outlier;
  for (int i : perm) {
    shuffled.push_back(triplets[i]);
    shuffled_outlier.push_back(is_outlier[i]);
  }

  auto result = EstimateTrifocalRansac(shuffled);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  int true_positive = 0;
  for (int k : result->inliers) true_positive += shuffled_outlier[k] ? 0 : 1;
  const int true_inliers = n - outliers;
  const double precision = static_cast<double>(true_positive) / result->inliers.size();
  const double recall = static_cast<double>(true_positive) / true_inliers;
  RecordProperty("precision", std::to_string(precision));
  RecordProperty("recall", std::to_string(recall));
  RecordProperty("iterations", result->iterations);
  EXPECT_GT(precision, 0.95) << "iterations " << result->iterations;
  EXPECT_GT(recall, 0.95) << "iterations " << result->iterations;

  // Held-out noise-free lines transferred into view 1 from views 2 and 3 (l = l'^T T l''),
  // skipping the few whose back-projected planes nearly coincide (< 5 deg): no tensor can transfer
  // those, the error there measures the geometry, not the estimate.
  std::vector<double> errors;
  while (errors.size() < 100) {
    const LineTriplet y = DrawTriplet(cams, rng, 0.0);
    if (testing::TransferConditioningDeg(cams, y) < 5.0) continue;
    errors.push_back(SegmentLineError(result->tensor.Transfer(0, LineOf(y.view[1]), LineOf(y.view[2])), y.view[0]));
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors[50], p90 = errors[90];
  EXPECT_LT(median, 0.5);
  EXPECT_LT(p90, 1.0);
  EXPECT_LT(errors.back(), 1.0);  // every well-conditioned held-out line within a pixel
  std::printf("outliers %.0f%%: precision %.3f recall %.3f iterations %d held-out transfer median %.3f p90 %.3f max %.3f px\n",
              100 * outlier_fraction, precision, recall, result->iterations, median, p90, errors.back());
}

INSTANTIATE_TEST_SUITE_P(OutlierFractions, TrifocalRansacTest, ::testing::Values(0.3, 0.4, 0.5));

}  // namespace
}  // namespace vmap
