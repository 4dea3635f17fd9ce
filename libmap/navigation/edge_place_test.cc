// EdgePlace: the place along the edge carried across switches, set and pulled by the view's
// measures through the gate and the votes, its trust, and MI's halfway rule.
#include "libmap/navigation/edge_place.h"

#include <gtest/gtest.h>

#include "libmap/navigation/nav_units_test_util.h"

namespace vmap {
namespace {

constexpr double kTol = 1e-12;

// Six key images 1 m apart; the lines + points profile that carries early switches (least
// squares) and the one that does not (weighted), MI's, and the default place tuning.
struct Fixture {
  NavRoute route = units::StraightRoute(6, 1.0, KeyFamily::kLinesPoints);
  TaughtPath path{route};
  NavTuning tuning;
  const NavProfile& carry = tuning.lines_points_least_squares;
  const NavProfile& no_carry = tuning.lines_points_weighted;
};

// Sets a known place `fraction` along edge p (1 m long) after a localization: one measure of the
// lines (no gate, no votes), three of MI's zoom (the votes).
void SetKnown(EdgePlace& e, int p, double fraction) {
  e.Enter(p, false);
  for (int i = 0; i < 3 && !e.Update(fraction, true, true); ++i) {
  }
  ASSERT_TRUE(e.Known());
  ASSERT_NEAR(e.place_m(), fraction, 1e-12);
}

TEST(EdgePlaceTest, EnterBySwitchCountsTheLocalizationDoesNot) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  e.Enter(2, false);
  EXPECT_EQ(e.prev(), 2);
  EXPECT_DOUBLE_EQ(e.place_m(), 0.0);
  EXPECT_FALSE(e.counted());
  EXPECT_FALSE(e.Known());
  EXPECT_NEAR(e.Remaining(), 3.0, kTol);
  e.Enter(3, true);
  EXPECT_EQ(e.prev(), 3);
  EXPECT_DOUBLE_EQ(e.place_m(), 0.0);
  EXPECT_TRUE(e.counted());
  EXPECT_FALSE(e.Known());  // counted from the switch, never measured
  e.Advance(0.4);
  EXPECT_NEAR(e.place_m(), 0.4, kTol);
  EXPECT_NEAR(e.Remaining(), 1.6, kTol);
  // A localization drops a known place: the place within the new edge is unknown.
  SetKnown(e, 1, 0.5);
  e.Enter(1, false);
  EXPECT_FALSE(e.Known());
  EXPECT_FALSE(e.counted());
  EXPECT_DOUBLE_EQ(e.place_m(), 0.0);
}

TEST(EdgePlaceTest, LateSwitchCarriesTheExcess) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  e.Enter(0, true);
  e.Advance(1.3);  // 0.3 m past I_N's place when the switch comes
  e.Enter(1, true);
  EXPECT_NEAR(e.place_m(), 0.3, kTol);
  // Not after a localization (the place was not counted): nothing to carry.
  e.Enter(1, false);
  e.Advance(1.3);
  e.Enter(2, true);
  EXPECT_DOUBLE_EQ(e.place_m(), 0.0);
  // Nor into the first edge (no edge behind it).
  EdgePlace g(f.path, f.carry, f.tuning.place, false);
  g.Enter(1, true);
  g.Advance(2.0);
  g.Enter(0, true);
  EXPECT_DOUBLE_EQ(g.place_m(), 0.0);
}

TEST(EdgePlaceTest, EarlySwitchCarriedOnlyWhereTheProfileSaysAndThePlaceIsKnown) {
  Fixture f;
  {
    // Known place, carrying profile: the switch 0.2 m short of I_N leaves the robot 0.2 m behind
    // the new I_P.
    EdgePlace e(f.path, f.carry, f.tuning.place, false);
    SetKnown(e, 1, 0.5);
    e.Advance(0.3);
    e.Enter(2, true);
    EXPECT_NEAR(e.place_m(), -0.2, kTol);
    EXPECT_TRUE(e.Known());  // the switch does not drop the trust
    // A switch right at I_P's place: at most an edge behind.
    e.Enter(3, true);
    EXPECT_NEAR(e.place_m(), -1.0, kTol);
  }
  {
    // The same with the profile that does not carry early switches: dropped.
    EdgePlace e(f.path, f.no_carry, f.tuning.place, false);
    SetKnown(e, 1, 0.5);
    e.Advance(0.3);
    e.Enter(2, true);
    EXPECT_DOUBLE_EQ(e.place_m(), 0.0);
  }
  {
    // Carrying profile, the place only counted (not known): dropped.
    EdgePlace e(f.path, f.carry, f.tuning.place, false);
    e.Enter(1, true);
    e.Advance(0.8);
    e.Enter(2, true);
    EXPECT_DOUBLE_EQ(e.place_m(), 0.0);
  }
}

