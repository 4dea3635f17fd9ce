// TaughtPath on routes built by hand: headings interpolated along edges, curvature, the law on
// the taught path and what is left of the route.
#include "libmap/navigation/taught_path.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "libmap/navigation/nav_units_test_util.h"

namespace vmap {
namespace {

using units::MakeRoute;

constexpr double kTol = 1e-12;

// Headings 0, 0, 0.2, 0.5, 0.5 over edges of 1, 0.5, 1 and 2 m: a straight, a left turn in two
// edges, a straight.
NavRoute TurningRoute() { return MakeRoute({0.0, 0.0, 0.2, 0.5, 0.5}, {1.0, 0.5, 1.0, 2.0}); }

TEST(TaughtPathTest, EdgeTurnIsTheHeadingChangeWrapped) {
  const NavRoute r = TurningRoute();
  const TaughtPath p(r);
  EXPECT_NEAR(*p.EdgeTurn(0), 0.0, kTol);
  EXPECT_NEAR(*p.EdgeTurn(1), 0.2, kTol);
  EXPECT_NEAR(*p.EdgeTurn(2), 0.3, kTol);
  // Across +-pi the turn is the short way round: 3.0 to -3.0 is +0.283 (left), not -6.
  const NavRoute w = MakeRoute({3.0, -3.0}, {1.0});
  EXPECT_NEAR(*TaughtPath(w).EdgeTurn(0), 2 * M_PI - 6.0, 1e-12);
  // A key image without odometry: no turn.
  const NavRoute n = MakeRoute({0.0, std::nullopt, 0.1}, {1.0, 1.0});
  EXPECT_FALSE(TaughtPath(n).EdgeTurn(0).has_value());
  EXPECT_FALSE(TaughtPath(n).EdgeTurn(1).has_value());
}

TEST(TaughtPathTest, PathCurvatureOfOneEdge) {
  const NavRoute r = TurningRoute();
  const TaughtPath p(r);
  EXPECT_NEAR(*p.PathCurvature(0), 0.0, kTol);
  EXPECT_NEAR(*p.PathCurvature(1), 0.2 / 0.5, kTol);
  EXPECT_NEAR(*p.PathCurvature(2), 0.3 / 1.0, kTol);
  EXPECT_FALSE(p.PathCurvature(4).has_value());  // the last key image: no edge from it
}

TEST(TaughtPathTest, PathCurvatureSpansAtLeastTwoCentimetres) {
  // Edges of 1 cm and 1.5 cm: the curvature from key 0 spans both (2.5 cm), 0.02 / 0.025, not
  // the first edge's own 0.01 / 0.01.
  const NavRoute r = MakeRoute({0.0, 0.01, 0.02, 0.5}, {0.01, 0.015, 1.0});
  const TaughtPath p(r);
  EXPECT_NEAR(*p.PathCurvature(0), 0.02 / 0.025, 1e-9);
  // From key 1: 1.5 cm is short too, on to key 3 over 1.015 m.
  EXPECT_NEAR(*p.PathCurvature(1), (0.5 - 0.01) / 1.015, 1e-9);
  // Exactly 2 cm is not more than 2 cm: it spans on.
  const NavRoute e = MakeRoute({0.0, 0.1, 0.4}, {0.02, 0.5});
  EXPECT_NEAR(*TaughtPath(e).PathCurvature(0), 0.4 / 0.52, 1e-9);
  // Less than 2 cm to the route's end: no curvature.
  const NavRoute s = MakeRoute({0.0, 0.01, 0.02}, {0.005, 0.01});
  EXPECT_FALSE(TaughtPath(s).PathCurvature(0).has_value());
  // An unknown length or a key image without odometry within the span: none.
  const NavRoute u = MakeRoute({0.0, 0.01, 0.3}, {0.01, -1.0});
  EXPECT_FALSE(TaughtPath(u).PathCurvature(0).has_value());
  const NavRoute o = MakeRoute({0.0, std::nullopt, 0.3}, {0.01, 1.0});
  EXPECT_FALSE(TaughtPath(o).PathCurvature(0).has_value());
}

TEST(TaughtPathTest, HeadingOnEdgeInterpolatesAndClamps) {
  const NavRoute r = TurningRoute();
  const TaughtPath p(r);
  EXPECT_NEAR(*p.HeadingOnEdge(1, 0.0), 0.0, kTol);
  EXPECT_NEAR(*p.HeadingOnEdge(1, 0.25), 0.1, kTol);
  EXPECT_NEAR(*p.HeadingOnEdge(1, 0.5), 0.2, kTol);
  // Clamped to the edge: before I_P the heading of I_P, past I_N that of I_N (not extrapolated).
  EXPECT_NEAR(*p.HeadingOnEdge(1, -0.3), 0.0, kTol);
  EXPECT_NEAR(*p.HeadingOnEdge(1, 3.0), 0.2, kTol);
  EXPECT_FALSE(p.HeadingOnEdge(4, 0.0).has_value());  // no edge from the last key image
  EXPECT_FALSE(p.HeadingOnEdge(-1, 0.0).has_value());
  // No length (unknown or zero) or no odometry: none.
  EXPECT_FALSE(TaughtPath(MakeRoute({0.0, 0.2}, {-1.0})).HeadingOnEdge(0, 0.1).has_value());
  EXPECT_FALSE(TaughtPath(MakeRoute({0.0, 0.2}, {0.0})).HeadingOnEdge(0, 0.0).has_value());
  EXPECT_FALSE(TaughtPath(MakeRoute({0.0, std::nullopt}, {1.0})).HeadingOnEdge(0, 0.1).has_value());
}

TEST(TaughtPathTest, HeadingAtRunsOnOverTheNextEdges) {
  const NavRoute r = TurningRoute();
  const TaughtPath p(r);
  EXPECT_NEAR(*p.HeadingAt(1, 0.25), 0.1, kTol);
  EXPECT_NEAR(*p.HeadingAt(1, 0.5), 0.2, kTol);              // at I_N
  EXPECT_NEAR(*p.HeadingAt(1, 0.5 + 0.5), 0.2 + 0.15, kTol);  // halfway along the next edge
  EXPECT_NEAR(*p.HeadingAt(0, 1.0 + 0.5 + 1.0 + 1.0), 0.5, kTol);
  // Before I_P: I_P's heading; past the route's end: the last key image's.
  EXPECT_NEAR(*p.HeadingAt(1, -1.0), 0.0, kTol);
  EXPECT_NEAR(*p.HeadingAt(1, 100.0), 0.5, kTol);
  EXPECT_FALSE(p.HeadingAt(4, 0.0).has_value());
  // An unknown length on the way: none.
  EXPECT_FALSE(TaughtPath(MakeRoute({0.0, 0.2, 0.4}, {1.0, -1.0})).HeadingAt(0, 1.5).has_value());
}

TEST(TaughtPathTest, HeadingAtTurnsAllAtOnceOverAZeroLengthEdge) {
  // Key 1 to key 2 has no length and turns 0.3: just before key 1 the heading is still about key
  // 1's, just past it already key 2's.
  const NavRoute r = MakeRoute({0.0, 0.1, 0.4, 0.4}, {1.0, 0.0, 1.0});
  const TaughtPath p(r);
  EXPECT_NEAR(*p.HeadingAt(0, 0.5), 0.05, kTol);
  EXPECT_NEAR(*p.HeadingAt(0, 1.0), 0.1, kTol);
  EXPECT_NEAR(*p.HeadingAt(0, 1.0 + 1e-9), 0.4, 1e-6);
  EXPECT_NEAR(*p.HeadingAt(0, 1.5), 0.4, kTol);
  // On the zero-length edge itself the heading is its end's.
  EXPECT_NEAR(*p.HeadingAt(1, 0.0), 0.4, kTol);
}

TEST(TaughtPathTest, LawLeadAgainstAHandComputation) {
  const NavRoute r = TurningRoute();
  const TaughtPath p(r);
  LawWeights w;
  w.lambda = 2.0;
  w.h1 = 0.6;  // SideWeights normalizes (0.6, 0.2) to (0.75, 0.25)
  w.h2 = 0.2;
  // I_N = key 2 (0.2), I_NN = key 3 (0.5), here 0.1: 2 (0.75 (0.2 - 0.1) + 0.25 (0.5 - 0.1)).
  EXPECT_NEAR(*p.LawLead(1, 0.1, w), 2.0 * (0.75 * 0.1 + 0.25 * 0.4), kTol);
  // I_N = key 1 (0), I_NN = key 2 (0.2), here 0.1: 2 (0.75 (-0.1) + 0.25 (0.1)) = -0.1.
  EXPECT_NEAR(*p.LawLead(0, 0.1, w), -0.1, kTol);
  // On the last edge I_N's alone (weight 1): lambda (0.5 - 0.2).
  EXPECT_NEAR(*p.LawLead(3, 0.2, w), 2.0 * 0.3, kTol);
  // Headings across +-pi: the error is wrapped.
  const NavRoute wr = MakeRoute({3.0, 3.1, -3.1}, {1.0, 1.0});
  LawWeights one;  // lambda 1, h 0.7 / 0.3
  EXPECT_NEAR(*TaughtPath(wr).LawLead(0, 3.0, one), 0.7 * 0.1 + 0.3 * (2 * M_PI - 6.1), 1e-9);
  // No odometry at I_N or I_NN: none.
  EXPECT_FALSE(TaughtPath(MakeRoute({0.0, 0.0, std::nullopt}, {1.0, 1.0})).LawLead(0, 0.0, one).has_value());
  EXPECT_FALSE(TaughtPath(MakeRoute({0.0, std::nullopt, 0.0}, {1.0, 1.0})).LawLead(0, 0.0, one).has_value());
}

TEST(TaughtPathTest, HeadingChangeAheadOverSeveralEdges) {
  const NavRoute r = TurningRoute();
  const TaughtPath p(r);
  // From 0.5 m along edge 0 over 1.5 m: 0.5 m of edge 0 (no turn), all of edge 1 (0.2), half of
  // edge 2 (0.15).
  EXPECT_NEAR(*p.HeadingChangeAhead(0, 0.5, 1.5), 0.35, kTol);
  EXPECT_NEAR(*p.HeadingChangeAhead(0, 0.5, 1.5), *p.HeadingAt(0, 2.0) - *p.HeadingAt(0, 0.5), kTol);
  EXPECT_NEAR(*p.HeadingChangeAhead(1, 0.1, 0.2), 0.2 * 0.2 / 0.5, kTol);
  EXPECT_NEAR(*p.HeadingChangeAhead(1, 0.1, 0.0), 0.0, kTol);
  // Past the route's end: what is left of the turn.
  EXPECT_NEAR(*p.HeadingChangeAhead(1, 0.25, 100.0), 0.1 + 0.3, kTol);
  // A zero-length edge on the way turns all at once.
  const NavRoute z = MakeRoute({0.0, 0.1, 0.4, 0.4}, {1.0, 0.0, 1.0});
  EXPECT_NEAR(*TaughtPath(z).HeadingChangeAhead(0, 0.5, 1.0), 0.05 + 0.3 + 0.0, kTol);
  EXPECT_FALSE(TaughtPath(MakeRoute({0.0, std::nullopt, 0.0}, {1.0, 1.0})).HeadingChangeAhead(0, 0.0, 1.5).has_value());
}

TEST(TaughtPathTest, RemainingRoute) {
  const NavRoute r = TurningRoute();
  const TaughtPath p(r);
  EXPECT_NEAR(p.RemainingRoute(0, 0.0), 4.5, kTol);
  EXPECT_NEAR(p.RemainingRoute(1, 0.2), 3.5 - 0.2, kTol);
  EXPECT_NEAR(p.RemainingRoute(3, 0.5), 1.5, kTol);
  EXPECT_NEAR(p.RemainingRoute(4, 0.0), 0.0, kTol);
  // An edge ahead without a taught length: infinite; one behind does not matter.
  const NavRoute u = MakeRoute({0.0, 0.0, 0.0, 0.0}, {-1.0, 1.0, 2.0});
  const TaughtPath pu(u);
  EXPECT_EQ(pu.RemainingRoute(0, 0.3), std::numeric_limits<double>::infinity());
  EXPECT_NEAR(pu.RemainingRoute(1, 0.3), 2.7, kTol);
  const NavRoute v = MakeRoute({0.0, 0.0, 0.0, 0.0}, {1.0, 1.0, -1.0});
  EXPECT_EQ(TaughtPath(v).RemainingRoute(1, 0.0), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace vmap
