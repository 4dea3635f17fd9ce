// KeySwitcher: the image criteria per family, the veto, the odometry rule, the gate after a
// switch, the votes over consecutive frames and the catch-up after a switch.
#include "libmap/navigation/key_switcher.h"

#include <string>

#include <gtest/gtest.h>

#include "libmap/navigation/nav_units_test_util.h"

namespace vmap {
namespace {

struct Fixture {
  explicit Fixture(KeyFamily family = KeyFamily::kLines, std::vector<double> lengths = {1, 1, 1, 1, 1})
      : route(units::MakeRoute(std::vector<std::optional<double>>(lengths.size() + 1, 0.0), lengths, family)),
        path(route),
        profile(tuning.Profile(family, CombineLaw::kLeastSquares)),
        place(path, profile, tuning.place, family == KeyFamily::kMi),
        sw(path, tuning.switching, profile, family) {}
  NavTuning tuning;
  NavRoute route;
  TaughtPath path;
  const NavProfile& profile;
  EdgePlace place;
  KeySwitcher sw;
};

// Sets a known place `fraction` of edge p past I_P (the lines' measure, once).
void SetKnownLines(EdgePlace& e, int p, double fraction) {
  e.Enter(p, false);
  ASSERT_TRUE(e.Update(fraction, true, true).has_value());
  ASSERT_TRUE(e.Known());
}

ViewMeasure Three(int next, int prev) {
  ViewMeasure m;
  m.three_next = next;
  m.three_prev = prev;
  return m;
}
ViewMeasure Two(int nn, int n, int p) {
  ViewMeasure m;
  m.two_nn = nn;
  m.two_n = n;
  m.two_p = p;
  return m;
}

TEST(KeySwitcherTest, ThreeViewNeedsMarginAndMinimum) {
  Fixture f;
  ASSERT_DOUBLE_EQ(f.tuning.switching.switch_margin, 0.1);
  ASSERT_EQ(f.tuning.switching.min_three_view, 20);
  EXPECT_EQ(f.sw.Criterion(Three(23, 20), 1), SwitchRule::kThreeView);  // 23 > 1.1 x 20
  EXPECT_EQ(f.sw.Criterion(Three(22, 20), 1), SwitchRule::kNone);       // 22 is not > 22
  EXPECT_EQ(f.sw.Criterion(Three(20, 0), 1), SwitchRule::kThreeView);
  EXPECT_EQ(f.sw.Criterion(Three(19, 0), 1), SwitchRule::kNone);        // under the minimum
  // No I_NN (the last edge): no criterion.
  EXPECT_EQ(f.sw.Criterion(Three(50, 0), 4), SwitchRule::kNone);
  EXPECT_EQ(f.sw.Criterion(Three(50, 0), 3), SwitchRule::kThreeView);
  // The thesis's > where the margin is 0.
  f.tuning.switching.switch_margin = 0;
  EXPECT_EQ(f.sw.Criterion(Three(21, 20), 1), SwitchRule::kThreeView);
}

TEST(KeySwitcherTest, TwoViewNeedsMarginOverBothAndMinimum) {
  Fixture f;
  ASSERT_EQ(f.tuning.switching.min_two_view, 12);
  EXPECT_EQ(f.sw.Criterion(Two(14, 12, 12), 1), SwitchRule::kTwoView);  // 14 > 13.2
  EXPECT_EQ(f.sw.Criterion(Two(13, 12, 5), 1), SwitchRule::kNone);      // not over I_N by 10 %
  EXPECT_EQ(f.sw.Criterion(Two(13, 5, 12), 1), SwitchRule::kNone);      // not over I_P by 10 %
  EXPECT_EQ(f.sw.Criterion(Two(12, 0, 0), 1), SwitchRule::kTwoView);
  EXPECT_EQ(f.sw.Criterion(Two(11, 0, 0), 1), SwitchRule::kNone);       // under the minimum
  // Three-view first where both hold.
  ViewMeasure both = Two(30, 1, 1);
  both.three_next = 25;
  EXPECT_EQ(f.sw.Criterion(both, 1), SwitchRule::kThreeView);
}

TEST(KeySwitcherTest, AheadReplacesThreeViewWhereThePoseIsKnown) {
  Fixture f(KeyFamily::kLinesPoints);
  ViewMeasure m = Three(40, 0);
  m.pose_known = true;
  m.passed_n = true;
  EXPECT_EQ(f.sw.Criterion(m, 1), SwitchRule::kAhead);
  m.passed_n = false;
  EXPECT_EQ(f.sw.Criterion(m, 1), SwitchRule::kNone);  // the three-view count does not count
  m.two_nn = 20;
  EXPECT_EQ(f.sw.Criterion(m, 1), SwitchRule::kTwoView);
  m.pose_known = false;
  EXPECT_EQ(f.sw.Criterion(m, 1), SwitchRule::kThreeView);
  // The lines family ignores the pose.
  Fixture l(KeyFamily::kLines);
  ViewMeasure p = Three(0, 0);
  p.pose_known = p.passed_n = true;
  EXPECT_EQ(l.sw.Criterion(p, 1), SwitchRule::kNone);
}

TEST(KeySwitcherTest, MiHigherWithItsFloor) {
  Fixture f(KeyFamily::kMi);
  ASSERT_DOUBLE_EQ(f.tuning.switching.mi_higher_floor, 0.225);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.4, 0.5), 1), SwitchRule::kMiHigher);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.5, 0.4), 1), SwitchRule::kNone);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.2, 0.23), 1), SwitchRule::kMiHigher);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.18, 0.22), 1), SwitchRule::kNone);  // I_NN under the floor: noise
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.4, 0.5), 4), SwitchRule::kNone);    // no I_NN
  // MI ignores the line counts.
  ViewMeasure m = units::MiMeasure(0.5, 0.4);
  m.three_next = 100;
  m.two_nn = 100;
  EXPECT_EQ(f.sw.Criterion(m, 1), SwitchRule::kNone);
}