TEST(EdgePlaceTest, LinesMeasureSetsAnUnknownPlaceAtOnce) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  e.Enter(1, false);
  const auto r = e.Update(0.6, true, true);
  ASSERT_TRUE(r.has_value());
  EXPECT_DOUBLE_EQ(*r, 0.6);
  EXPECT_NEAR(e.place_m(), 0.6, kTol);
  EXPECT_TRUE(e.counted());
  EXPECT_TRUE(e.Known());
  // Where it is known the lines' measure pulls it by place_gain, whatever its distance (no gate).
  ASSERT_TRUE(e.Update(0.2, true, true).has_value());
  EXPECT_NEAR(e.place_m(), 0.6 + f.carry.place_gain * (0.2 - 0.6), kTol);
}

TEST(EdgePlaceTest, UnknownPlaceSetByThreeAgreeingCornerMeasuresNotTwo) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  e.Enter(1, false);
  EXPECT_FALSE(e.Update(0.40, false, true).has_value());
  e.Advance(0.05);  // the measures agree on the offset from the odometry, not the fraction
  EXPECT_FALSE(e.Update(0.46, false, true).has_value());
  EXPECT_FALSE(e.counted());
  EXPECT_FALSE(e.Known());
  EXPECT_NEAR(e.place_m(), 0.05, kTol);  // two measures: still the odometry's
  e.Advance(0.05);
  const auto r = e.Update(0.49, false, true);
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(e.place_m(), 0.49, kTol);  // set, not pulled
  EXPECT_TRUE(e.counted());
  EXPECT_TRUE(e.Known());
}

TEST(EdgePlaceTest, DisagreeingMeasuresStartTheVotesAgain) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  e.Enter(1, false);
  EXPECT_FALSE(e.Update(0.40, false, true).has_value());
  EXPECT_FALSE(e.Update(0.41, false, true).has_value());
  EXPECT_FALSE(e.Update(0.80, false, true).has_value());  // 0.39 off: a new candidate
  EXPECT_FALSE(e.Update(0.42, false, true).has_value());  // and again
  EXPECT_FALSE(e.Update(0.43, false, true).has_value());
  EXPECT_FALSE(e.Known());
  EXPECT_TRUE(e.Update(0.44, false, true).has_value());
  EXPECT_NEAR(e.place_m(), 0.44, kTol);
  // No measure: nothing changes.
  EXPECT_FALSE(e.Update(std::nullopt, false, true).has_value());
  EXPECT_NEAR(e.place_m(), 0.44, kTol);
}

TEST(EdgePlaceTest, GateLeavesOutAMeasureFarFromAKnownPlace) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  SetKnown(e, 1, 0.5);
  // 0.3 of the edge away (the gate is 0.15 of it + 2 cm): left out, the place stays.
  EXPECT_FALSE(e.Update(0.8, false, true).has_value());
  EXPECT_NEAR(e.place_m(), 0.5, kTol);
  // 0.16 away: within the gate, pulled by place_gain.
  const auto r = e.Update(0.66, false, true);
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(e.place_m(), 0.5 + 0.5 * 0.16, kTol);
}

TEST(EdgePlaceTest, CornersRecoverVotesResetTheKnownPlace) {
  Fixture f;
  ASSERT_EQ(f.tuning.place.place_recover_votes, 6);
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  SetKnown(e, 1, 0.2);
  // Five measures in a row left out that agree (0.7 +- 0.01): the place stays.
  for (double m : {0.70, 0.71, 0.69, 0.70, 0.71}) {
    EXPECT_FALSE(e.Update(m, false, true).has_value()) << m;
    EXPECT_NEAR(e.place_m(), 0.2, kTol);
  }
  // The sixth re-sets it to the measure (not pulled by place_gain).
  const auto r = e.Update(0.70, false, true);
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(e.place_m(), 0.70, kTol);
  EXPECT_TRUE(e.Known());
}

