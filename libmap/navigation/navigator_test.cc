// The Navigator on simulator teach runs: route loading, initial localization at and between key
// images, the sign of every family's law on a yawed view, and key switching over the teach
// frames in order (an open-loop replay of the teach run itself).
#include "libmap/navigation/navigator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/navigation/teach_fixture_test_util.h"
#include "libmap/sim/renderer.h"
#include "libmap/sim/world.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

testing::TeachSpec ShortRoom() {
  testing::TeachSpec s;
  s.world = "room";
  s.max_seconds = 14;
  return s;
}

// The CI room's teach run as lines + points cases see it: 20 s at 7.5 frames/s (its first turn).
testing::TeachSpec ShortRoomAtCiRate() {
  testing::TeachSpec s = ShortRoom();
  s.max_seconds = 20;
  s.fps = 7.5;
  return s;
}

std::shared_ptr<const NavRoute> Load(const fs::path& map, const NavRouteOptions& o) {
  auto store = MapStore::Open(map);
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) return nullptr;
  auto r = LoadNavRoute(**store, "teach", o);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : nullptr;
}
std::shared_ptr<const NavRoute> Load(const fs::path& map, std::optional<KeyFamily> family = std::nullopt) {
  NavRouteOptions o;
  o.family = family;
  return Load(map, o);
}

cv::Mat TeachFrame(const testing::TeachMap& t, int64_t index) {
  auto files = ListFilesNatural(t.recording / "frames", {".png"});
  EXPECT_TRUE(files.ok());
  auto bytes = ReadFileBytes((*files)[size_t(index)]);
  auto img = DecodeImage(*bytes);
  EXPECT_TRUE(img.ok());
  return img->pixels;
}

// Steps `nav` over the teach frames of `t` from frame 0 to its route's last key image's (or over the
// first `frames` of them): frame i at time i / fps, seen as view(i) (without `view`, the frame itself)
// with odometry(i) (without `odometry`, its true pose). Calls each(i, step) on every localized step,
// and stops at the first step that is not localized, when each returns false, or at a Step error (a
// test failure). Returns the last step taken; nullopt after a Step error.
std::optional<NavStep> StepTeachFrames(const testing::TeachMap& t, Navigator& nav, double fps,
                                       const std::function<bool(int64_t, const NavStep&)>& each,
                                       const std::function<cv::Mat(int64_t)>& view = nullptr,
                                       const std::function<Pose2(int64_t)>& odometry = nullptr, int64_t frames = -1) {
  if (frames < 0) frames = nav.route().keys.back().frame_index + 1;
  std::optional<NavStep> last;
  for (int64_t i = 0; i < frames; ++i) {
    auto step = nav.Step(view ? view(i) : TeachFrame(t, i), double(i) / fps,
                         odometry ? odometry(i) : t.truth[size_t(i)].pose);
    EXPECT_TRUE(step.ok()) << step.status().ToString();
    if (!step.ok()) return std::nullopt;
    last = *step;
    if (step->state != NavState::kLocalized || !each(i, *step)) break;
  }
  return last;
}

class NavigatorFamilies : public ::testing::TestWithParam<KeyFamily> {};

TEST_P(NavigatorFamilies, LoadsTheRouteWithItsFeatures) {
  const auto t = testing::MakeTeachMap(ShortRoom(), GetParam());
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  EXPECT_EQ(route->family, GetParam());
  ASSERT_GE(route->keys.size(), 3u);
  ASSERT_EQ(route->edges.size(), route->keys.size() - 1);
  for (size_t k = 0; k + 1 < route->keys.size(); ++k) {
    EXPECT_GT(route->edges[k].length_m, 0.0);
    EXPECT_GT(route->keys[k + 1].frame_index, route->keys[k].frame_index);
    if (GetParam() == KeyFamily::kLines) {
      EXPECT_GT(route->edges[k].lines_forward.size(), 10u);
    }
  }
  if (GetParam() == KeyFamily::kLinesPoints) {
    EXPECT_GT(route->keys[0].corners.size(), 50u);
    EXPECT_GT(route->keys[0].orb.size(), 50);
  }
  if (GetParam() == KeyFamily::kMi) {
    // ORB points for initial localization (NavRouteOptions::mi_points), none without them.
    EXPECT_GT(route->keys[0].orb.size(), 50);
    NavRouteOptions no_points;
    no_points.mi_points = false;
    const auto plain = Load(t.map, no_points);
    ASSERT_TRUE(plain);
    EXPECT_EQ(plain->keys[0].orb.size(), 0);
  }
}

TEST_P(NavigatorFamilies, InitialLocalizationFindsTheSegment) {
  const auto t = testing::MakeTeachMap(ShortRoom(), GetParam());
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  auto nav = Navigator::Create(route);
  ASSERT_TRUE(nav.ok()) << nav.status().ToString();
  // A frame between key images k and k + 1 of the teach run localizes to (k, k + 1), or to a
  // neighbouring pair when it lies next to one of them.
  int exact = 0, tried = 0;
  for (size_t k = 0; k + 1 < route->keys.size(); k += 1) {
    const int64_t mid = (route->keys[k].frame_index + route->keys[k + 1].frame_index) / 2;
    auto loc = (*nav)->Localize(TeachFrame(t, mid));
    ASSERT_TRUE(loc.ok()) << loc.status().ToString();
    EXPECT_TRUE(loc->ok) << "frame " << mid << " score " << loc->best_score;
    EXPECT_LE(std::abs(loc->prev - int(k)), 1) << "frame " << mid;
    exact += loc->prev == int(k);
    ++tried;
  }
  EXPECT_GE(exact, tried * 2 / 3);
}

// A shortlist that misses: every key image's global descriptor is swapped for the one half the
// route away, so the shortlist of 2 holds only key images far from the view. Its best shares few
// features; with shortlist_min_matches every key image is then scored and the right one found.
TEST_P(NavigatorFamilies, InitialLocalizationScoresTheWholeRouteWhenTheShortlistMisses) {
  const KeyFamily family = GetParam();
  if (family != KeyFamily::kLinesPoints) GTEST_SKIP() << "the lines + points case covers the feature count";
  const auto t = testing::MakeTeachMap(ShortRoom(), family);
  const auto loaded = Load(t.map);
  ASSERT_TRUE(loaded);
  auto swapped = std::make_shared<NavRoute>(*loaded);
  const size_t n = swapped->keys.size();
  ASSERT_GE(n, 6u);
  for (size_t k = 0; k < n; ++k) swapped->keys[k].thumbnail = loaded->keys[(k + n / 2) % n].thumbnail;
  int misled = 0, found = 0, whole = 0, tried = 0;
  double least_right = 1e9, most_misled = 0;
  NavigatorOptions off;
  off.tuning.localization.shortlist = 2;
  off.tuning.localization.shortlist_min_matches = 0;
  NavigatorOptions on_short = off;
  on_short.tuning.localization.shortlist_min_matches = NavigatorOptions().tuning.localization.shortlist_min_matches;
  const double threshold = on_short.tuning.localization.shortlist_min_matches;
  // Localize does not change a navigator's state: one of each serves every frame.
  auto a = Navigator::Create(swapped, off);
  auto b = Navigator::Create(swapped, on_short);
  ASSERT_TRUE(a.ok() && b.ok());
  for (size_t k = 0; k + 1 < n; ++k) {
    const int64_t mid = (loaded->keys[k].frame_index + loaded->keys[k + 1].frame_index) / 2;
    const cv::Mat view = TeachFrame(t, mid);
    auto la = (*a)->Localize(view);
    auto lb = (*b)->Localize(view);
    ASSERT_TRUE(la.ok() && lb.ok());
    ++tried;
    EXPECT_FALSE(la->whole_route);
    if (std::abs(la->prev - int(k)) > 1) {
      ++misled;
      most_misled = std::max(most_misled, la->best_score);
    }
    if (std::abs(lb->prev - int(k)) <= 1) {
      ++found;
      least_right = std::min(least_right, lb->best_score);
    }
    if (lb->whole_route) {
      ++whole;
      EXPECT_EQ(lb->candidates, int(n));
    }
  }
  std::printf("%s, %d frames: misled by the shortlist %d (best scores up to %.2f); with the fallback "
              "%d right (scores from %.2f), %d scored the whole route\n",
              KeyFamilyName(family), tried, misled, most_misled, found, least_right, whole);
  EXPECT_GE(misled, tried / 2);
  EXPECT_EQ(found, tried);
  EXPECT_GE(whole, misled);
  EXPECT_LT(most_misled, threshold);
}

