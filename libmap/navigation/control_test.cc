// The control laws: the line and point Jacobians against finite differences of a rotating
// camera, and the signs and weights of (6.13), (7.6), (7.7), (7.10), (5.23).
#include "libmap/navigation/control.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace vmap {
namespace {

// Normalized projection of a world point for a camera yawed by `yaw` (robot rotation, positive
// to the left). Camera frame: x right, y down, z forward; a left turn rotates the scene to the
// right in the image.
Eigen::Vector2d Project(const Eigen::Vector3d& x_in_cam0, double yaw) {
  // The robot turning left by yaw = the camera rotating about its -y axis by yaw.
  const Eigen::Matrix3d cam_from_cam0 = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d p = cam_from_cam0 * x_in_cam0;
  return {p.x() / p.z(), p.y() / p.z()};
}

TEST(PolarLine, XAndJacobianMatchFiniteDifferences) {
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> lines = {
      {{-1.0, -0.5, 3.0}, {-1.2, 0.8, 3.5}},  // near-vertical, left
      {{0.7, -0.6, 2.5}, {1.4, 0.9, 4.0}},    // oblique, right
      {{-1.0, 0.4, 3.0}, {1.5, 0.5, 3.2}},    // near-horizontal
      {{0.2, -1.0, 5.0}, {0.25, 1.0, 5.0}},   // vertical, centre
  };
  for (const auto& [A, B] : lines) {
    const double h = 1e-6;
    auto x_at = [&](double yaw) { return PolarLine::FromPoints(Project(A, yaw), Project(B, yaw)).X(); };
    const double numeric = (x_at(h) - x_at(-h)) / (2 * h);
    const PolarLine l = PolarLine::FromPoints(Project(A, 0), Project(B, 0));
    EXPECT_NEAR(l.JOmega(), numeric, 1e-5) << A.transpose() << " / " << B.transpose();
  }
}

TEST(PolarLine, IndependentOfSegmentDirection) {
  const Eigen::Vector2d p(0.3, -0.2), q(-0.1, 0.4);
  const PolarLine a = PolarLine::FromPoints(p, q), b = PolarLine::FromPoints(q, p);
  EXPECT_NEAR(a.X(), b.X(), 1e-12);
  EXPECT_NEAR(a.JOmega(), b.JOmega(), 1e-12);
  EXPECT_GE(a.rho, 0);
}

TEST(PointsJacobian, MatchesFiniteDifferences) {
  // x_dot = (1 + x^2) omega for a point under a pure yaw (the J_wP of (7.4), per point).
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(-1, 0.2, 3), Eigen::Vector3d(0.5, -0.4, 2), Eigen::Vector3d(2, 1, 4)}) {
    const double h = 1e-6;
    const double numeric = (Project(X, h).x() - Project(X, -h).x()) / (2 * h);
    const double x = Project(X, 0).x();
    EXPECT_NEAR(1 + x * x, numeric, 1e-6);
  }
}

// Lines of a scene seen from the key pose and from a pose yawed by `yaw`.
std::vector<std::pair<PolarLine, PolarLine>> RotatedLines(double yaw) {
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> scene = {
      {{-1.0, -0.5, 3.0}, {-1.2, 0.8, 3.5}}, {{0.7, -0.6, 2.5}, {1.4, 0.9, 4.0}}, {{0.2, -1.0, 5.0}, {0.25, 1.0, 5.0}}};
  std::vector<std::pair<PolarLine, PolarLine>> out;
  for (const auto& [A, B] : scene) {
    out.emplace_back(PolarLine::FromPoints(Project(A, yaw), Project(B, yaw)), PolarLine::FromPoints(Project(A, 0), Project(B, 0)));
  }
  return out;
}

TEST(LinesLaw, TurnsBackTowardsTheKeyImage) {
  const LawWeights w;
  // The robot is yawed 0.05 rad left of the key image's heading: it must turn right (omega < 0)
  // by about that much in one unit of time (lambda = 1).
  auto left = LinesLaw(RotatedLines(0.05), RotatedLines(0.05), w);
  ASSERT_TRUE(left);
  EXPECT_LT(left->omega, 0);
  EXPECT_NEAR(left->omega, -0.05, 0.01);
  auto right = LinesLaw(RotatedLines(-0.05), {}, w);
  ASSERT_TRUE(right);
  EXPECT_NEAR(right->omega, 0.05, 0.01);
  EXPECT_FALSE(LinesLaw({}, {}, w));
}

