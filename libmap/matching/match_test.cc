#include "libmap/matching/match.h"

#include <filesystem>

#include <gtest/gtest.h>

namespace vmap {
namespace {

std::filesystem::path Office(int n) {
  char name[32];
  std::snprintf(name, sizeof(name), "rgb%05d.png", n);
  return std::filesystem::path(VMAP_SHARED_DATA_DIR) / "real" / "office_realsense" / "rgb" / name;
}

#define REQUIRE_OFFICE()                                                          \
  if (!std::filesystem::exists(Office(60))) GTEST_SKIP() << "no " << Office(60)

TEST(MatchTest, LinesOfThreeViewsReportEveryStage) {
  REQUIRE_OFFICE();
  MatchOptions o;
  o.images = {Office(60), Office(62), Office(64)};
  o.features = MatchFeatures::kLines;
  auto r = RunMatch(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->lines.has_value());
  EXPECT_FALSE(r->points.has_value());
  EXPECT_FALSE(r->mi.has_value());
  ASSERT_EQ(r->lines->detected.size(), 3u);
  ASSERT_TRUE(r->lines->three_view.has_value());
  EXPECT_GT(r->lines->matched, 20);
  EXPECT_LE(*r->lines->three_view, r->lines->matched);
  EXPECT_GT(r->lines->inliers, 13);
  EXPECT_LE(r->lines->inliers, *r->lines->three_view);
  const auto j = ToJson(*r);
  EXPECT_EQ(j["features"], "lines");
  EXPECT_EQ(j["lines"]["detected"].size(), 3u);
  EXPECT_TRUE(j["lines"].contains("three_view"));
  EXPECT_FALSE(j.contains("points"));
}

TEST(MatchTest, LinesAndPointsOfTwoViews) {
  REQUIRE_OFFICE();
  MatchOptions o;
  o.images = {Office(60), Office(63)};
  o.features = MatchFeatures::kLinesPoints;
  auto r = RunMatch(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->lines && r->points);
  EXPECT_FALSE(r->lines->three_view.has_value());
  EXPECT_EQ(r->lines->inliers, r->lines->matched);
  EXPECT_GT(r->points->matched, 50);
  EXPECT_GT(r->points->inliers, r->points->matched / 2);
  EXPECT_TRUE(r->camera_assumed);
  const auto j = ToJson(*r);
  EXPECT_FALSE(j["lines"].contains("three_view"));
  EXPECT_EQ(j["points"]["detected"].size(), 2u);

  o.points_mode = PointsMode::kTrack;
  o.features = MatchFeatures::kPoints;
  auto t = RunMatch(o);
  ASSERT_TRUE(t.ok());
  EXPECT_GT(t->points->matched, 100);
  EXPECT_GT(t->points->inliers, t->points->matched / 2);
}

TEST(MatchTest, MutualInformationOfANearAndAFarFrame) {
  REQUIRE_OFFICE();
  MatchOptions o;
  o.features = MatchFeatures::kMi;
  o.images = {Office(60), Office(61)};
  auto near = RunMatch(o);
  o.images = {Office(60), Office(120)};
  auto far = RunMatch(o);
  ASSERT_TRUE(near.ok() && far.ok());
  EXPECT_GT(near->mi->value, far->mi->value);
  const auto j = ToJson(*near);
  EXPECT_EQ(j["mi"]["shift"].size(), 2u);
  EXPECT_FALSE(j.contains("lines"));
}

TEST(MatchTest, ErrorsNameTheFile) {
  MatchOptions o;
  o.images = {"/nonexistent/a.png", "/nonexistent/b.png"};
  o.features = MatchFeatures::kLines;
  auto r = RunMatch(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("/nonexistent/a.png"), std::string::npos) << r.status().message();
  o.images = {"/nonexistent/a.png"};
  EXPECT_EQ(RunMatch(o).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseMatchFeatures("surf").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(*ParseMatchFeatures("lines+points"), MatchFeatures::kLinesPoints);
}

}  // namespace
}  // namespace vmap