// MI routes localize by the key images' ORB points (LocalizationTuning::mi_initial_points):
// a walker hides part of the view. With the left 40 % of each view covered by a dark figure,
// every frame between two key images still localizes to them (or a neighbouring pair) by points;
// the key image's own view localizes to it; a view with nothing to match (uniform) is scored by
// MI, and fails; with the option off MI scores every view.
TEST(Navigator, MiLocalizesByPointsAndByMiWhereThePointsShareTooFew) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  NavigatorOptions by_points, by_mi;
  by_mi.tuning.localization.mi_initial_points = false;
  auto points = Navigator::Create(route, by_points);
  auto mi = Navigator::Create(route, by_mi);
  ASSERT_TRUE(points.ok() && mi.ok());
  int tried = 0, right = 0;
  int least_points = 1 << 30;
  for (size_t k = 0; k + 1 < route->keys.size(); ++k) {
    const int64_t mid = (route->keys[k].frame_index + route->keys[k + 1].frame_index) / 2;
    cv::Mat view = TeachFrame(t, mid).clone();
    cv::rectangle(view, cv::Rect(0, view.rows / 6, view.cols * 4 / 10, view.rows * 5 / 6), cv::Scalar(40), cv::FILLED);
    auto loc = (*points)->Localize(view);
    ASSERT_TRUE(loc.ok());
    ++tried;
    EXPECT_TRUE(loc->by_points) << "frame " << mid << ": " << loc->best_score;
    if (loc->ok && std::abs(loc->prev - int(k)) <= 1) {
      ++right;
      least_points = std::min(least_points, int(loc->best_score));
    }
    if (k == 0) {
      auto by = (*mi)->Localize(view);
      ASSERT_TRUE(by.ok());
      EXPECT_FALSE(by->by_points);
      EXPECT_LE(by->best_score, 2.0);  // normalized MI, not a count of points
    }
  }
  std::printf("%d views, left 40 %% hidden: %d right by points (from %d points)\n", tried, right, least_points);
  EXPECT_EQ(right, tried);
  // The key image's own view: no motion at all, the essential matrix cannot be estimated, and the
  // points that did not move count (without that, key images 1-2 won).
  auto own = (*points)->Localize(TeachFrame(t, route->keys[0].frame_index));
  ASSERT_TRUE(own.ok());
  EXPECT_TRUE(own->by_points);
  EXPECT_EQ(own->best, 0);
  EXPECT_EQ(own->prev, 0);
  const cv::Mat uniform(route->keys[0].gray.size(), CV_8UC1, cv::Scalar(128));
  auto blank = (*points)->Localize(uniform);
  ASSERT_TRUE(blank.ok());
  EXPECT_FALSE(blank->by_points);
  EXPECT_FALSE(blank->ok);
}

// navd run, navd replay and RunNavSim load MI routes' ORB points only where initial localization
// uses them; every other route option passes through.
TEST(Navigator, RouteOptionsLoadMiPointsOnlyWhereLocalizationUsesThem) {
  NavRouteOptions ro;
  ro.family = KeyFamily::kMi;
  ro.max_orb = 321;
  NavigatorOptions o;
  EXPECT_TRUE(RouteOptionsFor(ro, o).mi_points);
  o.tuning.localization.mi_initial_points = false;
  EXPECT_FALSE(RouteOptionsFor(ro, o).mi_points);
  o.tuning.localization.mi_initial_points = true;
  ro.mi_points = false;  // the caller's own choice stands
  EXPECT_FALSE(RouteOptionsFor(ro, o).mi_points);
  const NavRouteOptions out = RouteOptionsFor(ro, o);
  EXPECT_EQ(out.family, KeyFamily::kMi);
  EXPECT_EQ(out.max_orb, 321);
}

// Key images of plain walls have no ORB points (the full-size corridor: 24 of 107). Where some
// have them the route still localizes by points (those without score 0); with none at all, by MI.
TEST(Navigator, MiLocalizesByPointsWhereSomeKeyImagesHaveNone) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto loaded = Load(t.map);
  ASSERT_TRUE(loaded);
  const size_t n = loaded->keys.size();
  ASSERT_GE(n, 6u);
  auto some = std::make_shared<NavRoute>(*loaded);
  for (size_t k = n - 2; k < n; ++k) some->keys[k].orb = DescribedPoints{};
  auto none = std::make_shared<NavRoute>(*loaded);
  for (auto& key : none->keys) key.orb = DescribedPoints{};
  auto with_some = Navigator::Create(some);
  auto with_none = Navigator::Create(none);
  ASSERT_TRUE(with_some.ok() && with_none.ok());
  int right = 0, tried = 0, scored_without = 0;
  for (size_t k = 0; k + 3 < n; ++k) {
    const int64_t mid = (loaded->keys[k].frame_index + loaded->keys[k + 1].frame_index) / 2;
    auto loc = (*with_some)->Localize(TeachFrame(t, mid));
    ASSERT_TRUE(loc.ok());
    ++tried;
    EXPECT_TRUE(loc->by_points) << "frame " << mid;
    right += loc->ok && std::abs(loc->prev - int(k)) <= 1;
    for (const auto& [position, score] : loc->scores) {
      if (position >= int(n) - 2) {
        EXPECT_EQ(score, 0.0) << "key image " << position << " has no points";
        ++scored_without;
      }
    }
  }
  EXPECT_EQ(right, tried);
  EXPECT_GT(scored_without, 0);  // the check above ran
  auto by_mi = (*with_none)->Localize(TeachFrame(t, loaded->keys[1].frame_index));
  ASSERT_TRUE(by_mi.ok());
  EXPECT_FALSE(by_mi->by_points);
  EXPECT_TRUE(by_mi->ok);
}

TEST_P(NavigatorFamilies, LawTurnsTowardsTheTaughtHeading) {
  const auto t = testing::MakeTeachMap(ShortRoom(), GetParam());
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  auto world = sim::LoadWorld(t.world_file);
  ASSERT_TRUE(world.ok());
  sim::Renderer renderer(*world, sim::DefaultSimCamera());
  // At the true pose of the teach frame a third of the way from key 1 to key 2, yawed left then
  // right: the law must turn back (right, then left).
  const int64_t f = route->keys[1].frame_index + (route->keys[2].frame_index - route->keys[1].frame_index) / 3;
  const Pose2 truth = t.truth[size_t(f)].pose;
  for (const double yaw : {0.08, -0.08}) {
    auto nav = Navigator::Create(route);
    ASSERT_TRUE(nav.ok());
    ASSERT_TRUE((*nav)->StartAt(1).ok());
    sim::FrameEffects fx;
    fx.frame = 1;
    const cv::Mat img = renderer.Render({truth.x, truth.y, truth.theta + yaw}, 0.0, fx);
    auto step = (*nav)->Step(img, 0.0);
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    EXPECT_EQ(step->state, NavState::kLocalized);
    EXPECT_LT(step->omega_law * yaw, 0) << "yaw " << yaw << " omega " << step->omega_law;
    EXPECT_GT(std::abs(step->omega_law), 0.3 * std::abs(yaw)) << "yaw " << yaw;
  }
}

