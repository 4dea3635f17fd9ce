// ServoController on routes that turn: the lead compensation where the place is known and MI's
// halfway version where it is not, the curvature feed-forward, and the command's limits.
#include "libmap/navigation/servo_controller.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "libmap/navigation/nav_units_test_util.h"

namespace vmap {
namespace {

constexpr double kTol = 1e-12;

LawTerm Law(double omega) {
  LawTerm t;
  t.omega = omega;
  t.count = 10;
  return t;
}

// Headings 0, 0, 0.3, 0.6, 0.6 over 1 m edges: edges 1 and 2 turn left at 0.3 rad/m.
struct Turning {
  explicit Turning(KeyFamily family = KeyFamily::kLinesPoints,
                   std::vector<std::optional<double>> headings = {0.0, 0.0, 0.3, 0.6, 0.6})
      : route(units::MakeRoute(headings, std::vector<double>(headings.size() - 1, 1.0), family)), path(route), family(family) {
    options.settings.gain = 0.8;
  }
  const NavProfile& profile() const { return options.tuning.Profile(family, options.settings.law); }
  NavRoute route;
  TaughtPath path;
  KeyFamily family;
  NavigatorOptions options;
};

// A known place `fraction` of the (1 m) edge p: one lines measure, or three of MI's zoom.
void SetKnown(EdgePlace& e, int p, double fraction) {
  e.Enter(p, false);
  for (int i = 0; i < 3 && !e.Update(fraction, true, true); ++i) {
  }
  ASSERT_TRUE(e.Known());
  ASSERT_NEAR(e.place_m(), fraction, kTol);
}

TEST(ServoControllerTest, LeadCompensationWhereThePlaceIsKnown) {
  Turning t;
  const NavProfile& pr = t.profile();
  ASSERT_DOUBLE_EQ(pr.lead.fraction, 0.75);  // lines + points (weighted): 0.75, aim 4 cm
  ASSERT_DOUBLE_EQ(pr.lead.aim_m, 0.04);
  const LawWeights w = LawWeightsFor(t.options, pr, false);
  for (double at : {0.0, 0.4, 0.9}) {
    EdgePlace place(t.path, pr, t.options.tuning.place, false);
    SetKnown(place, 1, at);
    ServoController sc(t.path, t.options, pr, t.family);
    const ServoCommand c = sc.Command(Law(0.2), 0.0, place, true, 0.0);
    const double here = *t.path.HeadingOnEdge(1, at);
    const double expected =
        pr.lead.fraction * (*t.path.LawLead(1, here, w) - t.options.settings.gain * *t.path.HeadingChangeAhead(1, at, pr.lead.aim_m));
    EXPECT_NEAR(c.omega_lead, expected, kTol) << at;
    EXPECT_NEAR(c.omega_law, 0.2 - expected, kTol) << at;
  }
  // By hand at 0.4 m: heading 0.12; the law on the path 0.8 (0.7 (0.3 - 0.12) + 0.3 (0.6 -
  // 0.12)) = 0.216; 4 cm ahead the path turns 0.012; 0.75 (0.216 - 0.8 x 0.012) = 0.1548.
  EdgePlace place(t.path, pr, t.options.tuning.place, false);
  SetKnown(place, 1, 0.4);
  ServoController sc(t.path, t.options, pr, t.family);
  const ServoCommand c = sc.Command(Law(0.2), 0.0, place, true, 0.0);
  EXPECT_NEAR(c.omega_lead, 0.1548, 1e-12);
  EXPECT_NEAR(c.omega_law, 0.0452, 1e-12);
  EXPECT_NEAR(c.omega, 0.0452, 1e-12);  // the first command: no filter, rate or feed-forward
  EXPECT_DOUBLE_EQ(c.omega_feedforward, 0.0);
  EXPECT_DOUBLE_EQ(c.v, t.options.settings.cruise_speed);
}

TEST(ServoControllerTest, NoLeadWhereThePlaceIsNotKnown) {
  Turning t;
  const NavProfile& pr = t.profile();
  EdgePlace place(t.path, pr, t.options.tuning.place, false);
  place.Enter(1, true);  // counted from a switch, not measured
  place.Advance(0.4);
  ServoController sc(t.path, t.options, pr, t.family);
  ServoCommand c = sc.Command(Law(0.2), 0.0, place, true, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_lead, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_law, 0.2);
  place.Enter(1, false);  // after a localization
  c = sc.Command(Law(0.2), 0.0, place, true, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_lead, 0.0);
  // Known, but a frame without odometry, or no law: none either.
  SetKnown(place, 1, 0.4);
  c = sc.Command(Law(0.2), 0.0, place, false, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_lead, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_law, 0.2);
  c = sc.Command(std::nullopt, 0.0, place, true, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_lead, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_law, 0.0);
  // fraction 0: off.
  t.options.tuning.Profile(t.family, t.options.settings.law).lead.fraction = 0;
  ServoController off(t.path, t.options, pr, t.family);
  EXPECT_DOUBLE_EQ(off.Command(Law(0.2), 0.0, place, true, 0.0).omega_lead, 0.0);
}

TEST(ServoControllerTest, MiLeadWhereKnownOnlyWhereTheViewRegisters) {
  Turning t(KeyFamily::kMi);
  const NavProfile& pr = t.profile();
  ASSERT_DOUBLE_EQ(pr.lead.fraction, 0.625);
  ASSERT_DOUBLE_EQ(pr.lead.aim_m, 0.0);
  EdgePlace place(t.path, pr, t.options.tuning.place, true);
  SetKnown(place, 1, 0.4);
  ServoController sc(t.path, t.options, pr, t.family);
  // MI with I_N 0.5 or more: 0.625 x 0.216.
  EXPECT_NEAR(sc.Command(Law(0.2), 0.5, place, true, 0.0).omega_lead, 0.625 * 0.216, 1e-12);
  // Under it: none (and not the halfway rule: the place is known).
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.2), 0.49, place, true, 0.0).omega_lead, 0.0);
}

