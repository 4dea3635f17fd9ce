// Localizer on a synthetic scene: key images are crops of one wide textured image at increasing
// offsets (a camera panning along a wall), filled by hand (thumbnail, lines); a view that is a
// key image's crop localizes there, one between two key images at the nearer and its side.
#include "libmap/navigation/localizer.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "libmap/navigation/nav_units_test_util.h"
#include "libmap/similarity/thumbnail.h"

namespace vmap {
namespace {

constexpr int kKeys = 12;
constexpr int kStepPx = 200;  // crop offset between consecutive key images

// Shaded rectangles and lines of random sizes, grey levels and places, noise, a slight blur.
cv::Mat WideScene() {
  const int width = kKeys * kStepPx + 640;
  cv::Mat img(480, width, CV_8U, cv::Scalar(100));
  cv::RNG rng(11);
  for (int k = 0; k < 420; ++k) {
    const cv::Point a(rng.uniform(-40, width + 40), rng.uniform(-40, 520));
    const cv::Point b = a + cv::Point(rng.uniform(-160, 160), rng.uniform(-160, 160));
    if (k % 3 != 2) {
      cv::rectangle(img, a, b, cv::Scalar(rng.uniform(0, 255)), cv::FILLED);
    } else {
      cv::line(img, a, b, cv::Scalar(rng.uniform(0, 255)), rng.uniform(2, 6), cv::LINE_AA);
    }
  }
  cv::Mat noise(img.size(), CV_8U);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3);
  img += noise;
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

cv::Mat Crop(const cv::Mat& scene, int x) { return scene(cv::Rect(x, 0, 640, 480)).clone(); }

class LocalizerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = WideScene();
    route_ = units::StraightRoute(kKeys, 0.5, KeyFamily::kLines);
    for (int k = 0; k < kKeys; ++k) {
      NavKey& key = route_.keys[size_t(k)];
      key.gray = Crop(scene_, k * kStepPx);
      key.thumbnail = ShortlistDescriptor(key.gray);
      auto lines = detector_.Detect(key.gray);
      ASSERT_TRUE(lines.ok());
      key.lines = *std::move(lines);
      ASSERT_GT(key.lines.size(), 40) << k;
    }
  }
  NavFrame Frame(int x) {
    auto f = PrepareFrame(route_, &detector_, Crop(scene_, x));
    EXPECT_TRUE(f.ok());
    return *std::move(f);
  }

  cv::Mat scene_;
  NavRoute route_;
  LineDetector detector_;
  NavTuning tuning_;
};

TEST_F(LocalizerTest, ViewEqualToAKeyImageLocalizesThere) {
  Localizer loc(route_, tuning_);
  for (int k : {0, 3, 7, kKeys - 1}) {
    const InitialLocalization r = loc.Localize(Frame(k * kStepPx));
    ASSERT_TRUE(r.ok) << k;
    EXPECT_EQ(r.best, k);
    EXPECT_EQ(r.next, r.prev + 1);
    EXPECT_TRUE(r.prev == k || r.prev == k - 1) << k << " " << r.prev;
    // Every line of the view matched the key image's own.
    EXPECT_GE(r.best_score, 0.9 * route_.keys[size_t(k)].lines.size()) << k;
    ASSERT_FALSE(r.scores.empty());
    EXPECT_EQ(r.scores.front().first, k);
    EXPECT_FALSE(r.whole_route);
    EXPECT_LE(r.candidates, kKeys);
  }
  // At the route's ends the neighbour is the only one.
  EXPECT_EQ(loc.Localize(Frame(0)).prev, 0);
  EXPECT_EQ(loc.Localize(Frame((kKeys - 1) * kStepPx)).prev, kKeys - 2);
}