TEST_P(NavigatorFamilies, TeachFramesInOrderVisitEveryKeyImage) {
  const auto t = testing::MakeTeachMap(ShortRoom(), GetParam());
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  auto nav = Navigator::Create(route);
  ASSERT_TRUE(nav.ok());
  int last_prev = 0;
  // Odometry of the teach run so that the end-of-route rule can measure the last edge.
  const std::optional<NavStep> end = StepTeachFrames(t, **nav, 15.0, [&](int64_t i, const NavStep& step) {
    EXPECT_GE(step.prev, last_prev) << "frame " << i;
    EXPECT_LE(step.prev, last_prev + 1) << "frame " << i;
    // I_P is never far ahead of the current frame: a few frames plus half the distance from
    // the key image before it (the three-view rule may fire early between distant key images).
    if (step.prev > 0) {
      const int64_t spacing =
          route->keys[size_t(step.prev)].frame_index - route->keys[size_t(step.prev - 1)].frame_index;
      EXPECT_LE(route->keys[size_t(step.prev)].frame_index, i + 5 + spacing / 2) << "frame " << i;
    }
    last_prev = step.prev;
    return true;
  });
  ASSERT_TRUE(end);
  const NavState last = end->state;
  if (last != NavState::kLocalized) {
    ASSERT_EQ(last, NavState::kEnd) << end->reason;
    last_prev = end->prev;
  }
  // The teach frames end at the last key image. Switching onto the last segment happens when
  // the robot passes the key image before it (lines: the three-view rule) or about halfway past
  // it (MI: MI(I_a, I_NN) > MI(I_a, I_N); lines+points: the relative pose or the two-view rule);
  // the end rule then drives the last edge's odometry length, which the remaining teach frames
  // may not cover. The closed-loop runs (libmap/navsim) check the stop at the end.
  EXPECT_EQ(last_prev, int(route->keys.size()) - 2);
  EXPECT_EQ(last, NavState::kEnd);
  EXPECT_EQ((*nav)->key_switches(), int(route->keys.size()) - 2);
}

INSTANTIATE_TEST_SUITE_P(Families, NavigatorFamilies,
                         ::testing::Values(KeyFamily::kLines, KeyFamily::kLinesPoints, KeyFamily::kMi),
                         [](const ::testing::TestParamInfo<KeyFamily>& p) {
                           std::string n = KeyFamilyName(p.param);
                           return n == "lines+points" ? std::string("LinesPoints") : n == "lines" ? std::string("Lines") : std::string("Mi");
                         });

// Where the view shows nothing (a blank wall), the odometry rule switches, and on at once over
// every edge the odometry is past: one edge per switch fell behind short edges.
TEST(Navigator, OdometryRuleCatchesUpOverShortEdges) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLines);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  NavigatorOptions o;
  auto nav = Navigator::Create(route, o);
  ASSERT_TRUE(nav.ok());
  // Teach frames until the first switch: the odometry rule needs one (it is not armed after an
  // initial localization).
  int64_t i = 0;
  int prev = 0;
  for (; i < 60 && prev < 2; ++i) {
    auto step = (*nav)->Step(TeachFrame(t, i), double(i) / 15.0, t.truth[size_t(i)].pose);
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    ASSERT_EQ(step->state, NavState::kLocalized) << "frame " << i;
    prev = step->prev;
  }
  ASSERT_GE(prev, 2);
  // Then a blank view while the odometry says the robot went on 1 m along the path (+x).
  Pose2 pose = t.truth[size_t(i - 1)].pose;
  pose.x += 1.0;
  const cv::Mat blank(TeachFrame(t, 0).size(), CV_8U, cv::Scalar(128));
  const int switches = (*nav)->key_switches();
  NavStep last;
  for (int k = 0; k < 2; ++k) {
    auto step = (*nav)->Step(blank, double(i + k) / 15.0, pose);
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    last = *step;
  }
  EXPECT_EQ(last.switch_rule, std::string("odometry"));
  ASSERT_GE(last.prev, prev + 2) << "one edge per switch";
  EXPECT_EQ((*nav)->key_switches() - switches, last.prev - prev);
  // It stops at the edge the robot is on: the robot (the key images' odometry frame starts at the
  // teach start, the path runs along +x there) past I_P by less than the edge's length (and the
  // odometry is the truth here; 5 cm for where the image switch before it came).
  const double robot_x = pose.x - t.truth[0].pose.x;
  const NavKey& kp = route->keys[size_t(last.prev)];
  ASSERT_TRUE(kp.odometry);
  const double len = route->edges[size_t(last.prev)].length_m;
  EXPECT_LT(kp.odometry->x, robot_x);
  EXPECT_LT(robot_x - kp.odometry->x, len + 0.05)
      << "I_P at " << kp.odometry->x << " m, the robot at " << robot_x << " m";
}

// The taught path's curvature over edge k: the key images' odometry heading change over its length.
double EdgeCurvature(const NavRoute& route, size_t k) {
  return std::remainder(route.keys[k + 1].odometry->theta - route.keys[k].odometry->theta, 2 * M_PI) /
         route.edges[k].length_m;
}

// Starts a navigator at segment k and steps it on the teach frames of key image k and the one
// after; returns the speed commanded on the first and the feed-forward of the second (the
// feed-forward is the curvature times the speed commanded on the frame before). Fails the test
// when the segment changed under it.
std::optional<std::pair<double, double>> FeedForwardAt(std::shared_ptr<const NavRoute> route,
                                                       const testing::TeachMap& t, size_t k) {
  auto nav = Navigator::Create(std::move(route));
  EXPECT_TRUE(nav.ok());
  if (!nav.ok() || !(*nav)->StartAt(int(k)).ok()) return std::nullopt;
  const int64_t f = (*nav)->route().keys[k].frame_index;
  auto a = (*nav)->Step(TeachFrame(t, f), 0.0, t.truth[size_t(f)].pose);
  EXPECT_TRUE(a.ok()) << a.status().ToString();
  if (!a.ok()) return std::nullopt;
  auto b = (*nav)->Step(TeachFrame(t, f + 1), 1.0 / 15, t.truth[size_t(f + 1)].pose);
  EXPECT_TRUE(b.ok()) << b.status().ToString();
  if (!b.ok()) return std::nullopt;
  EXPECT_EQ(b->state, NavState::kLocalized);
  EXPECT_EQ(b->prev, int(k)) << "it switched: the segment changed under the test";
  EXPECT_GT(a->v, 0.0);
  return std::make_pair(a->v, b->omega_feedforward);
}

// The curvature fed forward: (I_P, I_N)'s for lines; for MI, whose rule holds (I_P, I_N) from the
// middle of that edge to the middle of the next, the mean of the two edges'.
TEST(Navigator, CurvatureFeedForwardOfEachFamily) {
  for (const KeyFamily family : {KeyFamily::kLines, KeyFamily::kMi}) {
    SCOPED_TRACE(KeyFamilyName(family));
    const auto t = testing::MakeTeachMap(ShortRoom(), family);
    const auto route = Load(t.map);
    ASSERT_TRUE(route);
    ASSERT_GE(route->keys.size(), 4u);
    // The segment whose two edges bend the most differently (the test tells the rules apart).
    size_t k = 0;
    for (size_t j = 0; j + 2 < route->keys.size(); ++j) {
      const auto d = [&](size_t i) { return std::abs(EdgeCurvature(*route, i) - EdgeCurvature(*route, i + 1)); };
      if (route->edges[j].length_m > 0.02 && route->edges[j + 1].length_m > 0.02 && d(j) > d(k)) k = j;
    }
    const double first = EdgeCurvature(*route, k), mean = 0.5 * (first + EdgeCurvature(*route, k + 1));
    ASSERT_GT(std::abs(first - mean), 1e-3) << "the teach run's edges all bend alike";
    const auto vf = FeedForwardAt(route, t, k);
    ASSERT_TRUE(vf);
    EXPECT_NEAR(vf->second, vf->first * (family == KeyFamily::kMi ? mean : first), 1e-9);
  }
}

// An edge of 2 cm or less (facing plain walls every teach frame becomes a key image) carries no
// usable heading change: the curvature then spans on to the next key image.
TEST(Navigator, CurvatureSpansEdgesOfTwoCentimetresOrLess) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLines);
  const auto loaded = Load(t.map);
  ASSERT_TRUE(loaded);
  ASSERT_GE(loaded->keys.size(), 5u);
  auto route = std::make_shared<NavRoute>(*loaded);
  const size_t k = 1;
  // Edge k made 1.5 cm long, edge k + 1 as it is, with a heading change over both.
  route->edges[k].length_m = 0.015;
  route->keys[k + 1].odometry->theta = route->keys[k].odometry->theta + 0.001;
  route->keys[k + 2].odometry->theta = route->keys[k].odometry->theta + 0.05;
  const double expected = 0.05 / (0.015 + route->edges[k + 1].length_m);
  const auto vf = FeedForwardAt(route, t, k);
  ASSERT_TRUE(vf);
  EXPECT_NEAR(vf->second, vf->first * expected, 1e-9);
}