TEST(EdgePlaceTest, RecoverVotesStartAgainAfterAMeasureThatPasses) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  SetKnown(e, 1, 0.2);
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(e.Update(0.7, false, true).has_value());
  EXPECT_TRUE(e.Update(0.22, false, true).has_value());  // passes the gate: the outliers reset
  const double place = e.place_m();
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(e.Update(0.7, false, true).has_value());
  EXPECT_NEAR(e.place_m(), place, kTol);
  // Outliers that disagree with each other never add up either.
  for (int i = 0; i < 12; ++i) EXPECT_FALSE(e.Update(i % 2 ? 0.7 : 0.95, false, true).has_value());
  EXPECT_NEAR(e.place_m(), place, kTol);
}

TEST(EdgePlaceTest, NoRecoverVotesWhereTurnedOffOrForMi) {
  Fixture f;
  NavTuning off = f.tuning;
  off.place.place_recover_votes = 0;
  EdgePlace e(f.path, f.carry, off.place, false);
  SetKnown(e, 1, 0.2);
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(e.Update(0.7, false, true).has_value());
  EXPECT_NEAR(e.place_m(), 0.2, kTol);
  // MI's zoom passes the gate but never re-sets a known place.
  EdgePlace mi(f.path, f.tuning.mi, f.tuning.place, true);
  SetKnown(mi, 1, 0.2);
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(mi.Update(0.7, false, true).has_value());
  EXPECT_NEAR(mi.place_m(), 0.2, kTol);
}

TEST(EdgePlaceTest, MiJumpRuleWhereCountedButNotKnown) {
  Fixture f;
  EdgePlace mi(f.path, f.tuning.mi, f.tuning.place, true);
  mi.Enter(1, true);  // counted from a switch, not measured: about half an edge off at worst
  ASSERT_TRUE(mi.counted());
  ASSERT_FALSE(mi.Known());
  // 0.6 of the edge from the odometry's place (more than 0.5 + 5 cm): no vote, however many.
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(mi.Update(0.6, false, true).has_value());
  EXPECT_DOUBLE_EQ(mi.place_m(), 0.0);
  EXPECT_FALSE(mi.Known());
  // 0.5 away: votes, and three set the place.
  EXPECT_FALSE(mi.Update(0.5, false, true).has_value());
  EXPECT_FALSE(mi.Update(0.5, false, true).has_value());
  EXPECT_TRUE(mi.Update(0.5, false, true).has_value());
  EXPECT_NEAR(mi.place_m(), 0.5, kTol);
  EXPECT_TRUE(mi.Known());
  // The corners have no jump rule: 0.6 away sets their counted place after three votes.
  EdgePlace c(f.path, f.carry, f.tuning.place, false);
  c.Enter(1, true);
  EXPECT_FALSE(c.Update(0.6, false, true).has_value());
  EXPECT_FALSE(c.Update(0.6, false, true).has_value());
  EXPECT_TRUE(c.Update(0.6, false, true).has_value());
  EXPECT_NEAR(c.place_m(), 0.6, kTol);
  // After a localization (not counted) MI's far measures vote too.
  EdgePlace l(f.path, f.tuning.mi, f.tuning.place, true);
  l.Enter(1, false);
  EXPECT_FALSE(l.Update(0.9, false, true).has_value());
  EXPECT_FALSE(l.Update(0.9, false, true).has_value());
  EXPECT_TRUE(l.Update(0.9, false, true).has_value());
  EXPECT_NEAR(l.place_m(), 0.9, kTol);
}