TEST(KeySwitcherTest, MiLowNotTwiceInARow) {
  Fixture f(KeyFamily::kMi);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.1, 0.12), 1), SwitchRule::kMiLow);   // both under epsilon 0.15
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.16, 0.12), 1), SwitchRule::kNone);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.1, 0.16), 1), SwitchRule::kNone);
  f.sw.Switched(SwitchRule::kMiLow);
  f.sw.Entered(true);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.1, 0.12), 2), SwitchRule::kNone);  // right after one: lost, not further
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.3, 0.4), 2), SwitchRule::kMiHigher);
  f.sw.Switched(SwitchRule::kMiHigher);  // another rule's switch allows it again
  f.sw.Entered(true);
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.1, 0.12), 3), SwitchRule::kMiLow);
  f.sw.Switched(SwitchRule::kMiLow);
  f.sw.Entered(false);  // a localization does too
  EXPECT_EQ(f.sw.Criterion(units::MiMeasure(0.1, 0.12), 3), SwitchRule::kMiLow);
  // Other families never have it.
  Fixture l(KeyFamily::kLines);
  EXPECT_EQ(l.sw.Criterion(units::MiMeasure(0.0, 0.0), 1), SwitchRule::kNone);
}

TEST(KeySwitcherTest, VetoWhileTheKnownPlaceIsShortOfN) {
  Fixture f;
  ASSERT_DOUBLE_EQ(f.profile.expansion_veto, 0.75);
  SetKnownLines(f.place, 1, 0.5);  // 0.5 m short, more than (1 - 0.75) of the edge
  for (int i = 0; i < 4; ++i) {
    const SwitchDecision d = f.sw.Decide(SwitchRule::kThreeView, f.place, true);
    EXPECT_EQ(d.rule, SwitchRule::kNone);
    EXPECT_FALSE(d.now);
  }
  f.place.Advance(0.26);  // 0.24 m short: no veto
  EXPECT_EQ(f.sw.Decide(SwitchRule::kThreeView, f.place, true).rule, SwitchRule::kThreeView);
  // Unknown place: no veto.
  Fixture u;
  u.place.Enter(1, true);
  u.place.Advance(0.3);
  EXPECT_EQ(u.sw.Decide(SwitchRule::kThreeView, u.place, true).rule, SwitchRule::kThreeView);
  // Veto 0: none.
  Fixture z;
  z.tuning.Profile(KeyFamily::kLines, CombineLaw::kLeastSquares).expansion_veto = 0;
  SetKnownLines(z.place, 1, 0.5);
  EXPECT_EQ(z.sw.Decide(SwitchRule::kThreeView, z.place, true).rule, SwitchRule::kThreeView);
}