// MI's switches wait for the odometry (min_switch_fraction of the way to the next switch's place,
// halfway to I_NN): teach frames shown while the odometry stands still do not move I_P on after a
// switch, and once the odometry moves with them it switches again. This is the rule without the
// place along the edge (expansion_gain 0): with it, the view's zoom moves the place on as the
// frames do, and the switches follow it.
TEST(Navigator, MiSwitchesWaitForTheOdometry) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  ASSERT_GE(route->keys.size(), 5u);
  NavigatorOptions options;
  options.tuning.mi.place_gain = 0;
  auto nav = Navigator::Create(route, options);
  ASSERT_TRUE(nav.ok());
  // Teach frames with their odometry until the first switch (the gate is not armed after the
  // initial localization, which sets the place within the edge unknown).
  int64_t i = 0;
  int prev = -1;
  for (; i < 120; ++i) {
    auto step = (*nav)->Step(TeachFrame(t, i), double(i) / 15.0, t.truth[size_t(i)].pose);
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    ASSERT_EQ(step->state, NavState::kLocalized) << "frame " << i;
    if (prev >= 0 && step->switched) {
      prev = step->prev;
      break;
    }
    prev = step->prev;
  }
  ASSERT_LT(i, 120) << "no switch";
  ASSERT_LT(prev + 3, int(route->keys.size()));
  // The frames up to I_NN's and on to the key image after it, the odometry frozen at the switch.
  const Pose2 frozen = t.truth[size_t(i)].pose;
  const int64_t to = route->keys[size_t(prev + 2)].frame_index;
  int64_t j = i + 1;
  for (; j <= to; ++j) {
    auto step = (*nav)->Step(TeachFrame(t, j), double(j) / 15.0, frozen);
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    ASSERT_EQ(step->prev, prev) << "frame " << j << " switched (rule " << step->switch_rule << ") with no odometry";
  }
  // The odometry catches up with the frames: it switches on.
  bool switched = false;
  for (int k = 0; k < 3 && !switched; ++k, ++j) {
    auto step = (*nav)->Step(TeachFrame(t, j), double(j) / 15.0, t.truth[size_t(j)].pose);
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    switched = step->prev > prev;
  }
  EXPECT_TRUE(switched);
}

// Where teach frame i truly lies along the edge from key image k to k + 1 of the route: its
// projection on the edge's chord from I_P's teach place, as a fraction of the edge (0 at I_P,
// 1 at I_N; 0 on an edge of no length), and the edge's length (m).
struct TrueEdgePlace {
  double fraction, length_m;
};
TrueEdgePlace TruePlaceAlongEdge(const testing::TeachMap& t, const NavRoute& route, int k, int64_t i) {
  const Pose2& a = t.truth[size_t(route.keys[size_t(k)].frame_index)].pose;
  const Pose2& b = t.truth[size_t(route.keys[size_t(k + 1)].frame_index)].pose;
  const Pose2& x = t.truth[size_t(i)].pose;
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const double dot = (x.x - a.x) * (b.x - a.x) + (x.y - a.y) * (b.y - a.y);
  return {len > 0 ? dot / (len * len) : 0.0, len};
}

// The error (m) of the place along (I_P, I_N) against the teach frames between the two key
// images, on the frames that measure it: the true fraction is the frame's distance from I_P's
// place over the edge's. Sorted. With `turning`, only on edges whose true heading changes by more
// than 0.05 rad.
std::vector<double> EdgeFractionErrors(KeyFamily family, const testing::TeachSpec& spec = ShortRoom(),
                                       bool turning = false, const NavigatorOptions& options = {}) {
  std::vector<double> error;
  const auto t = testing::MakeTeachMap(spec, family);
  const auto route = Load(t.map);
  EXPECT_TRUE(route);
  if (!route) return error;
  auto nav = Navigator::Create(route, options);
  EXPECT_TRUE(nav.ok());
  if (!nav.ok()) return error;
  int prev = -1;
  StepTeachFrames(t, **nav, spec.fps, [&](int64_t i, const NavStep& step) {
    // Measured against the pair held before this frame's switch.
    if (step.edge_fraction && prev >= 0 && !step.switched) {
      const Pose2& a = t.truth[size_t(route->keys[size_t(prev)].frame_index)].pose;
      const Pose2& b = t.truth[size_t(route->keys[size_t(prev + 1)].frame_index)].pose;
      const TrueEdgePlace truth = TruePlaceAlongEdge(t, *route, prev, i);
      if (!turning || std::abs(std::remainder(b.theta - a.theta, 2 * M_PI)) > 0.05) {
        error.push_back(std::abs(*step.edge_fraction - truth.fraction) * truth.length_m);
      }
    }
    prev = step.prev;
    return true;
  });
  std::sort(error.begin(), error.end());
  return error;
}

// Lines: the expansion of near-vertical lines between I_P, I_a and I_N.
TEST(Navigator, EdgeFractionFollowsTheTeachFrames) {
  const std::vector<double> error = EdgeFractionErrors(KeyFamily::kLines);
  ASSERT_GE(error.size(), 20u);
  EXPECT_LT(error[error.size() / 2], 0.02) << "median error (m) over " << error.size() << " frames";
  EXPECT_LT(error[error.size() * 9 / 10], 0.06) << "90th percentile (m)";
}

// Lines + points: where the lines do not tell the place, the corners' expansion does
// (PointsEdgeFraction). The CI room's teach run (20 s at 7.5 frames/s), whose views hold too few
// near-vertical lines for EdgeFraction.
TEST(Navigator, LinesPointsEdgeFractionFollowsTheTeachFrames) {
  const std::vector<double> error = EdgeFractionErrors(KeyFamily::kLinesPoints, ShortRoomAtCiRate());
  std::printf("lines + points place: %zu measures, median %.4f m, p90 %.4f m\n", error.size(),
              error.empty() ? -1.0 : error[error.size() / 2], error.empty() ? -1.0 : error[error.size() * 9 / 10]);
  ASSERT_GE(error.size(), 20u);
  EXPECT_LT(error[error.size() / 2], 0.02) << "median error (m) over " << error.size() << " frames";
  EXPECT_LT(error[error.size() * 9 / 10], 0.06) << "90th percentile (m)";
}

// A pair of corners of I_P and I_N met in the view counts for the corners' place only where it
// fits the edge's epipolar geometry (PlaceTuning::corner_pair_epipolar_px). On the teach
// frames, without the view's light change, the true pairs fit it: within 4 px the place is
// measured about as often as without the check, and as well; no pair fits within 0.01 px, and
// only the lines measure it then.
TEST(Navigator, LinesPointsCornerPairsFitTheEdgesEpipolarGeometry) {
  auto errors = [](double px) {
    NavigatorOptions o;
    o.tuning.place.corner_pair_epipolar_px = px;
    return EdgeFractionErrors(KeyFamily::kLinesPoints, ShortRoomAtCiRate(), false, o);
  };
  const std::vector<double> off = errors(0.0), within4 = errors(4.0), within001 = errors(0.01);
  std::printf("place measures: %zu without the check, %zu within 4 px (median %.4f m), %zu within 0.01 px\n",
              off.size(), within4.size(), within4.empty() ? -1.0 : within4[within4.size() / 2], within001.size());
  ASSERT_GE(off.size(), 20u);
  EXPECT_GE(within4.size(), off.size() * 8 / 10);
  ASSERT_FALSE(within4.empty());
  EXPECT_LT(within4[within4.size() / 2], 0.02);
  EXPECT_LT(within001.size(), off.size() / 4);
}

// The place the navigator keeps against the teach frames' truth after the odometry slips: from
// frame `slip_at` on, the odometry is `slip_m` ahead along the heading there (wheels spinning on
// the spot). Returns |place_m - true| (m) on each localized frame from `slip_at` on: the true
// place is the frame's distance along the edge (I_P, I_N) held, from I_P's teach place.
std::vector<double> PlaceErrorsAfterASlip(const NavigatorOptions& o, double slip_m, int64_t& slip_at) {
  std::vector<double> error;
  const auto t = testing::MakeTeachMap(ShortRoomAtCiRate(), KeyFamily::kLinesPoints);
  const auto route = Load(t.map);
  EXPECT_TRUE(route);
  if (!route) return error;
  auto nav = Navigator::Create(route, o);
  EXPECT_TRUE(nav.ok());
  if (!nav.ok()) return error;
  const int64_t frames = route->keys.back().frame_index + 1;
  slip_at = frames * 2 / 5;
  const double heading = t.truth[size_t(slip_at)].pose.theta;
  const auto slipped = [&](int64_t i) {
    Pose2 odometry = t.truth[size_t(i)].pose;
    if (i >= slip_at) {
      odometry.x += slip_m * std::cos(heading);
      odometry.y += slip_m * std::sin(heading);
    }
    return odometry;
  };
  const auto each = [&](int64_t i, const NavStep& step) {
    if (i == slip_at) {
      EXPECT_TRUE(step.place_known) << "the place is known where the odometry slips";
    }
    if (i < slip_at) return true;
    const TrueEdgePlace truth = TruePlaceAlongEdge(t, *route, step.prev, i);
    error.push_back(std::abs(step.place_m - truth.fraction * truth.length_m));
    return true;
  };
  StepTeachFrames(t, **nav, 7.5, each, nullptr, slipped);
  return error;
}