TEST(LinesLaw, FeedForwardWeights) {
  LawWeights w;  // h1 = 0.7, h2 = 0.3
  w.lines_form = FeatureLawForm::kCentroid;
  auto to_n = RotatedLines(0.02), to_nn = RotatedLines(0.10);
  auto both = LinesLaw(to_n, to_nn, w);
  auto n_only = LinesLaw(to_n, {}, w);
  auto nn_only = LinesLaw({}, to_nn, w);
  ASSERT_TRUE(both && n_only && nn_only);
  EXPECT_NEAR(both->error, 0.7 * n_only->error + 0.3 * nn_only->error, 1e-12);
}

// A scene of a corner facing a plain wall: two vertical lines (a door frame) and several long
// near-horizontal lines far from the image centre (skirting, ceiling tiles), whose Jacobians are
// negative (-rho^2).
std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> CornerScene() {
  return {{{-0.4, -1.0, 3.0}, {-0.4, 1.0, 3.0}},  {{0.5, -1.0, 3.2}, {0.5, 1.0, 3.2}},
          {{-2.0, 1.2, 3.0}, {2.0, 1.25, 3.0}},   {{-2.0, -1.3, 3.0}, {2.0, -1.28, 3.0}},
          {{-2.0, 1.0, 2.0}, {2.0, 1.05, 2.2}},   {{-2.0, -1.1, 2.2}, {2.0, -1.12, 2.0}},
          {{-1.5, 0.9, 1.6}, {1.5, 0.92, 1.7}}};
}

std::vector<std::pair<PolarLine, PolarLine>> Seen(const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& scene,
                                                  double yaw) {
  std::vector<std::pair<PolarLine, PolarLine>> out;
  for (const auto& [A, B] : scene) {
    out.emplace_back(PolarLine::FromPoints(Project(A, yaw), Project(B, yaw)), PolarLine::FromPoints(Project(A, 0), Project(B, 0)));
  }
  return out;
}

TEST(LinesLaw, RobustFormIsTheCentroidLawForLinesOfEqualJacobian) {
  // Vertical lines through the image centre row: J = 1 + 0 for each (rho^2 cos 0 with rho = X).
  // Centroid: -mean(e) / mean(J); robust: the least-squares delta with J_i equal, the same.
  std::vector<std::pair<PolarLine, PolarLine>> m;
  for (double x : {-0.3, -0.1, 0.2, 0.35}) m.push_back({PolarLine{std::abs(x + 0.02), x + 0.02 >= 0 ? 0.0 : M_PI}, PolarLine{std::abs(x), x >= 0 ? 0.0 : M_PI}});
  LawWeights c;
  c.lines_form = FeatureLawForm::kCentroid;
  const LawWeights r;  // kRobust
  auto a = LinesLaw(m, {}, c), b = LinesLaw(m, {}, r);
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(a->omega, b->omega, 0.002);
  EXPECT_EQ(b->count, 4);
}

TEST(LinesLaw, RobustFormHoldsWithWrongMatchesInACorner) {
  // The corner scene with a pixel of detection noise on each line of I_a, and one of its seven
  // matches wrong (the right door post paired with a vertical line 0.4 to its left, a poster's
  // edge): the robust fit turns back by the yaw; the centroid law, whose mean Jacobian the
  // horizontal lines make small (about 0.13), is far off. (Wrong pairings within the set, such as
  // the two door posts swapped, leave the centroid unchanged.)
  const auto scene = CornerScene();
  auto m = Seen(scene, 0.04);
  const double noise[] = {0.002, -0.001, 0.002, 0.0015, -0.002, 0.002, 0.001};
  for (size_t i = 0; i < m.size(); ++i) {
    m[i].first.rho += noise[i];
    m[i].first.theta += 1.5 * noise[i];
  }
  m[1].second = PolarLine::FromPoints({-0.25, -0.5}, {-0.25, 0.5});
  LawWeights c;
  c.lines_form = FeatureLawForm::kCentroid;
  auto centroid = LinesLaw(m, {}, c);
  auto robust = LinesLaw(m, {}, LawWeights{});
  ASSERT_TRUE(centroid && robust);
  EXPECT_NEAR(robust->omega, -0.04, 0.006);
  EXPECT_EQ(robust->count, 6);
  EXPECT_GT(std::abs(centroid->omega + 0.04), 0.1) << "centroid omega " << centroid->omega;
}