TEST_F(LocalizerTest, BetweenTwoKeyImagesTheNearerAndItsSide) {
  Localizer loc(route_, tuning_);
  // 60 px past key 5 towards 6: best 5, (I_P, I_N) = (5, 6).
  InitialLocalization r = loc.Localize(Frame(5 * kStepPx + 60));
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.best, 5);
  EXPECT_EQ(r.prev, 5);
  EXPECT_EQ(r.next, 6);
  // 60 px before key 5: best 5, (4, 5).
  r = loc.Localize(Frame(5 * kStepPx - 60));
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.best, 5);
  EXPECT_EQ(r.prev, 4);
  EXPECT_EQ(r.next, 5);
}

TEST_F(LocalizerTest, ShortlistScoresOnlyAFewKeyImages) {
  ASSERT_EQ(tuning_.localization.shortlist, 8);
  Localizer loc(route_, tuning_);
  const InitialLocalization r = loc.Localize(Frame(6 * kStepPx));
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.best, 6);
  EXPECT_LE(r.candidates, 10);  // the shortlist's 8 and the climb's neighbours
  // Every key image without a shortlist.
  NavTuning all = tuning_;
  all.localization.shortlist = 0;
  Localizer every(route_, all);
  const InitialLocalization e = every.Localize(Frame(6 * kStepPx));
  EXPECT_EQ(e.best, 6);
  EXPECT_EQ(e.candidates, kKeys);
}

TEST_F(LocalizerTest, RelocalizationStaysNearWhereTheRouteWasLost) {
  ASSERT_EQ(tuning_.localization.relocalize_window, 4);
  Localizer loc(route_, tuning_);
  // Lost at I_P = 2: key images 0 .. 7 only, even where the view is key image 10's.
  const InitialLocalization r = loc.Localize(Frame(10 * kStepPx), 2);
  EXPECT_LE(r.best, 7);
  EXPECT_LE(r.candidates, 8);
  for (const auto& [k, s] : r.scores) EXPECT_LE(k, 7);
  // Within the window the view's own key image.
  const InitialLocalization n = loc.Localize(Frame(5 * kStepPx), 2);
  ASSERT_TRUE(n.ok);
  EXPECT_EQ(n.best, 5);
}

TEST_F(LocalizerTest, AFlatViewDoesNotLocalize) {
  Localizer loc(route_, tuning_);
  auto f = PrepareFrame(route_, &detector_, cv::Mat(480, 640, CV_8U, cv::Scalar(128)));
  ASSERT_TRUE(f.ok());
  const InitialLocalization r = loc.Localize(*f);
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.best_score, tuning_.localization.min_initial_matches);
  EXPECT_TRUE(r.whole_route);  // the shortlist's best shared too few: every key image scored
}

TEST_F(LocalizerTest, ScanAheadFindsAViewPastINN) {
  Localizer loc(route_, tuning_);
  // With (I_P, I_N) = (2, 3) the view is key image 6's: past I_NN (4) and within 3 of it.
  const auto p = loc.ScanAhead(Frame(6 * kStepPx), 2);
  ASSERT_TRUE(p.has_value());
  EXPECT_TRUE(*p == 5 || *p == 6) << *p;
  // Up to view_ahead_window (3) past I_NN: key image 7.
  const auto q = loc.ScanAhead(Frame(7 * kStepPx), 2);
  ASSERT_TRUE(q.has_value());
  EXPECT_TRUE(*q == 6 || *q == 7) << *q;
  // The view is I_NN's own: one key image on is the image rules' to make, even where the ratio
  // to I_N and I_NN would let it through.
  EXPECT_FALSE(loc.ScanAhead(Frame(4 * kStepPx), 2).has_value());
  NavTuning low = tuning_;
  low.progress.view_ahead_ratio = 0.5;
  Localizer any(route_, low);
  EXPECT_FALSE(any.ScanAhead(Frame(4 * kStepPx), 2).has_value());
  EXPECT_TRUE(any.ScanAhead(Frame(6 * kStepPx), 2).has_value());
}

}  // namespace
}  // namespace vmap