// Where the place is known, the corners' measures its gate leaves out (more than 15 % of the
// edge plus 2 cm from it) re-set it once place_recover_votes of them in a row agree: after the
// odometry slips 0.25 m ahead mid-route, the place is back within a few centimetres of the truth
// within 30 frames; never re-set (0), the place stays off by the slip.
TEST(Navigator, LinesPointsPlaceRecoversFromAnOdometrySlip) {
  auto late_errors = [](int votes) {
    NavigatorOptions o;
    o.tuning.place.place_recover_votes = votes;
    int64_t slip_at = 0;
    std::vector<double> e = PlaceErrorsAfterASlip(o, 0.25, slip_at);
    EXPECT_GT(e.size(), 40u);
    // The first frame after the slip: the place is ahead by it.
    if (!e.empty()) {
      EXPECT_GT(e.front(), 0.15) << "frame " << slip_at;
    }
    if (e.size() > 30) e.erase(e.begin(), e.begin() + 30);
    std::sort(e.begin(), e.end());
    return e;
  };
  const std::vector<double> recovered = late_errors(6), never = late_errors(0);
  ASSERT_FALSE(recovered.empty());
  ASSERT_FALSE(never.empty());
  std::printf("place error 30 frames and more after a 0.25 m slip: median %.3f m (%zu frames) re-set after 6, "
              "%.3f m never re-set\n",
              recovered[recovered.size() / 2], recovered.size(), never[never.size() / 2]);
  EXPECT_LT(recovered[recovered.size() / 2], 0.04);
  EXPECT_GT(never[never.size() / 2], 0.15);
}

// The points' law (7.6) on the teach frames of the room's first turn against the true rotation
// it should turn by, w_N (theta_N - theta) + w_NN (theta_NN - theta) (lambda 1, the teach run's
// headings): |omega_points - that| per frame where the rotation is over 0.06 rad, sorted.
std::vector<double> PointsLawErrorsInTurns(double turned_first_track_rad) {
  const testing::TeachSpec spec = ShortRoomAtCiRate();
  std::vector<double> error;
  const auto t = testing::MakeTeachMap(spec, KeyFamily::kLinesPoints);
  const auto route = Load(t.map);
  EXPECT_TRUE(route);
  if (!route) return error;
  NavigatorOptions o;
  o.tuning.lines_points_weighted.turned_first_track_rad = turned_first_track_rad;  // the law is the weighted one
  auto nav = Navigator::Create(route, o);
  EXPECT_TRUE(nav.ok());
  if (!nav.ok()) return error;
  const auto theta = [&](int key) { return t.truth[size_t(route->keys[size_t(key)].frame_index)].pose.theta; };
  StepTeachFrames(t, **nav, spec.fps, [&](int64_t i, const NavStep& step) {
    if (!step.omega_points || step.next + 1 >= int(route->keys.size())) return true;
    const Pose2& x = t.truth[size_t(i)].pose;
    const double to_n = std::remainder(theta(step.next) - x.theta, 2 * M_PI);
    const double to_nn = std::remainder(theta(step.next + 1) - x.theta, 2 * M_PI);
    const double want = 0.7 * to_n + 0.3 * to_nn;
    if (std::abs(want) > 0.06) error.push_back(std::abs(*step.omega_points - want));
    return true;
  });
  std::sort(error.begin(), error.end());
  return error;
}

// Lines + points: from no motion KLT loses the corners of a key image turned from the view
// further than its pyramid reaches and keeps some stuck at no motion, which the essential
// matrix's RANSAC cannot tell from a pure translation: in turns the points' law sees little of
// the rotation (on the first frame after a switch it reads about 0). Where the first track is made
// from no motion and from where the images' shift puts the corners, each corner keeping the
// better match (the weighted law's NavProfile::turned_first_track_rad), more of the tracks follow
// the turn.
TEST(Navigator, LinesPointsTurnedFirstTracksLetThePointsLawSeeTurns) {
  const std::vector<double> off = PointsLawErrorsInTurns(0);
  const std::vector<double> turned =
      PointsLawErrorsInTurns(NavigatorOptions{}.tuning.lines_points_weighted.turned_first_track_rad);
  const auto within = [](const std::vector<double>& e) {
    return double(std::count_if(e.begin(), e.end(), [](double x) { return x < 0.03; })) / double(std::max<size_t>(e.size(), 1));
  };
  const auto mean = [](const std::vector<double>& e) {
    return e.empty() ? -1.0 : std::accumulate(e.begin(), e.end(), 0.0) / double(e.size());
  };
  std::printf("points' law in turns within 0.03 rad/s of the rotation: %.2f of %zu frames from no motion (mean off "
              "by %.4f), %.2f of %zu from both, the better match kept (mean %.4f)\n",
              within(off), off.size(), mean(off), within(turned), turned.size(), mean(turned));
  ASSERT_GE(off.size(), 10u);
  EXPECT_LT(within(off), 0.15);
  // From both, half of the frames are within 0.03 rad/s and the others as far off as from no
  // motion (0.07-0.11 rad/s): the mean is lower.
  ASSERT_GE(turned.size(), 10u);
  EXPECT_GT(within(turned), 0.3);
  EXPECT_LT(mean(turned), mean(off));
}

// MI maps keep no lines: the zoom of the view towards I_P and I_N (RegisterMiZoom; by default,
// PlaceTuning::mi_place_both_keys) or towards I_N against the zoom of the edge itself,
// on the edges where it is measured (straight ones) and kept (the gate).
TEST(Navigator, MiEdgeFractionFollowsTheTeachFrames) {
  NavigatorOptions next_only;
  next_only.tuning.place.mi_place_both_keys = false;
  const std::vector<double> both = EdgeFractionErrors(KeyFamily::kMi);
  const std::vector<double> next = EdgeFractionErrors(KeyFamily::kMi, ShortRoom(), false, next_only);
  // The sorted errors' element at q of their count (the indices the test held before both estimates).
  const auto at = [](const std::vector<double>& e, double q) { return e.empty() ? -1.0 : e[size_t(q * double(e.size()))]; };
  std::printf("MI place: towards I_P and I_N %zu measures, median %.4f m, p90 %.4f m; towards I_N against the edge's "
              "zoom %zu, %.4f m, %.4f m\n",
              both.size(), at(both, 0.5), at(both, 0.9), next.size(), at(next, 0.5), at(next, 0.9));
  for (const auto* error : {&both, &next}) {
    ASSERT_GE(error->size(), 20u);
    EXPECT_LT(at(*error, 0.5), 0.025) << "median error (m) over " << error->size() << " frames";
    EXPECT_LT(at(*error, 0.9), 0.08) << "90th percentile (m)";
  }
  // The option measures another place, not the same one.
  EXPECT_NE(both, next);
}

// In a turn the zoom is measured where the edge expands by 5 % or more (see MiEdgeZoomUsable):
// the room's long curve had no place along it otherwise. The room's first 7 m, where the curve's
// edges expand by that much (the short room's part of it expands by less), at 7.5 frames/s.
TEST(Navigator, MiEdgeFractionFollowsTheTeachFramesInTurns) {
  testing::TeachSpec spec = ShortRoom();
  spec.max_seconds = 24;
  spec.fps = 7.5;
  const std::vector<double> error = EdgeFractionErrors(KeyFamily::kMi, spec, true);
  ASSERT_GE(error.size(), 10u);
  EXPECT_LT(error[error.size() / 2], 0.025) << "median error (m) over " << error.size() << " frames";
  EXPECT_LT(error[error.size() * 9 / 10], 0.08) << "90th percentile (m)";
}