TEST(LinesLaw, RobustFormRejectsAWrongMatch) {
  // RotatedLines' scene plus a fourth vertical line matched to the wrong line of the key image
  // (0.3 away): the centroid moves by 0.3 / 4; the robust fit drops the wrong match.
  auto m = RotatedLines(-0.03);
  m.push_back({PolarLine::FromPoints({0.1, -0.5}, {0.1, 0.5}), PolarLine::FromPoints({-0.2, -0.5}, {-0.2, 0.5})});
  m.push_back(RotatedLines(-0.03)[0]);  // a second view of a good line keeps the majority clear
  LawWeights c;
  c.lines_form = FeatureLawForm::kCentroid;
  auto robust = LinesLaw(m, {}, LawWeights{});
  auto centroid = LinesLaw(m, {}, c);
  ASSERT_TRUE(robust && centroid);
  EXPECT_NEAR(robust->omega, 0.03, 0.005);
  EXPECT_EQ(robust->count, 4);
  EXPECT_GT(std::abs(centroid->omega - 0.03), 0.03);
}

TEST(LinesLaw, NnLineCapBoundsAFewI_NNLines) {
  // Twelve lines to I_N (the view turned 0.019-0.022 rad from it) and three to I_NN (0.025): each
  // side's weight is shared among its lines, so each I_NN line weighs 0.1 against an I_N line's
  // 0.058 and pulls the fit towards I_NN's turn. With nn_line_cap 1 each weighs as an I_N line:
  // the law is that of the fifteen lines pooled on one side.
  std::vector<std::pair<PolarLine, PolarLine>> to_n;
  for (double yaw : {0.019, 0.02, 0.021, 0.022}) {
    for (const auto& m : RotatedLines(yaw)) to_n.push_back(m);
  }
  const auto to_nn = RotatedLines(0.025);
  std::vector<std::pair<PolarLine, PolarLine>> pooled = to_n;
  pooled.insert(pooled.end(), to_nn.begin(), to_nn.end());
  LawWeights capped;
  capped.nn_line_cap = 1;
  const auto shared = LinesLaw(to_n, to_nn, LawWeights{}), bounded = LinesLaw(to_n, to_nn, capped);
  const auto one_side = LinesLaw(pooled, {}, LawWeights{}), n_only = LinesLaw(to_n, {}, LawWeights{});
  ASSERT_TRUE(shared && bounded && one_side && n_only);
  EXPECT_NEAR(bounded->omega, one_side->omega, 1e-12);
  EXPECT_NEAR(bounded->jacobian, one_side->jacobian, 1e-12);
  // Between I_N's own and the shared weights' (turning back: omega < 0).
  EXPECT_LT(bounded->omega, n_only->omega);
  EXPECT_GT(bounded->omega, shared->omega + 1e-4);
  // Where I_NN has more lines than I_N its lines weigh less already: the cap changes nothing.
  const auto few = RotatedLines(0.02);
  std::vector<std::pair<PolarLine, PolarLine>> many;
  for (double yaw : {0.024, 0.025, 0.026}) {
    for (const auto& m : RotatedLines(yaw)) many.push_back(m);
  }
  EXPECT_DOUBLE_EQ(LinesLaw(few, many, capped)->omega, LinesLaw(few, many, LawWeights{})->omega);
  // A negative or NaN cap is refused.
  EXPECT_FALSE(LawWeights{.nn_line_cap = -1}.Validate().ok());
  EXPECT_FALSE(LawWeights{.nn_line_cap = std::nan("")}.Validate().ok());
  EXPECT_TRUE(capped.Validate().ok());
}

TEST(PointsLaw, SignAndMagnitude) {
  const LawWeights w;
  std::vector<PointFeaturePair> p;
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(-1, 0.2, 3), Eigen::Vector3d(0.5, -0.4, 2), Eigen::Vector3d(0.1, 0.3, 4)}) {
    p.push_back({Project(X, 0).x(), Project(X, 0.04).x()});
  }
  auto t = PointsLaw(p, p, w);
  ASSERT_TRUE(t);
  EXPECT_NEAR(t->omega, -0.04, 0.004);
}