TEST(ServoControllerTest, MiHalfwayLeadOnlyInTurns) {
  // Straight for two edges, then edges 2 and 3 turn 0.3 rad/m.
  Turning t(KeyFamily::kMi, {0.0, 0.0, 0.0, 0.3, 0.6, 0.6, 0.6});
  const NavProfile& pr = t.profile();
  ASSERT_DOUBLE_EQ(pr.lead_halfway, 0.4);
  const LawWeights w = LawWeightsFor(t.options, pr, false);
  EdgePlace place(t.path, pr, t.options.tuning.place, true);
  place.Enter(2, true);
  place.Advance(0.2);
  ASSERT_TRUE(place.MiHalfway());
  ServoController sc(t.path, t.options, pr, t.family);
  // The place taken to be half the edge plus the odometry: 0.7 m, heading 0.21; the law there
  // 0.8 (0.7 (0.3 - 0.21) + 0.3 (0.6 - 0.21)) = 0.144; 0.4 of it.
  ServoCommand c = sc.Command(Law(0.1), 0.6, place, true, 0.0);
  EXPECT_NEAR(c.omega_lead, 0.4 * *t.path.LawLead(2, *t.path.HeadingAt(2, 0.7), w), kTol);
  EXPECT_NEAR(c.omega_lead, 0.0576, 1e-12);
  EXPECT_NEAR(c.omega_law, 0.1 - 0.0576, 1e-12);
  // MI with I_N under 0.5: none.
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.1), 0.45, place, true, 0.0).omega_lead, 0.0);
  // On the straight (the curvature under the robot 0): none.
  place.Enter(0, true);
  place.Advance(0.2);
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.1), 0.6, place, true, 0.0).omega_lead, 0.0);
  // lead_halfway 0: off.
  t.options.tuning.mi.lead_halfway = 0;
  place.Enter(2, true);
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.1), 0.6, place, true, 0.0).omega_lead, 0.0);
}

TEST(ServoControllerTest, MiHalfwayLeadFromCurvatureOfOneTenthPerMetre) {
  // The curvature under the robot where MI's rule holds is the mean of edge p's and p + 1's.
  auto lead = [](std::vector<std::optional<double>> headings) {
    Turning t(KeyFamily::kMi, headings);
    EdgePlace place(t.path, t.profile(), t.options.tuning.place, true);
    place.Enter(0, true);
    ServoController sc(t.path, t.options, t.profile(), t.family);
    return sc.Command(Law(0.1), 0.6, place, true, 0.0).omega_lead;
  };
  EXPECT_DOUBLE_EQ(lead({0.0, 0.08, 0.18, 0.18}), 0.0);   // (0.08 + 0.10) / 2 = 0.09
  EXPECT_NE(lead({0.0, 0.10, 0.22, 0.22}), 0.0);          // (0.10 + 0.12) / 2 = 0.11
  EXPECT_NE(lead({0.0, -0.10, -0.22, -0.22}), 0.0);       // right turns too
  EXPECT_DOUBLE_EQ(lead({0.0, 0.0, 0.18, 0.18}), 0.0);    // 0.09
}