TEST(EdgePlaceTest, KnownExpiresAfterPlaceTrustOfOdometry) {
  Fixture f;
  ASSERT_DOUBLE_EQ(f.carry.place_trust_m, 3.0);
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  SetKnown(e, 0, 0.1);
  e.Advance(1.5);
  EXPECT_TRUE(e.Known());
  e.Advance(1.5);  // 3.0 m: still trusted
  EXPECT_TRUE(e.Known());
  e.Advance(0.01);
  EXPECT_FALSE(e.Known());
  // A measure trusts it again for as long.
  ASSERT_TRUE(e.Update(0.5, true, true).has_value());
  EXPECT_TRUE(e.Known());
  // The trust runs across switches (odometry, not edges).
  e.Advance(0.5);
  e.Enter(1, true);
  e.Advance(2.4);
  EXPECT_TRUE(e.Known());
  e.Advance(0.2);
  EXPECT_FALSE(e.Known());
  // place_gain 0: no place rules, never known.
  NavProfile none = f.carry;
  none.place_gain = 0;
  EdgePlace n(f.path, none, f.tuning.place, false);
  n.Enter(1, false);
  n.Update(0.5, true, true);
  EXPECT_FALSE(n.Known());
  EXPECT_DOUBLE_EQ(n.place_m(), 0.0);
}

TEST(EdgePlaceTest, NoPlaceSetWithoutOdometry) {
  Fixture f;
  EdgePlace e(f.path, f.carry, f.tuning.place, false);
  e.Enter(1, false);
  e.Update(0.6, true, false);
  EXPECT_FALSE(e.counted());
  EXPECT_FALSE(e.Known());
  EXPECT_DOUBLE_EQ(e.place_m(), 0.0);
}

TEST(EdgePlaceTest, MiBlindFinishInTheLastMetre) {
  Fixture f;
  const NavRoute route = units::StraightRoute(4, 2.0, KeyFamily::kMi);
  const TaughtPath path(route);
  EdgePlace mi(path, f.tuning.mi, f.tuning.place, true);
  mi.Enter(2, true);  // onto the last edge by a switch
  EXPECT_FALSE(mi.Known());
  mi.Advance(0.9);
  EXPECT_FALSE(mi.Known());  // 1.1 m left
  mi.Advance(0.2);
  EXPECT_TRUE(mi.Known());  // 0.9 m left
  EXPECT_FALSE(mi.MiHalfway());
  // Not after a localization into the last edge (the place not counted), nor for other families.
  EdgePlace loc(path, f.tuning.mi, f.tuning.place, true);
  loc.Enter(2, false);
  loc.Advance(1.5);
  EXPECT_FALSE(loc.Known());
  EdgePlace lines(path, f.tuning.lines, f.tuning.place, false);
  lines.Enter(2, true);
  lines.Advance(1.5);
  EXPECT_FALSE(lines.Known());
}

TEST(EdgePlaceTest, SwitchSpanHalfwayForMi) {
  Fixture f;
  const NavRoute route = units::MakeRoute({0.0, 0.0, 0.0, 0.0, 0.0}, {1.0, 2.0, 3.0, 4.0}, KeyFamily::kMi);
  const TaughtPath path(route);
  EdgePlace mi(path, f.tuning.mi, f.tuning.place, true);
  mi.Enter(0, true);
  ASSERT_TRUE(mi.MiHalfway());
  // From the middle of edge p to the middle of p + 1.
  EXPECT_NEAR(mi.SwitchSpan(0), 1.5, kTol);
  EXPECT_NEAR(mi.SwitchSpan(1), 2.5, kTol);
  EXPECT_NEAR(mi.SwitchSpan(2), 3.5, kTol);
  EXPECT_NEAR(mi.SwitchSpan(3), 4.0, kTol);  // the last edge: its own length
  // Where MI's place is known it switches at I_N's place: the edge's length.
  SetKnown(mi, 0, 0.5);
  EXPECT_FALSE(mi.MiHalfway());
  EXPECT_NEAR(mi.SwitchSpan(0), 1.0, kTol);
  EXPECT_NEAR(mi.SwitchSpan(1), 2.0, kTol);
  // The other families: the length.
  EdgePlace lines(path, f.tuning.lines, f.tuning.place, false);
  lines.Enter(0, true);
  EXPECT_FALSE(lines.MiHalfway());
  EXPECT_NEAR(lines.SwitchSpan(1), 2.0, kTol);
  // MI's late-switch carry uses the halfway span: 1.7 m on edge 0 is 0.2 m past its middle-to-
  // middle span of 1.5 m.
  EdgePlace carry(path, f.tuning.mi, f.tuning.place, true);
  carry.Enter(0, true);
  carry.Advance(1.7);
  carry.Enter(1, true);
  EXPECT_NEAR(carry.place_m(), 0.2, 1e-9);
}

}  // namespace
}  // namespace vmap