TEST(PointsLaw, RobustFormRejectsCornersStuckAtNoMotion) {
  // Eight corners seen from a view turned by 0.04 and three that KLT left where they were in the
  // key image (no motion): the centroid reads 3/11 less of the rotation; the robust form
  // (LawWeights::points_form) drops the stuck ones.
  std::vector<PointFeaturePair> p;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d X(-1.2 + 0.3 * i, 0.1 * (i % 3) - 0.1, 2.0 + 0.25 * i);
    p.push_back({Project(X, 0).x(), Project(X, 0.04).x()});
  }
  for (double x : {-0.3, 0.05, 0.4}) p.push_back({x, x});
  LawWeights robust;
  robust.points_form = FeatureLawForm::kRobust;
  const auto r = PointsLaw(p, {}, robust), c = PointsLaw(p, {}, LawWeights{});
  ASSERT_TRUE(r && c);
  EXPECT_NEAR(r->omega, -0.04, 0.003);
  EXPECT_EQ(r->count, 8);
  EXPECT_GT(std::abs(c->omega + 0.04), 0.008);
  // Without the stuck ones both forms agree.
  p.resize(8);
  const auto r8 = PointsLaw(p, {}, robust), c8 = PointsLaw(p, {}, LawWeights{});
  ASSERT_TRUE(r8 && c8);
  EXPECT_NEAR(r8->omega, c8->omega, 0.002);
}

TEST(CombinedLaws, WeightedAndLeastSquares) {
  LawTerm l{-0.2, 0.1, 2.0, 30}, p{-0.1, 0.1, 1.0, 10};
  auto wa = WeightedLaw(l, p);
  ASSERT_TRUE(wa);
  EXPECT_NEAR(wa->omega, (30 * -0.2 + 10 * -0.1) / 40.0, 1e-12);  // (7.7)
  LawWeights jacobian;
  jacobian.least_squares = LeastSquaresWeights::kJacobian;
  auto ls = LeastSquaresLaw(l, p, jacobian);
  ASSERT_TRUE(ls);
  EXPECT_NEAR(ls->omega, -(2.0 * 0.1 + 1.0 * 0.1) / (4.0 + 1.0), 1e-12);  // (7.10)
  // Terms without a measured scale fall back to (7.10) under the default weights.
  EXPECT_NEAR(LeastSquaresLaw(l, p, LawWeights{})->omega, ls->omega, 1e-12);
  // Either family alone.
  EXPECT_NEAR(WeightedLaw(l, std::nullopt)->omega, -0.2, 1e-12);
  EXPECT_NEAR(LeastSquaresLaw(std::nullopt, p, LawWeights{})->omega, -0.1, 1e-12);
  EXPECT_FALSE(WeightedLaw(std::nullopt, std::nullopt));
}

// LeastSquaresWeights::kPrecision: each family's omega weighed by n J^2 / scale^2. Lines whose
// Jacobian is small but which agree to the pixel outweigh corners that scatter, which (7.10)'s
// J^2 weights do not let them; a family whose features scatter more weighs less.
TEST(CombinedLaws, LeastSquaresByPrecision) {
  LawTerm lines{-0.2, 0.06, 0.3, 20, 0.003}, points{-0.05, 0.05, 1.0, 10, 0.03};
  const double info_l = 20 * 0.09 / (0.003 * 0.003), info_p = 10 * 1.0 / (0.03 * 0.03);
  auto t = LeastSquaresLaw(lines, points, LawWeights{});
  ASSERT_TRUE(t);
  EXPECT_NEAR(t->omega, (info_l * -0.2 + info_p * -0.05) / (info_l + info_p), 1e-12);
  EXPECT_LT(t->omega, -0.18);  // mostly the lines'
  EXPECT_EQ(t->count, 30);
  EXPECT_NEAR(-LawWeights{}.lambda * t->error / t->jacobian, t->omega, 1e-12);
  LawWeights jacobian;
  jacobian.least_squares = LeastSquaresWeights::kJacobian;
  EXPECT_GT(LeastSquaresLaw(lines, points, jacobian)->omega, -0.07);  // (7.10): mostly the points'
  // Lines that scatter ten times more: now the points weigh more.
  lines.scale = 0.03;
  EXPECT_GT(LeastSquaresLaw(lines, points, LawWeights{})->omega, -0.1);
  // Either family alone is its own omega.
  EXPECT_NEAR(LeastSquaresLaw(std::nullopt, points, LawWeights{})->omega, -0.05, 1e-12);
  EXPECT_NEAR(LeastSquaresLaw(lines, std::nullopt, LawWeights{})->omega, -0.2, 1e-12);
}

