// RouteProgress: the lost rule's collapse and timing, the end of the route, and the view-ahead
// votes of runs without odometry.
#include "libmap/navigation/route_progress.h"

#include <gtest/gtest.h>

#include "libmap/navigation/nav_units_test_util.h"

namespace vmap {
namespace {

struct Fixture {
  explicit Fixture(KeyFamily family = KeyFamily::kLines, std::vector<double> lengths = {1, 1, 1, 2})
      : route(units::MakeRoute(std::vector<std::optional<double>>(lengths.size() + 1, 0.0), lengths, family)),
        path(route),
        place(path, tuning.Profile(family, CombineLaw::kLeastSquares), tuning.place, family == KeyFamily::kMi) {
    for (int k = 0; k < int(route.keys.size()); ++k) units::SetKeyFeatures(route, k, 20);
  }
  int last_edge() const { return int(route.keys.size()) - 2; }
  NavTuning tuning;
  NavRoute route;
  TaughtPath path;
  EdgePlace place;
};

ViewMeasure Shared(int n, int nn) {
  ViewMeasure m;
  m.two_n = n;
  m.two_nn = nn;
  return m;
}

TEST(RouteProgressTest, CollapsedLinesBarIsLostMaxShared) {
  Fixture f;
  ASSERT_EQ(f.tuning.progress.lost_max_shared, 6);
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(1, false);
  // Key images of 20 lines: the bar is min(6, 10) = 6 on the richer of I_N and I_NN's shares.
  EXPECT_TRUE(rp.Collapsed(Shared(5, 5), f.place));
  EXPECT_FALSE(rp.Collapsed(Shared(6, 0), f.place));
  EXPECT_FALSE(rp.Collapsed(Shared(0, 6), f.place));
  EXPECT_TRUE(rp.Collapsed(Shared(0, 0), f.place));
}

TEST(RouteProgressTest, CollapsedBarIsHalfTheRicherKeyImageWherePoor) {
  Fixture f;
  // A plain wall: I_N (key 2) has 4 lines, I_NN (key 3) 6: the bar is min(6, 6 / 2) = 3.
  units::SetKeyFeatures(f.route, 2, 4);
  units::SetKeyFeatures(f.route, 3, 6);
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(1, false);
  EXPECT_TRUE(rp.Collapsed(Shared(2, 2), f.place));
  EXPECT_FALSE(rp.Collapsed(Shared(3, 0), f.place));
  // On the last edge I_N alone: key 4 with 3 lines, bar 1.
  units::SetKeyFeatures(f.route, 4, 3);
  f.place.Enter(3, false);
  EXPECT_TRUE(rp.Collapsed(Shared(0, 0), f.place));
  EXPECT_FALSE(rp.Collapsed(Shared(1, 0), f.place));
  // Lines + points: the corners count as the key image's features.
  Fixture lp(KeyFamily::kLinesPoints);
  units::SetKeyFeatures(lp.route, 2, 4, 8);
  units::SetKeyFeatures(lp.route, 3, 2, 0);
  RouteProgress rlp(lp.route, lp.tuning);
  lp.place.Enter(1, false);
  EXPECT_TRUE(rlp.Collapsed(Shared(5, 0), lp.place));  // bar min(6, 12 / 2)
  EXPECT_FALSE(rlp.Collapsed(Shared(6, 0), lp.place));
}

TEST(RouteProgressTest, CollapsedMiRatio) {
  Fixture f(KeyFamily::kMi);
  ASSERT_DOUBLE_EQ(f.tuning.progress.lost_mi_ratio, 0.1);
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(1, false);
  EXPECT_TRUE(rp.Collapsed(units::MiMeasure(0.05, 0.09), f.place));
  EXPECT_FALSE(rp.Collapsed(units::MiMeasure(0.11, 0.05), f.place));
  EXPECT_FALSE(rp.Collapsed(units::MiMeasure(0.05, 0.11), f.place));
  // MI ignores the shared line counts.
  ViewMeasure m = units::MiMeasure(0.5, 0.5);
  EXPECT_FALSE(rp.Collapsed(m, f.place));
  // On the last edge there is no I_NN: I_N alone.
  f.place.Enter(f.last_edge(), false);
  EXPECT_TRUE(rp.Collapsed(units::MiMeasure(0.05, 0.9), f.place));
}

TEST(RouteProgressTest, NoCollapseInTheBlindFinish) {
  Fixture f;
  RouteProgress rp(f.route, f.tuning);
  // The last edge (2 m) with a known place 1.2 m along it: 0.8 m left.
  f.place.Enter(f.last_edge(), false);
  ASSERT_TRUE(f.place.Update(0.6, true, true).has_value());
  ASSERT_TRUE(f.place.Known());
  EXPECT_FALSE(rp.Collapsed(Shared(0, 0), f.place));
  // 1.1 m left: it counts again.
  Fixture g;
  g.place.Enter(g.last_edge(), false);
  ASSERT_TRUE(g.place.Update(0.45, true, true).has_value());
  EXPECT_TRUE(RouteProgress(g.route, g.tuning).Collapsed(Shared(0, 0), g.place));
  // The place not known: it counts.
  Fixture h;
  h.place.Enter(h.last_edge(), false);
  h.place.Advance(1.9);
  EXPECT_TRUE(RouteProgress(h.route, h.tuning).Collapsed(Shared(0, 0), h.place));
}

TEST(RouteProgressTest, LostAfterTiming) {
  Fixture f;
  RouteProgress rp(f.route, f.tuning);
  EXPECT_FALSE(rp.LostAfter(true, 10.0, 1.5));
  EXPECT_FALSE(rp.LostAfter(true, 11.0, 1.5));
  EXPECT_FALSE(rp.lost_since().has_value());
  EXPECT_TRUE(rp.LostAfter(true, 11.5, 1.5));
  ASSERT_TRUE(rp.lost_since().has_value());
  EXPECT_DOUBLE_EQ(*rp.lost_since(), 11.5);
  // The collapse starts again after a lost.
  EXPECT_FALSE(rp.LostAfter(true, 11.6, 1.5));
  rp.Relocalized();
  EXPECT_FALSE(rp.lost_since().has_value());
  // A frame that does not collapse resets the clock.
  RouteProgress q(f.route, f.tuning);
  EXPECT_FALSE(q.LostAfter(true, 0.0, 1.5));
  EXPECT_FALSE(q.LostAfter(false, 1.0, 1.5));
  EXPECT_FALSE(q.LostAfter(true, 1.2, 1.5));
  EXPECT_FALSE(q.LostAfter(true, 2.6, 1.5));  // 1.4 s
  EXPECT_TRUE(q.LostAfter(true, 2.7, 1.5));
  // Entering a pair resets it too.
  RouteProgress e(f.route, f.tuning);
  EXPECT_FALSE(e.LostAfter(true, 0.0, 1.5));
  e.Entered(1, true);
  EXPECT_FALSE(e.LostAfter(true, 1.6, 1.5));
  EXPECT_TRUE(e.LostAfter(true, 3.2, 1.5));
  // LostAt keeps the first time.
  RouteProgress l(f.route, f.tuning);
  l.LostAt(4.0);
  l.LostAt(5.0);
  EXPECT_DOUBLE_EQ(*l.lost_since(), 4.0);
}

TEST(RouteProgressTest, AtEndAfterTheLastEdgesOdometryLength) {
  Fixture f;  // the last edge is 2 m
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(f.last_edge(), true);
  rp.Entered(f.last_edge(), true);
  const ViewMeasure none = Shared(0, 0);
  // The switch frame's own odometry does not count (it was driven on the edge before).
  EXPECT_FALSE(rp.AtEnd(none, f.place, true, true, true, true, 0.5));
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(rp.AtEnd(none, f.place, false, false, true, true, 0.5)) << i;
  EXPECT_TRUE(rp.AtEnd(none, f.place, false, false, true, true, 0.5));
  // A frame without odometry does not drive it.
  RouteProgress q(f.route, f.tuning);
  q.Entered(f.last_edge(), true);
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(q.AtEnd(none, f.place, false, false, true, false, 0.5));
  EXPECT_FALSE(q.AtEnd(none, f.place, false, false, true, true, 1.5));
  EXPECT_TRUE(q.AtEnd(none, f.place, false, false, true, true, 0.5));
}

TEST(RouteProgressTest, AtEndHalfTheLastEdgeAfterALocalization) {
  Fixture f;
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(f.last_edge(), false);
  rp.Entered(f.last_edge(), false);
  const ViewMeasure none = Shared(0, 0);
  EXPECT_FALSE(rp.AtEnd(none, f.place, false, false, true, true, 0.5));
  EXPECT_TRUE(rp.AtEnd(none, f.place, false, false, true, true, 0.5));  // 1 m of the 2 m edge
}

TEST(RouteProgressTest, AtEndByTheView) {
  Fixture f;  // key images of 20 lines: at the last one's place with 14 of them matched
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(f.last_edge(), true);
  rp.Entered(f.last_edge(), true);
  EXPECT_FALSE(rp.AtEnd(Shared(13, 0), f.place, false, false, true, true, 0.0));
  EXPECT_TRUE(rp.AtEnd(Shared(14, 0), f.place, false, false, true, true, 0.0));
  // On the switch frame the last key image was measured as I_NN.
  RouteProgress s(f.route, f.tuning);
  s.Entered(f.last_edge(), true);
  EXPECT_FALSE(s.AtEnd(Shared(14, 0), f.place, true, true, true, true, 0.0));
  EXPECT_TRUE(s.AtEnd(Shared(0, 14), f.place, true, true, true, true, 0.0));
  // MI: normalized MI 0.9 with the last key image.
  Fixture m(KeyFamily::kMi);
  RouteProgress rm(m.route, m.tuning);
  m.place.Enter(m.last_edge(), false);
  rm.Entered(m.last_edge(), false);
  ASSERT_FALSE(m.place.Known());
  EXPECT_FALSE(rm.AtEnd(units::MiMeasure(0.89, 0.0), m.place, false, false, true, true, 0.0));
  EXPECT_TRUE(rm.AtEnd(units::MiMeasure(0.9, 0.0), m.place, false, false, true, true, 0.0));
}

TEST(RouteProgressTest, AtEndWithoutOdometry) {
  Fixture f;
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(f.last_edge(), true);
  rp.Entered(f.last_edge(), true);
  // A run without odometry: the view alone.
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(rp.AtEnd(Shared(5, 0), f.place, false, false, false, false, 1.0));
  EXPECT_TRUE(rp.AtEnd(Shared(15, 0), f.place, false, false, false, false, 0.0));
  // With odometry but no taught length of the last edge: at the switch onto it.
  Fixture u(KeyFamily::kLines, {1, 1, 1, -1});
  RouteProgress ru(u.route, u.tuning);
  u.place.Enter(u.last_edge(), true);
  ru.Entered(u.last_edge(), true);
  EXPECT_TRUE(ru.AtEnd(Shared(0, 0), u.place, true, true, true, true, 0.0));
  // Even on a frame without odometry (a length would wait for the next one).
  RouteProgress rn(u.route, u.tuning);
  rn.Entered(u.last_edge(), true);
  EXPECT_TRUE(rn.AtEnd(Shared(0, 0), u.place, false, false, true, false, 0.0));
  RouteProgress rl(f.route, f.tuning);
  rl.Entered(f.last_edge(), true);
  EXPECT_FALSE(rl.AtEnd(Shared(0, 0), f.place, false, false, true, false, 0.0));
}

TEST(RouteProgressTest, AtEndMiKnownPlaceSaysWhen) {
  Fixture f(KeyFamily::kMi);  // the last edge is 2 m
  RouteProgress rp(f.route, f.tuning);
  f.place.Enter(f.last_edge(), true);
  rp.Entered(f.last_edge(), true);
  f.place.Advance(1.2);  // in the last metre: MI's place is known (the blind finish)
  ASSERT_TRUE(f.place.Known());
  // Known: the place says, not MI's ratio (above 1 in low light) nor the odometry count.
  EXPECT_FALSE(rp.AtEnd(units::MiMeasure(1.2, 0.0), f.place, false, false, true, true, 1.2));
  EXPECT_FALSE(rp.AtEnd(units::MiMeasure(1.2, 0.0), f.place, false, false, true, true, 1.0));  // 2.2 m counted
  f.place.Advance(0.85);
  EXPECT_TRUE(rp.AtEnd(units::MiMeasure(0.0, 0.0), f.place, false, false, true, true, 0.85));
}

TEST(RouteProgressTest, ViewAheadDueVotes) {
  Fixture f;  // I_N of 20 lines: little is fewer than 0.25 x 20 = 5 shared
  RouteProgress rp(f.route, f.tuning);
  EXPECT_FALSE(rp.ViewAheadDue(Shared(4, 4), 1, false));
  EXPECT_TRUE(rp.ViewAheadDue(Shared(4, 4), 1, false));  // switch_frames = 2
  EXPECT_FALSE(rp.ViewAheadDue(Shared(4, 4), 1, false));  // the votes start again
  EXPECT_TRUE(rp.ViewAheadDue(Shared(4, 4), 1, false));
  // A frame that shares enough breaks them.
  EXPECT_FALSE(rp.ViewAheadDue(Shared(4, 4), 1, false));
  EXPECT_FALSE(rp.ViewAheadDue(Shared(5, 0), 1, false));
  EXPECT_FALSE(rp.ViewAheadDue(Shared(4, 4), 1, false));
  // They hold across an image switch, not a localization.
  rp.Entered(2, true);
  EXPECT_TRUE(rp.ViewAheadDue(Shared(4, 4), 2, false));
  EXPECT_FALSE(rp.ViewAheadDue(Shared(4, 4), 2, false));
  rp.Entered(2, false);
  EXPECT_FALSE(rp.ViewAheadDue(Shared(4, 4), 2, false));
  // Never with odometry, on the last edge, or with the window 0.
  RouteProgress o(f.route, f.tuning);
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(o.ViewAheadDue(Shared(0, 0), 1, true));
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(o.ViewAheadDue(Shared(0, 0), f.last_edge(), false));
  f.tuning.progress.view_ahead_window = 0;
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(o.ViewAheadDue(Shared(0, 0), 1, false));
  // MI: normalized MI under 0.25 with both.
  Fixture m(KeyFamily::kMi);
  RouteProgress rm(m.route, m.tuning);
  EXPECT_FALSE(rm.ViewAheadDue(units::MiMeasure(0.2, 0.24), 1, false));
  EXPECT_TRUE(rm.ViewAheadDue(units::MiMeasure(0.2, 0.24), 1, false));
  EXPECT_FALSE(rm.ViewAheadDue(units::MiMeasure(0.2, 0.26), 1, false));
  EXPECT_FALSE(rm.ViewAheadDue(units::MiMeasure(0.2, 0.24), 1, false));
}

}  // namespace
}  // namespace vmap