// Normalized MI with I_N along the teach frames, each dimmed by `gain` (a light change), first
// frames up to the route's 40th % (the straight side and the first turn of the short room).
std::vector<double> DimmedMiWithNext(const NavRouteOptions& ro, double gain) {
  std::vector<double> mi;
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto route = Load(t.map, ro);
  if (!route) return mi;
  auto nav = Navigator::Create(route);
  EXPECT_TRUE(nav.ok());
  if (!nav.ok()) return mi;
  const auto dimmed = [&](int64_t i) {
    cv::Mat dim;
    TeachFrame(t, i).convertTo(dim, CV_8U, gain);
    return dim;
  };
  const auto each = [&](int64_t, const NavStep& step) {
    mi.push_back(step.mi_n);
    return true;
  };
  StepTeachFrames(t, **nav, 15.0, each, dimmed, nullptr, route->keys.back().frame_index * 4 / 10);
  std::sort(mi.begin(), mi.end());
  return mi;
}

// MI's bins are fixed over 0..255: under a light gain of 0.7 the view fills fewer of them, its
// self-MI falls and normalized MI runs above 1, so the switching rules' epsilon and "higher"
// compare numbers of another scale. With the images' gain normalized, normalized MI with I_N
// under light 0.7 is what it is under the teach light.
TEST(Navigator, MiUnderADimmerLightScoresAsUnderTheTeachLight) {
  NavRouteOptions normalized, plain;
  plain.mi_gain_normalize = false;
  const auto teach = DimmedMiWithNext(normalized, 1.0), dim = DimmedMiWithNext(normalized, 0.7),
             dim_plain = DimmedMiWithNext(plain, 0.7);
  ASSERT_GE(teach.size(), 20u);
  ASSERT_EQ(dim.size(), teach.size());
  ASSERT_EQ(dim_plain.size(), teach.size());
  const auto median = [](const std::vector<double>& v) { return v[v.size() / 2]; };
  std::printf("median normalized MI with I_N: teach light %.3f, light 0.7 %.3f (not normalized: %.3f)\n", median(teach),
              median(dim), median(dim_plain));
  EXPECT_NEAR(median(dim), median(teach), 0.05);
  EXPECT_GT(std::abs(median(dim_plain) - median(teach)), 0.1);
}

// MI's "both below epsilon" rule moves on past a key image that no longer registers. Right after
// an initial localization it is the view hidden (a walker in front of the camera), not a key
// image passed: it waits until the robot has driven the switch gate.
TEST(Navigator, MiLowRuleWaitsForTheOdometryAfterAnInitialLocalization) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  ASSERT_GE(route->keys.size(), 6u);
  auto nav = Navigator::Create(route);
  ASSERT_TRUE(nav.ok());
  const int64_t mid = (route->keys[3].frame_index + route->keys[4].frame_index) / 2;
  Pose2 odometry = t.truth[size_t(mid)].pose;
  auto first = (*nav)->Step(TeachFrame(t, mid), 0.0, odometry);
  ASSERT_TRUE(first.ok());
  ASSERT_EQ(first->state, NavState::kLocalized);
  const int prev = first->prev;
  const cv::Mat hidden(TeachFrame(t, mid).size(), CV_8UC1, cv::Scalar(128));
  // Standing still behind a uniform view: the rule holds on every frame but does not switch.
  int frame = 1;
  for (; frame <= 4; ++frame) {
    auto step = (*nav)->Step(hidden, frame / 15.0, odometry);
    ASSERT_TRUE(step.ok());
    EXPECT_STREQ(step->switch_rule, "mi-low");
    EXPECT_FALSE(step->switched) << "frame " << frame;
    EXPECT_EQ(step->prev, prev);
  }
  // Once the robot has driven past the gate (0.25 m at most), it moves on.
  odometry.x += 0.3 * std::cos(odometry.theta);
  odometry.y += 0.3 * std::sin(odometry.theta);
  bool switched = false;
  for (; frame <= 7 && !switched; ++frame) {
    auto step = (*nav)->Step(hidden, frame / 15.0, odometry);
    ASSERT_TRUE(step.ok());
    switched = step->switched;
  }
  EXPECT_TRUE(switched);
}

// The last metre of a route faces its end wall, whose views share little with the key images.
// MI, with the place along the edge known: when the view says nothing at all over the last
// 0.7 m (a uniform gray image), the robot finishes on odometry and stops at the end; it is not
// lost (it was, after lost_seconds of collapsed MI, before the place was trusted there).
TEST(Navigator, MiFinishesTheLastMetreOnOdometryWhenTheViewSaysNothing) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  // Lost after 0.4 s of collapse: shorter than the time between two switches on the short room's
  // last edges (each switch restarts the count), as on the full-size corridor's 0.48 m edges.
  NavigatorOptions options;
  options.settings.lost_seconds = 0.4;
  auto nav = Navigator::Create(route, options);
  ASSERT_TRUE(nav.ok());
  const int64_t last = route->keys.back().frame_index;
  // The teach frame 0.7 m before the last key image's place (by the true path).
  int64_t cut = last;
  for (double along = 0; cut > 0 && along < 0.7; --cut) {
    const Pose2& a = t.truth[size_t(cut)].pose;
    const Pose2& b = t.truth[size_t(cut - 1)].pose;
    along += std::hypot(a.x - b.x, a.y - b.y);
  }
  ASSERT_GT(cut, 30);
  const cv::Mat gray(TeachFrame(t, 0).size(), TeachFrame(t, 0).type(), cv::Scalar::all(128));
  bool ended = false;
  for (int64_t i = 0; i < last + 20 && !ended; ++i) {
    Pose2 pose = t.truth[size_t(std::min<int64_t>(i, int64_t(t.truth.size()) - 1))].pose;
    if (i >= int64_t(t.truth.size())) {  // on past the teach run, 2 cm a frame
      const double d = 0.02 * double(i - int64_t(t.truth.size()) + 1);
      pose.x += d * std::cos(pose.theta);
      pose.y += d * std::sin(pose.theta);
    }
    auto step = (*nav)->Step(i < cut ? TeachFrame(t, i) : gray, double(i) / 15.0, pose);
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    ASSERT_NE(step->state, NavState::kLost) << "frame " << i << " (gray from " << cut << "): " << step->reason;
    ASSERT_NE(step->state, NavState::kFailed) << "frame " << i << ": " << step->reason;
    if (step->state == NavState::kEnd) {
      ended = true;
      // At the end of the route: within 0.1 m of the last key image's place.
      const Pose2& k = t.truth[size_t(last)].pose;
      EXPECT_LT(std::hypot(pose.x - k.x, pose.y - k.y), 0.1) << "ended at frame " << i;
    }
  }
  EXPECT_TRUE(ended);
}

// Over the short room's teach frames: the turning frames (feed-forward above 0.02 rad/s) where
// options `b` change omega_law from options `a`, and how many of them it turns further into the
// turn (towards the feed-forward's sign).
std::pair<int, int> IntoTheTurn(const NavigatorOptions& a_options, const NavigatorOptions& b_options,
                                KeyFamily family = KeyFamily::kLines) {
  const auto t = testing::MakeTeachMap(ShortRoom(), family);
  const auto route = Load(t.map);
  EXPECT_TRUE(route);
  if (!route) return {0, 0};
  auto a = Navigator::Create(route, a_options), b = Navigator::Create(route, b_options);
  EXPECT_TRUE(a.ok() && b.ok());
  if (!a.ok() || !b.ok()) return {0, 0};
  int turning = 0, into_turn = 0;
  const int64_t frames = route->keys.back().frame_index + 1;
  for (int64_t i = 0; i < frames; ++i) {
    auto sa = (*a)->Step(TeachFrame(t, i), double(i) / 15.0, t.truth[size_t(i)].pose);
    auto sb = (*b)->Step(TeachFrame(t, i), double(i) / 15.0, t.truth[size_t(i)].pose);
    EXPECT_TRUE(sa.ok() && sb.ok());
    if (!sa.ok() || !sb.ok()) break;
    if (sa->state != NavState::kLocalized || sb->state != NavState::kLocalized) break;
    const double changed = sb->omega_law - sa->omega_law;
    if (sa->prev != sb->prev || std::abs(sa->omega_feedforward) < 0.02 || std::abs(changed) < 1e-6) continue;
    ++turning;
    if (changed * sa->omega_feedforward > 0) ++into_turn;
  }
  return {turning, into_turn};
}