TEST(ServoControllerTest, FeedForwardIsTheLastSpeedTimesTheCurvature) {
  Turning t;
  t.options.settings.omega_filter_s = 0;
  t.options.settings.max_omega_rate = 100;
  const NavProfile& pr = t.profile();
  EdgePlace place(t.path, pr, t.options.tuning.place, false);
  place.Enter(1, false);  // no lead: the place is not known
  ServoController sc(t.path, t.options, pr, t.family);
  ServoCommand c = sc.Command(Law(0.01), 0.0, place, true, 0.0);
  EXPECT_DOUBLE_EQ(c.omega_feedforward, 0.0);  // no speed commanded yet
  EXPECT_DOUBLE_EQ(c.v, 0.15);
  c = sc.Command(Law(0.01), 0.0, place, true, 0.2);
  EXPECT_NEAR(c.omega_feedforward, 0.15 * 0.3, kTol);
  EXPECT_NEAR(c.omega, 0.01 + 0.045, kTol);
  EXPECT_DOUBLE_EQ(c.v, 0.08);  // 0.055 rad/s is a turn
  c = sc.Command(Law(0.01), 0.0, place, true, 0.2);
  EXPECT_NEAR(c.omega_feedforward, 0.08 * 0.3, kTol);
  // On the straight edge 0: none.
  place.Enter(0, false);
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.01), 0.0, place, true, 0.2).omega_feedforward, 0.0);
  // Off by the law tuning.
  t.options.tuning.law.curvature_feedforward = false;
  place.Enter(1, false);
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.01), 0.0, place, true, 0.2).omega_feedforward, 0.0);
}

TEST(ServoControllerTest, MiFeedForwardOfTheMeanCurvatureWhereItsRuleHolds) {
  Turning t(KeyFamily::kMi, {0.0, 0.0, 0.0, 0.3, 0.6, 0.6, 0.6});
  t.options.settings.omega_filter_s = 0;
  t.options.settings.max_omega_rate = 100;
  t.options.tuning.mi.lead_halfway = 0;
  const NavProfile& pr = t.profile();
  EdgePlace place(t.path, pr, t.options.tuning.place, true);
  place.Enter(1, true);
  ASSERT_TRUE(place.MiHalfway());
  ServoController sc(t.path, t.options, pr, t.family);
  const double v = sc.Command(Law(0.0), 0.6, place, true, 0.0).v;
  EXPECT_NEAR(sc.Command(Law(0.0), 0.6, place, true, 0.2).omega_feedforward, v * 0.5 * (0.0 + 0.3), kTol);
  // Known: edge 1's own (straight).
  SetKnown(place, 1, 0.5);
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.0), 0.6, place, true, 0.2).omega_feedforward, 0.0);
}

TEST(ServoControllerTest, CommandLimits) {
  Turning t(KeyFamily::kLinesPoints, {0.0, 0.0, 0.0});  // straight: no feed-forward
  t.options.settings.omega_filter_s = 0;
  const NavProfile& pr = t.profile();
  EdgePlace place(t.path, pr, t.options.tuning.place, false);
  place.Enter(0, false);
  ServoController sc(t.path, t.options, pr, t.family);
  // Clamped to max_omega 0.6 rad/s, the forward speed the turn speed.
  ServoCommand c = sc.Command(Law(5.0), 0.0, place, true, 0.0);
  EXPECT_DOUBLE_EQ(c.omega, 0.6);
  EXPECT_DOUBLE_EQ(c.omega_law, 5.0);  // the law's, before the limits
  EXPECT_DOUBLE_EQ(c.v, 0.08);
  // Rate-limited to 1.5 rad/s^2: 0.15 rad/s in 0.1 s.
  c = sc.Command(Law(-5.0), 0.0, place, true, 0.1);
  EXPECT_NEAR(c.omega, 0.45, kTol);
  // Slow enough: the cruise speed.
  c = sc.Command(Law(0.04), 0.0, place, true, 10.0);
  EXPECT_NEAR(c.omega, 0.04, kTol);
  EXPECT_DOUBLE_EQ(c.v, 0.15);
  // Not finite: 0.
  c = sc.Command(Law(std::numeric_limits<double>::quiet_NaN()), 0.0, place, true, 10.0);
  EXPECT_DOUBLE_EQ(c.omega, 0.0);
  // No law: 0.
  c = sc.Command(std::nullopt, 0.0, place, true, 10.0);
  EXPECT_DOUBLE_EQ(c.omega, 0.0);
}

TEST(ServoControllerTest, FilterAndStop) {
  Turning t(KeyFamily::kLinesPoints, {0.0, 0.0, 0.0});
  t.options.settings.omega_filter_s = 0.3;
  t.options.settings.max_omega_rate = 100;
  const NavProfile& pr = t.profile();
  EdgePlace place(t.path, pr, t.options.tuning.place, false);
  place.Enter(0, false);
  ServoController sc(t.path, t.options, pr, t.family);
  EXPECT_DOUBLE_EQ(sc.Command(Law(0.0), 0.0, place, true, 0.0).omega, 0.0);
  // First-order low-pass: 0.1 / (0.3 + 0.1) of the step.
  EXPECT_NEAR(sc.Command(Law(0.4), 0.0, place, true, 0.1).omega, 0.1, kTol);
  EXPECT_NEAR(sc.Command(Law(0.4), 0.0, place, true, 0.1).omega, 0.175, kTol);
  // Stopped: from zero again.
  sc.Stop();
  EXPECT_NEAR(sc.Command(Law(0.4), 0.0, place, true, 0.1).omega, 0.1, kTol);
}

}  // namespace
}  // namespace vmap