TEST(KeySwitcherTest, VetoAtLeastThreeCentimetres) {
  // Edges of 10 cm: a quarter is 2.5 cm, the veto holds only while 3 cm or more short of I_N.
  Fixture f(KeyFamily::kLines, {1, 0.1, 0.1, 0.1, 1});
  SetKnownLines(f.place, 1, 0.65);  // 3.5 cm short
  EXPECT_EQ(f.sw.Decide(SwitchRule::kTwoView, f.place, true).rule, SwitchRule::kNone);
  SetKnownLines(f.place, 1, 0.72);  // 2.8 cm short: more than a quarter, less than 3 cm
  EXPECT_EQ(f.sw.Decide(SwitchRule::kTwoView, f.place, true).rule, SwitchRule::kTwoView);
}

TEST(KeySwitcherTest, OdometryRuleFactorAndMargin) {
  Fixture f;
  ASSERT_DOUBLE_EQ(f.tuning.switching.odometry_switch_factor, 1.5);
  ASSERT_DOUBLE_EQ(f.tuning.switching.odometry_switch_margin_m, 0.15);
  f.place.Enter(1, true);  // counted, not known
  f.place.Advance(1.64);
  EXPECT_EQ(f.sw.Decide(SwitchRule::kNone, f.place, true).rule, SwitchRule::kNone);
  f.place.Advance(0.02);  // 1.66 > 1.5 x 1 + 0.15
  SwitchDecision d = f.sw.Decide(SwitchRule::kNone, f.place, true);
  EXPECT_EQ(d.rule, SwitchRule::kOdometry);
  EXPECT_FALSE(d.now);  // votes like the others
  d = f.sw.Decide(SwitchRule::kNone, f.place, true);
  EXPECT_EQ(d.rule, SwitchRule::kOdometry);
  EXPECT_TRUE(d.now);
  // A frame without odometry: none.
  EXPECT_EQ(f.sw.Decide(SwitchRule::kNone, f.place, false).rule, SwitchRule::kNone);
  // An image rule that holds is the rule.
  EXPECT_EQ(f.sw.Decide(SwitchRule::kTwoView, f.place, true).rule, SwitchRule::kTwoView);
  // factor 0: off.
  f.tuning.switching.odometry_switch_factor = 0;
  EXPECT_EQ(f.sw.Decide(SwitchRule::kNone, f.place, true).rule, SwitchRule::kNone);
}

TEST(KeySwitcherTest, OdometryRuleAtTheEdgeLengthWhereThePlaceIsKnown) {
  Fixture f;
  SetKnownLines(f.place, 1, 0.9);
  EXPECT_EQ(f.sw.Decide(SwitchRule::kNone, f.place, true).rule, SwitchRule::kNone);
  f.place.Advance(0.11);  // 1.01 m: past I_N's place
  EXPECT_EQ(f.sw.Decide(SwitchRule::kNone, f.place, true).rule, SwitchRule::kOdometry);
}

TEST(KeySwitcherTest, NoOdometryRuleUncountedLastEdgeOrMiUnknown) {
  Fixture f;
  f.place.Enter(1, false);  // after a localization: the place is not counted
  f.place.Advance(5.0);
  EXPECT_EQ(f.sw.Decide(SwitchRule::kNone, f.place, true).rule, SwitchRule::kNone);
  f.place.Enter(4, true);  // the last edge
  f.place.Advance(5.0);
  EXPECT_EQ(f.sw.Decide(SwitchRule::kNone, f.place, true).rule, SwitchRule::kNone);
  // MI where its place is not known: 2 m on a 1 m edge (the lines' rule would switch at 1.65 m).
  Fixture m(KeyFamily::kMi);
  m.place.Enter(1, true);
  m.place.Advance(2.0);
  ASSERT_FALSE(m.place.Known());
  EXPECT_EQ(m.sw.Decide(SwitchRule::kNone, m.place, true).rule, SwitchRule::kNone);
}