// The laws report their residual scale: 1.4826 times the median |e_i + J_i delta|, floored.
TEST(CombinedLaws, FamiliesReportTheirResidualScale) {
  const LawWeights w;
  // Corners at x = 0 (J = 1) with errors 0, 0.02, ..., 0.08: the centroid's delta is -0.04 and
  // the residuals' median magnitude 0.02.
  std::vector<PointFeaturePair> pn;
  for (int i = 0; i < 5; ++i) pn.push_back({-0.02 * i, 0.0});
  auto p = PointsLaw(pn, {}, w);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->omega, -0.04, 1e-12);
  EXPECT_NEAR(p->scale, 1.4826 * 0.02, 1e-9);
  // Corners that agree: the floor.
  std::vector<PointFeaturePair> same(5, PointFeaturePair{0.1, 0.13});
  EXPECT_DOUBLE_EQ(PointsLaw(same, {}, w)->scale, w.robust_scale_floor);
  // Vertical lines (J = 1 + rho^2 cos 0 at theta = 0) shifted alike, one of them by much more: the
  // robust form rejects it, and the scale stays at the floor.
  std::vector<std::pair<PolarLine, PolarLine>> to_n;
  for (int i = 0; i < 6; ++i) {
    const double x = -0.3 + 0.1 * i;
    const double shift = i == 5 ? 0.2 : 0.01;
    to_n.push_back({PolarLine{std::abs(x + shift), x + shift >= 0 ? 0.0 : M_PI}, PolarLine{std::abs(x), x >= 0 ? 0.0 : M_PI}});
  }
  auto l = LinesLaw(to_n, {}, w);
  ASSERT_TRUE(l);
  EXPECT_DOUBLE_EQ(l->scale, w.robust_scale_floor);
  EXPECT_EQ(l->count, 5);
  LawWeights centroid = w;
  centroid.lines_form = FeatureLawForm::kCentroid;
  // The centroid form keeps the wrong line: its fit leaves residuals of the order of its error / n.
  EXPECT_GT(LinesLaw(to_n, {}, centroid)->scale, 0.01);
}

TEST(MiLaw, NewtonStepPerKeyImage) {
  const LawWeights w;
  // MI concave in omega with its maximum at omega* = -g / h: the law moves there.
  auto t = MiLaw(MiTerm{0.2, -4.0}, MiTerm{0.4, -4.0}, w);
  ASSERT_TRUE(t);
  EXPECT_NEAR(t->omega, -(0.7 * (0.2 / -4.0) + 0.3 * (0.4 / -4.0)), 1e-12);
  EXPECT_GT(t->omega, 0);
  // Not concave: still moves up the gradient.
  auto g = MiLaw(MiTerm{0.2, 1.0}, std::nullopt, w);
  ASSERT_TRUE(g);
  EXPECT_GT(g->omega, 0);
}

TEST(VelocityShaper, TurnSpeedLimitsAndRate) {
  VelocityOptions o;
  o.filter_tau = 0;
  VelocityShaper s(o);
  auto [v0, w0] = s.Shape(0.01, 0);
  EXPECT_DOUBLE_EQ(v0, o.v_cruise);
  EXPECT_DOUBLE_EQ(w0, 0.01);
  auto [v1, w1] = s.Shape(5.0, 0.1);  // clamped to max_omega, then rate-limited
  EXPECT_NEAR(w1, 0.01 + o.max_omega_rate * 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(v1, o.v_turn);
  for (int i = 0; i < 20; ++i) s.Shape(5.0, 0.1);
  EXPECT_NEAR(s.Shape(5.0, 0.1).second, o.max_omega, 1e-12);
  VelocityOptions f = o;
  f.filter_tau = 0.5;
  VelocityShaper lp(f);
  lp.Shape(0, 0);
  EXPECT_NEAR(lp.Shape(0.1, 0.1).second, 0.1 * 0.1 / 0.6, 1e-12);
  EXPECT_FALSE(VelocityOptions{.max_omega = 0}.Validate().ok());
}

}  // namespace
}  // namespace vmap