// `b` turns further into the turn than `a` on at least 90 % of the (at least 10) turning frames.
void ExpectFurtherIntoTheTurn(const NavigatorOptions& a, const NavigatorOptions& b,
                              KeyFamily family = KeyFamily::kLines) {
  const auto [turning, into_turn] = IntoTheTurn(a, b, family);
  ASSERT_GE(turning, 10);
  EXPECT_GE(into_turn, 0.9 * turning) << into_turn << " of " << turning << " turning frames";
}

// The law steers for I_N and I_NN, ahead of the robot: where the path turns, what it gives on
// the taught path turns with it, and the lead compensation takes that out (the teach frames: the
// compensated law turns less into the turn on nearly every turning frame once the place along
// the edge is known).
TEST(Navigator, LeadCompensationTakesOutTheLawsLookAheadInTurns) {
  NavigatorOptions off, on;
  off.tuning.lines.lead = {0.0, 0.0};
  on.tuning.lines.lead = {1.0, 0.0};
  ExpectFurtherIntoTheTurn(on, off);
}

// MI takes its law's look-ahead out (NavProfile::lead of the MI profile) only where the view registers
// with I_N (normalized MI 0.5 or more) and the place is known: over the short room's teach
// frames, with the left 60 % of every other view hidden (MI falls below 0.5 there), the lead is
// taken out on some frames and never where MI with I_N is below 0.5.
TEST(Navigator, MiTakesItsLookAheadOutOnlyWhereTheViewRegisters) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  NavigatorOptions o;
  o.tuning.mi.lead = {0.5, 0.0};
  o.tuning.mi.lead_halfway = 0;  // the place not known: Navigator.MiTakesItsLookAheadOutWhereItsPlaceIsNotKnown
  auto nav = Navigator::Create(route, o);
  ASSERT_TRUE(nav.ok());
  int with_lead = 0, low_known = 0;
  const auto half_hidden = [&](int64_t i) {
    cv::Mat view = TeachFrame(t, i).clone();
    if (i % 2 == 1) cv::rectangle(view, cv::Rect(0, 0, view.cols * 6 / 10, view.rows), cv::Scalar(40), cv::FILLED);
    return view;
  };
  const auto each = [&](int64_t i, const NavStep& step) {
    if (step.omega_lead != 0) {
      ++with_lead;
      EXPECT_GE(step.mi_n, 0.5) << "frame " << i;
      EXPECT_TRUE(step.place_known) << "frame " << i;
    }
    if (step.place_known && step.mi_n < 0.5) {
      ++low_known;
      EXPECT_EQ(step.omega_lead, 0.0) << "frame " << i;
    }
    return true;
  };
  if (!StepTeachFrames(t, **nav, 15.0, each, half_hidden)) return;
  std::printf("MI lead taken out on %d frames; %d frames with the place known and MI with I_N below 0.5\n", with_lead,
              low_known);
  EXPECT_GT(with_lead, 10);
  EXPECT_GT(low_known, 5);
}

// Where MI's place is not known, NavProfile::lead_halfway (MI) takes its law's look-ahead out
// at the place its rule implies (half the edge plus the odometry since the switch). Over the
// short room's MI teach frames with the zoom's place off (place_gain 0: the place is never
// known), the law with it turns less into the turn on most turning frames it changes (34 of 53:
// where the implied place is past I_N's near a turn's end, the taught heading there is past I_N's
// and the look-ahead is the other way). It changes only frames in turns (the curvature the
// feed-forward takes, feed-forward over the last frame's v, 0.1 /m or more) where the view
// registers with I_N (normalized MI 0.5 or more), and none on the straights.
TEST(Navigator, MiTakesItsLookAheadOutWhereItsPlaceIsNotKnown) {
  NavigatorOptions off, on;
  off.tuning.mi.place_gain = on.tuning.mi.place_gain = 0;
  off.tuning.mi.lead_halfway = 0;
  on.tuning.mi.lead_halfway = 0.5;
  const auto [turning, into_turn] = IntoTheTurn(on, off, KeyFamily::kMi);
  std::printf("the law without it turns further into the turn on %d of %d turning frames\n", into_turn, turning);
  ASSERT_GE(turning, 10);
  EXPECT_GT(into_turn, turning / 2) << into_turn << " of " << turning << " turning frames";

  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kMi);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  auto nav = Navigator::Create(route, on);
  ASSERT_TRUE(nav.ok());
  int unknown_lead = 0, straight = 0;
  double last_v = 0;
  const auto stepped = StepTeachFrames(t, **nav, 15.0, [&](int64_t i, const NavStep& step) {
    EXPECT_FALSE(step.place_known) << "frame " << i;
    const std::optional<double> curvature =
        last_v > 0.05 ? std::optional<double>(step.omega_feedforward / last_v) : std::nullopt;
    last_v = step.v;
    if (step.omega_lead != 0) {
      ++unknown_lead;
      EXPECT_GE(step.mi_n, 0.5) << "frame " << i;
      if (curvature) {
        EXPECT_GE(std::abs(*curvature), 0.1 - 1e-9) << "frame " << i;
      }
    }
    if (curvature && std::abs(*curvature) < 0.09) {
      ++straight;
      EXPECT_EQ(step.omega_lead, 0.0) << "frame " << i;
    }
    return true;
  });
  if (!stepped) return;
  std::printf("MI lead taken out on %d frames with the place not known; %d frames on the straights\n", unknown_lead,
              straight);
  EXPECT_GT(unknown_lead, 10);
  EXPECT_GT(straight, 10);
}

// Aiming ahead of the place puts back the turn the path makes over that distance: the aimed law
// turns further into the turn on nearly every turning frame.
TEST(Navigator, LeadAimTurnsWithThePathAhead) {
  NavigatorOptions here, ahead;
  here.tuning.lines.lead = {1.0, 0.0};
  ahead.tuning.lines.lead = {1.0, 0.1};
  ExpectFurtherIntoTheTurn(here, ahead);
}

// The step reports the law's terms and the place it keeps: over the short room's teach frames,
// lines + points weighted, the law's omega less the lead compensation is (7.7) of the two
// families' terms; the place moves on by the odometry between frames where nothing switched or
// measured it, and it is known (a place measured) on some frames.
TEST(Navigator, StepReportsTheLawsTermsAndThePlace) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLinesPoints);
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  NavigatorOptions o;
  o.settings.law = CombineLaw::kWeighted;
  auto nav = Navigator::Create(route, o);
  ASSERT_TRUE(nav.ok());
  int both = 0, with_lead = 0, known = 0, moved = 0, measured = 0;
  std::optional<NavStep> last;
  const auto stepped = StepTeachFrames(t, **nav, 15.0, [&](int64_t i, const NavStep& step) {
    if (step.omega_lines && step.omega_points && step.lines + step.points > 0) {
      ++both;
      const double n = step.lines, m = step.points;
      EXPECT_NEAR(step.omega_law + step.omega_lead, (n * *step.omega_lines + m * *step.omega_points) / (n + m), 1e-9)
          << "frame " << i;
    }
    if (step.omega_lead != 0) ++with_lead;
    if (step.place_known) ++known;
    if (step.edge_fraction_measured) {
      ++measured;
      EXPECT_TRUE(std::string_view(step.edge_fraction_source) == "lines" ||
                  std::string_view(step.edge_fraction_source) == "corners") << step.edge_fraction_source;
    } else {
      EXPECT_STREQ(step.edge_fraction_source, "");
    }
    if (step.edge_fraction) {
      EXPECT_TRUE(step.edge_fraction_measured) << "frame " << i;
    }
    if (last && i > 0 && !step.switched && !step.edge_fraction && last->place_known && step.place_known) {
      const Pose2& a = t.truth[size_t(i - 1)].pose;
      const Pose2& b = t.truth[size_t(i)].pose;
      EXPECT_NEAR(step.place_m - last->place_m, std::hypot(b.x - a.x, b.y - a.y), 1e-9) << "frame " << i;
      ++moved;
    }
    last = step;
    return true;
  });
  if (!stepped) return;
  EXPECT_GT(both, 20);
  EXPECT_GT(measured, 5);
  EXPECT_GT(known, 20);
  EXPECT_GT(moved, 10);
  EXPECT_GT(with_lead, 5);
}