TEST(KeySwitcherTest, GateAfterASwitch) {
  Fixture f;
  ASSERT_DOUBLE_EQ(f.tuning.switching.min_switch_fraction, 0.5);
  ASSERT_DOUBLE_EQ(f.tuning.switching.max_switch_wait_m, 0.25);
  f.place.Enter(1, true);
  // Within min(0.5 x 1 m, 0.25 m) of the switch a criterion that holds never switches.
  for (int i = 0; i < 5; ++i) {
    f.place.Advance(0.04);
    const SwitchDecision d = f.sw.Decide(SwitchRule::kThreeView, f.place, true);
    EXPECT_EQ(d.rule, SwitchRule::kThreeView);
    EXPECT_FALSE(d.now);
  }
  f.place.Advance(0.06);  // 0.26 m: open; the votes start from none
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kThreeView, f.place, true).now);
  EXPECT_TRUE(f.sw.Decide(SwitchRule::kThreeView, f.place, true).now);
  // Short edges: half the span. 0.2 m edges gate for 0.1 m.
  Fixture s(KeyFamily::kLines, {0.2, 0.2, 0.2, 0.2, 0.2});
  s.place.Enter(1, true);
  s.place.Advance(0.09);
  EXPECT_FALSE(s.sw.Decide(SwitchRule::kTwoView, s.place, true).now);
  EXPECT_FALSE(s.sw.Decide(SwitchRule::kTwoView, s.place, true).now);
  s.place.Advance(0.02);
  EXPECT_FALSE(s.sw.Decide(SwitchRule::kTwoView, s.place, true).now);
  EXPECT_TRUE(s.sw.Decide(SwitchRule::kTwoView, s.place, true).now);
  // No gate after a localization (the place not counted), or on frames without odometry.
  Fixture l;
  l.place.Enter(1, false);
  EXPECT_FALSE(l.sw.Decide(SwitchRule::kTwoView, l.place, true).now);
  EXPECT_TRUE(l.sw.Decide(SwitchRule::kTwoView, l.place, true).now);
  Fixture n;
  n.place.Enter(1, true);
  EXPECT_FALSE(n.sw.Decide(SwitchRule::kTwoView, n.place, false).now);
  EXPECT_TRUE(n.sw.Decide(SwitchRule::kTwoView, n.place, false).now);
}

TEST(KeySwitcherTest, MiLowRightAfterALocalizationWaitsForTheGate) {
  Fixture f(KeyFamily::kMi);
  f.place.Enter(1, false);
  // MI's halfway span 1 m: the gate holds for 0.25 m.
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(f.sw.Decide(SwitchRule::kMiLow, f.place, true).now);
  // MI's other rule right after a localization is not gated.
  Fixture g(KeyFamily::kMi);
  g.place.Enter(1, false);
  EXPECT_FALSE(g.sw.Decide(SwitchRule::kMiHigher, g.place, true).now);
  EXPECT_TRUE(g.sw.Decide(SwitchRule::kMiHigher, g.place, true).now);
  f.place.Advance(0.3);
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kMiLow, f.place, true).now);
  EXPECT_TRUE(f.sw.Decide(SwitchRule::kMiLow, f.place, true).now);
}

TEST(KeySwitcherTest, VotesOverSwitchFrames) {
  Fixture f;
  f.place.Enter(1, false);
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kNone, f.place, true).now);  // broken: start again
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
  // Any rule votes: two frames of different criteria switch.
  EXPECT_TRUE(f.sw.Decide(SwitchRule::kThreeView, f.place, true).now);
  // Entered resets the votes.
  f.sw.Entered(true);
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
  f.sw.Entered(true);
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
  EXPECT_TRUE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
  // switch_frames 3.
  f.tuning.switching.switch_frames = 3;
  f.sw.Entered(false);
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
  EXPECT_FALSE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
  EXPECT_TRUE(f.sw.Decide(SwitchRule::kTwoView, f.place, true).now);
}

TEST(KeySwitcherTest, CatchUp) {
  // Edge 1 is 3 cm long: past it in fewer than switch_frames frames at 2 cm per frame.
  Fixture f(KeyFamily::kLines, {1, 0.03, 1, 1, 1});
  f.place.Enter(0, true);
  f.place.Advance(1.05);
  f.place.Enter(1, true);  // late by 5 cm: carried past the 3 cm edge
  ASSERT_NEAR(f.place.place_m(), 0.05, 1e-12);
  EXPECT_TRUE(f.sw.CatchUp(f.place, SwitchRule::kOdometry, 0.02));
  EXPECT_TRUE(f.sw.CatchUp(f.place, SwitchRule::kTwoView, 0.02));   // 3 cm < 2 x 2 cm
  EXPECT_FALSE(f.sw.CatchUp(f.place, SwitchRule::kTwoView, 0.01));  // 3 cm > 2 x 1 cm
  // Not past the new I_N: never.
  Fixture g(KeyFamily::kLines, {1, 0.03, 1, 1, 1});
  g.place.Enter(0, true);
  g.place.Advance(1.02);
  g.place.Enter(1, true);
  EXPECT_FALSE(g.sw.CatchUp(g.place, SwitchRule::kOdometry, 0.02));
  // After an odometry switch onto a long edge it catches up wherever the odometry is past it.
  Fixture h;
  h.place.Enter(0, true);
  h.place.Advance(2.5);
  h.place.Enter(1, true);
  ASSERT_NEAR(h.place.place_m(), 1.5, 1e-12);
  EXPECT_TRUE(h.sw.CatchUp(h.place, SwitchRule::kOdometry, 0.02));
  EXPECT_FALSE(h.sw.CatchUp(h.place, SwitchRule::kThreeView, 0.02));
  // Not onto the last edge, nor where MI's halfway rule holds.
  h.place.Enter(3, true);
  h.place.Advance(3.0);
  h.place.Enter(4, true);
  EXPECT_FALSE(h.sw.CatchUp(h.place, SwitchRule::kOdometry, 0.02));
  Fixture m(KeyFamily::kMi, {1, 0.03, 1, 1, 1});
  m.place.Enter(0, true);
  m.place.Advance(2.0);
  m.place.Enter(1, true);
  ASSERT_TRUE(m.place.MiHalfway());
  EXPECT_FALSE(m.sw.CatchUp(m.place, SwitchRule::kOdometry, 0.02));
}

TEST(KeySwitcherTest, SwitchRuleName) {
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kNone), "");
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kThreeView), "three-view");
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kTwoView), "two-view");
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kAhead), "ahead");
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kMiHigher), "mi-higher");
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kMiLow), "mi-low");
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kOdometry), "odometry");
  EXPECT_STREQ(SwitchRuleName(SwitchRule::kViewAhead), "view-ahead");
}

// An image rule may not put I_P further along than the odometry since the localization allows:
// localized on edge 0 of 1 m edges (its middle, give or take 0.5 m), the robot can be at most
// 0.5 + 0.5 + 1.15 x driven + 0.3 m along the route.
TEST(KeySwitcherTest, OdometryBoundVetoesImageRulesAheadOfTheOdometry) {
  Fixture f;
  f.place.Enter(0, false);
  f.place.Advance(0.2);
  EXPECT_NEAR(f.place.MaxRouteByOdometry(0.15, 0.3), 0.5 + 0.5 + 1.15 * 0.2 + 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(f.place.RouteAt(3), 3.0);
  // Onto I_N = key 1 (1 m along): within the bound.
  EXPECT_EQ(f.sw.Decide(SwitchRule::kThreeView, f.place, true).rule, SwitchRule::kThreeView);
  // Two switches on without driving (a walker's lines, a repeated pattern): key 2 at 2 m is out.
  f.place.Enter(1, true);
  f.sw.Entered(true);
  EXPECT_EQ(f.sw.Decide(SwitchRule::kThreeView, f.place, true).rule, SwitchRule::kNone);
  EXPECT_EQ(f.sw.Decide(SwitchRule::kTwoView, f.place, true).rule, SwitchRule::kNone);
  // Once the odometry has driven far enough the rule holds again.
  f.place.Advance(0.7);  // 0.5 + 0.5 + 1.15 x 0.9 + 0.3 = 2.335 >= 2
  EXPECT_EQ(f.sw.Decide(SwitchRule::kThreeView, f.place, true).rule, SwitchRule::kThreeView);
  // Without odometry, or with the bound off, nothing is vetoed.
  Fixture g;
  g.place.Enter(0, false);
  g.place.Enter(1, true);
  g.place.Enter(2, true);
  EXPECT_EQ(g.sw.Decide(SwitchRule::kThreeView, g.place, false).rule, SwitchRule::kThreeView);
  g.tuning.switching.odometry_bound = false;
  EXPECT_EQ(g.sw.Decide(SwitchRule::kThreeView, g.place, true).rule, SwitchRule::kThreeView);
  // A new localization re-anchors the bound where it puts the robot.
  g.tuning.switching.odometry_bound = true;
  EXPECT_EQ(g.sw.Decide(SwitchRule::kThreeView, g.place, true).rule, SwitchRule::kNone);
  g.place.Enter(2, false);
  EXPECT_EQ(g.sw.Decide(SwitchRule::kThreeView, g.place, true).rule, SwitchRule::kThreeView);
}

}  // namespace
}  // namespace vmap