// Each step's switch rule and I_P over the short room's teach frames (lines + points).
std::vector<std::pair<std::string, int>> SwitchRules(const NavigatorOptions& o) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLinesPoints);
  const auto route = Load(t.map);
  std::vector<std::pair<std::string, int>> out;
  if (!route) return out;
  auto nav = Navigator::Create(route, o);
  if (!nav.ok()) return out;
  const int64_t frames = route->keys.back().frame_index + 1;
  for (int64_t i = 0; i < frames; ++i) {
    auto step = (*nav)->Step(TeachFrame(t, i), double(i) / 15.0, t.truth[size_t(i)].pose);
    if (!step.ok() || step->state != NavState::kLocalized) break;
    out.emplace_back(step->switch_rule, step->prev);
  }
  return out;
}

// Where the place along the edge is known, an image rule waits while the place is more than
// (1 - veto) of the edge and 3 cm short of I_N. Each (family, law) profile has its own veto
// (NavProfile::expansion_veto): over the teach frames, with the weighted law's at 1 the image
// rules are held back on frames where with it at 0 (no veto) they hold; least squares keeps its
// own whatever the weighted law's is.
TEST(Navigator, TheWeightedLawTakesItsOwnVeto) {
  NavigatorOptions strict, none;
  strict.settings.law = none.settings.law = CombineLaw::kWeighted;
  strict.tuning.lines_points_weighted.expansion_veto = 1.0;
  none.tuning.lines_points_weighted.expansion_veto = 0.0;
  const auto s = SwitchRules(strict);
  const auto n = SwitchRules(none);
  ASSERT_GT(s.size(), 100u);
  ASSERT_GT(n.size(), 100u);
  int held = 0;
  for (size_t i = 0; i < std::min(s.size(), n.size()); ++i) {
    const bool image_rule = n[i].first == "three-view" || n[i].first == "two-view" || n[i].first == "ahead";
    held += image_rule && s[i].first.empty() && s[i].second == n[i].second;
  }
  EXPECT_GT(held, 0);
  strict.settings.law = none.settings.law = CombineLaw::kLeastSquares;
  EXPECT_EQ(SwitchRules(strict), SwitchRules(none));
}

// Where the key images themselves hold fewer features than lost_max_shared (the teach run saw a
// plain wall), a view that shares almost nothing with them is not "lost": with every key image
// cut to one line, blank frames never lose the route; with the key images as mapped they do.
TEST(Navigator, KeyImagesOfAPlainWallDoNotMakeABlankViewLost) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLines);
  const auto mapped = Load(t.map);
  ASSERT_TRUE(mapped);
  auto plain = std::make_shared<NavRoute>(*mapped);
  for (NavKey& k : plain->keys) {
    ASSERT_GE(k.lines.size(), 1);
    k.lines.segments.resize(1);
    k.lines.descriptors = k.lines.descriptors.rowRange(0, 1).clone();
  }
  for (NavEdge& e : plain->edges) {
    for (auto* m : {&e.lines_forward, &e.lines_backward}) {
      std::erase_if(*m, [](const LineMatch& x) { return x.a > 0 || x.b > 0; });
    }
  }
  auto lost_within = [&](std::shared_ptr<const NavRoute> route) {
    auto nav = Navigator::Create(route, NavigatorOptions{});
    EXPECT_TRUE(nav.ok());
    if (!nav.ok()) return true;
    EXPECT_TRUE((*nav)->StartAt(0).ok());
    const cv::Mat gray(TeachFrame(t, 0).size(), TeachFrame(t, 0).type(), cv::Scalar::all(128));
    for (int i = 0; i < 45; ++i) {  // 3 s at 15 frames/s, 1 cm a frame along the teach start
      Pose2 pose = t.truth[0].pose;
      pose.x += 0.01 * i * std::cos(pose.theta);
      pose.y += 0.01 * i * std::sin(pose.theta);
      auto step = (*nav)->Step(gray, double(i) / 15.0, pose);
      EXPECT_TRUE(step.ok());
      if (!step.ok() || step->state == NavState::kLost || step->state == NavState::kFailed) return true;
    }
    return false;
  };
  EXPECT_TRUE(lost_within(mapped));
  EXPECT_FALSE(lost_within(plain));
}

// Options out of range are refused, naming the option (and the profile).
TEST(Navigator, RefusesOptionsOutOfRange) {
  EXPECT_TRUE(NavigatorOptions{}.Validate().ok());
  auto refused = [](const NavigatorOptions& o, const std::string& name) {
    const Status s = o.Validate();
    EXPECT_FALSE(s.ok()) << name;
    EXPECT_NE(s.message().find(name), std::string::npos) << s.message();
  };
  NavigatorOptions o;
  o.tuning.lines.lead.fraction = 1.5;
  refused(o, "lines.lead.fraction");
  o = {};
  o.tuning.lines_points_least_squares.lead.aim_m = -0.1;
  refused(o, "lines_points_least_squares.lead.aim_m");
  o = {};
  o.tuning.mi.place_gain = -0.1;
  refused(o, "mi.place_gain");
  o = {};
  o.tuning.lines.expansion_veto = 2;
  refused(o, "lines.expansion_veto");
  o = {};
  o.tuning.lines_points_weighted.expansion_veto = -0.1;
  refused(o, "lines_points_weighted.expansion_veto");
  o = {};
  o.tuning.lines.place_trust_m = -1;
  refused(o, "place_trust_m");
  o = {};
  o.tuning.switching.mi_higher_floor = 1.2;
  refused(o, "mi_higher_floor");
  o = {};
  o.tuning.place.corner_pair_epipolar_px = -1;
  refused(o, "corner_pair_epipolar_px");
  o = {};
  o.tuning.place.place_recover_votes = -1;
  refused(o, "place_recover_votes");
  o = {};
  o.tuning.mi.lead_halfway = -0.5;
  refused(o, "mi.lead_halfway");
  o = {};
  o.tuning.place.view_rotation_min_response = 1;
  refused(o, "view_rotation_min_response");
  o = {};
  o.tuning.lines_points_least_squares.turned_first_track_rad = -0.1;
  refused(o, "turned_first_track_rad");
  o = {};
  o.tuning.lines_points_weighted.turned_first_track_rad = std::nan("");
  refused(o, "lines_points_weighted.turned_first_track_rad");
  o = {};
  o.tuning.lines_points_weighted.nn_line_cap = -1;
  refused(o, "lines_points_weighted.nn_line_cap");
  o = {};
  o.tuning.lines.nn_line_cap = std::nan("");
  refused(o, "lines.nn_line_cap");
  o = {};
  o.tuning.progress.view_ahead_window = -1;
  refused(o, "view_ahead_window");
  o = {};
  o.tuning.progress.view_ahead_fraction = 1.5;
  refused(o, "view_ahead_fraction");
  o = {};
  o.tuning.progress.view_ahead_ratio = 0.5;
  refused(o, "view_ahead_ratio");
  o = {};
  o.settings.gain = 0;
  refused(o, "gain");
  o = {};
  o.settings.lost_seconds = 0;
  refused(o, "lost_seconds");
  o = {};
  o.settings.max_omega = std::nan("");
  refused(o, "max_omega");
}

TEST(Navigator, RefusesAWrongSizedImageAndAMissingRoute) {
  const auto t = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLines);
  auto store = MapStore::Open(t.map);
  ASSERT_TRUE(store.ok());
  auto missing = LoadNavRoute(**store, "nope");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("teach"), std::string::npos) << missing.status().message();
  const auto route = Load(t.map);
  ASSERT_TRUE(route);
  auto nav = Navigator::Create(route);
  ASSERT_TRUE(nav.ok());
  auto bad = (*nav)->Step(cv::Mat(100, 100, CV_8U, cv::Scalar(0)), 0.0);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("100x100"), std::string::npos);
  // A navigator of another family on the same route (lines+points needs ORB: computed at load).
  EXPECT_TRUE(Load(t.map, KeyFamily::kLinesPoints) != nullptr);
}

}  // namespace
}  // namespace vmap
