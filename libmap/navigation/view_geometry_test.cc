// The view measurers' shared geometry on exact pinhole and zoom models: the place along an edge
// from pairs of features and from MI's zoom, the pattern's expansion, three-view line joins.
#include "libmap/navigation/view_geometry.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "libmap/navigation/lines_measurer.h"
#include "libmap/navigation/nav_frame.h"
#include "libmap/navigation/nav_units_test_util.h"

namespace vmap {
namespace {

// Two features on a wall facing the camera, at lateral X1 and X2 and depth z_p from I_P; I_N is
// `edge` m closer, the camera x m past I_P. Normalized abscissae X / Z: their difference is
// (X2 - X1) / Z in each view.
struct WallPair {
  double x1 = -0.3, x2 = 0.5, z_p = 4.0, edge = 1.5;
  double D(double z) const { return (x2 - x1) / z; }
  double dp() const { return D(z_p); }
  double dn() const { return D(z_p - edge); }
  double da(double x) const { return D(z_p - x); }
};

TEST(AddPairFractionTest, ExactPinholeGeometryGivesTheCameraFraction) {
  const WallPair w;
  for (double x : {0.0, 0.3, 0.6, 0.75, 1.2, 1.5, 2.0}) {
    std::vector<double> f;
    AddPairFraction(w.dp(), w.dn(), w.da(x), f);
    ASSERT_EQ(f.size(), 1u) << x;
    EXPECT_NEAR(f[0], x / w.edge, 1e-12) << x;  // 2.0 m: past I_N, fraction 4/3
  }
  // The pair taken the other way round (negative differences in all three views): the same.
  std::vector<double> f;
  AddPairFraction(-w.dp(), -w.dn(), -w.da(0.6), f);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_NEAR(f[0], 0.4, 1e-12);
  // A rotation of the camera shifts both abscissae alike (small angles): the differences and
  // the fraction stay.
  f.clear();
  AddPairFraction(w.dp(), w.dn(), (w.x2 / 3.4 + 0.05) - (w.x1 / 3.4 + 0.05), f);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_NEAR(f[0], 0.4, 1e-12);
  // Appends: the vector collects every pair's place.
  AddPairFraction(w.dp(), w.dn(), w.da(0.3), f);
  EXPECT_EQ(f.size(), 2u);
}

TEST(AddPairFractionTest, RejectsOrderFlips) {
  const WallPair w;
  std::vector<double> f;
  AddPairFraction(w.dp(), -w.dn(), w.da(0.6), f);  // I_N has the pair the other way round
  AddPairFraction(w.dp(), w.dn(), -w.da(0.6), f);  // the view has
  AddPairFraction(-w.dp(), w.dn(), w.da(0.6), f);  // I_P has
  AddPairFraction(0.0, w.dn(), w.da(0.6), f);      // a pair at one bearing in I_P
  EXPECT_TRUE(f.empty());
}

TEST(AddPairFractionTest, RejectsPairsTooCloseInAnyView) {
  std::vector<double> f;
  // 0.019 rad apart (under kPairMinDistance) in I_P, I_N or the view.
  AddPairFraction(0.019, 0.04, 0.03, f);
  AddPairFraction(0.03, 0.019, 0.025, f);
  AddPairFraction(0.03, 0.04, 0.019, f);
  EXPECT_TRUE(f.empty());
  AddPairFraction(0.021, 0.04, 0.03, f);  // just apart enough: kept
  EXPECT_EQ(f.size(), 1u);
}

TEST(AddPairFractionTest, RejectsPairsThatHardlyExpand) {
  std::vector<double> f;
  // d_N / d_P - 1 = 0.015 (under kPairMinExpansion): far features, the edge too short for them.
  AddPairFraction(0.1, 0.1015, 0.1007, f);
  AddPairFraction(0.1, 0.0985, 0.099, f);
  EXPECT_TRUE(f.empty());
  AddPairFraction(0.1, 0.103, 0.101, f);  // 3 %: kept
  ASSERT_EQ(f.size(), 1u);
  // A pair that shrinks by more than the minimum (features behind, or a reversed edge) is kept.
  AddPairFraction(0.1, 0.09, 0.095, f);
  EXPECT_EQ(f.size(), 2u);
}

TEST(AgreedFractionTest, NeedsEightPairs) {
  std::vector<double> seven(7, 0.4);
  EXPECT_FALSE(AgreedFraction(seven).has_value());
  std::vector<double> eight(8, 0.4);
  ASSERT_TRUE(AgreedFraction(eight).has_value());
  std::vector<double> again(8, 0.4);
  EXPECT_DOUBLE_EQ(*AgreedFraction(again), 0.4);
}

TEST(AgreedFractionTest, MedianDespiteAFewOutliers) {
  std::vector<double> f = {0.49, 0.5, 0.51, 0.5, 0.52, 0.48, 0.5, 0.5, 3.0, -2.0, 0.0};
  const auto r = AgreedFraction(f);
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(*r, 0.5, 1e-12);
}

TEST(AgreedFractionTest, RejectsDisagreement) {
  // Median 0.5 and every other place 0.19 from it: MAD 0.19, agreed.
  std::vector<double> agree = {0.31, 0.69, 0.31, 0.69, 0.5, 0.31, 0.69, 0.31, 0.69};
  const auto a = AgreedFraction(agree);
  ASSERT_TRUE(a.has_value());
  EXPECT_NEAR(*a, 0.5, 1e-12);
  // 0.21 from it: MAD over 0.2, none.
  std::vector<double> spread = {0.29, 0.71, 0.29, 0.71, 0.5, 0.29, 0.71, 0.29, 0.71};
  EXPECT_FALSE(AgreedFraction(spread).has_value());
  // Two clusters (an edge of a turn: the near wall's pairs and the far one's).
  std::vector<double> two = {0, 0, 0, 0, 1, 1, 1, 1};
  EXPECT_FALSE(AgreedFraction(two).has_value());
}

std::vector<cv::Point2f> Grid() {
  std::vector<cv::Point2f> p;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 5; ++j) p.emplace_back(100.f + 80.f * float(i), 60.f + 70.f * float(j));
  }
  return p;
}

std::vector<cv::Point2f> Transformed(const std::vector<cv::Point2f>& p, double scale, double angle, cv::Point2f shift) {
  const cv::Point2f c(320, 240);
  std::vector<cv::Point2f> out;
  const double cs = std::cos(angle), sn = std::sin(angle);
  for (const auto& q : p) {
    const cv::Point2f d = q - c;
    out.emplace_back(c.x + shift.x + float(scale * (cs * d.x - sn * d.y)), c.y + shift.y + float(scale * (sn * d.x + cs * d.y)));
  }
  return out;
}

TEST(PatternExpansionTest, ScaledPointSet) {
  const auto a = Grid();
  const std::vector<uint8_t> all(a.size(), 1);
  EXPECT_NEAR(PatternExpansion(a, Transformed(a, 1.25, 0.0, {15, -8}), all), 1.25, 1e-4);
  EXPECT_NEAR(PatternExpansion(a, Transformed(a, 0.8, 0.0, {0, 0}), all), 0.8, 1e-4);
  // An image rotation does not change it, a shift neither.
  EXPECT_NEAR(PatternExpansion(a, Transformed(a, 1.1, 0.2, {-30, 12}), all), 1.1, 1e-4);
  EXPECT_NEAR(PatternExpansion(a, Transformed(a, 1.0, 0.0, {40, 0}), all), 1.0, 1e-5);
}

TEST(PatternExpansionTest, OnlyTheInliers) {
  const auto a = Grid();
  auto b = Transformed(a, 1.2, 0.0, {0, 0});
  std::vector<uint8_t> mask(a.size(), 1);
  // A third of the points moved at random and masked out: the inliers' scale.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 640);
  for (size_t i = 0; i < a.size(); i += 3) {
    b[i] = {u(rng), u(rng) * 0.75f};
    mask[i] = 0;
  }
  EXPECT_NEAR(PatternExpansion(a, b, mask), 1.2, 1e-4);
}

TEST(PatternExpansionTest, FourInliersAreEnough) {
  // Four corners of a square: steps 1 and 2 give the 8 pairs (sides and diagonals).
  const std::vector<cv::Point2f> a = {{100, 100}, {300, 100}, {300, 300}, {100, 300}, {5, 5}};
  const auto b = Transformed(a, 1.3, 0.0, {0, 0});
  EXPECT_NEAR(PatternExpansion(a, b, {1, 1, 1, 1, 0}), 1.3, 1e-4);
}

TEST(PatternExpansionTest, ZeroWithTooFewInliersOrPairs) {
  const auto a = Grid();
  const auto b = Transformed(a, 1.2, 0.0, {0, 0});
  std::vector<uint8_t> three(a.size(), 0);
  three[0] = three[7] = three[20] = 1;
  EXPECT_EQ(PatternExpansion(a, b, three), 0.0);
  // Every point within 10 px of the others: no pair is 20 px long, no ratio.
  std::vector<cv::Point2f> tight;
  for (int i = 0; i < 12; ++i) tight.emplace_back(300.f + float(i % 4) * 2.f, 200.f + float(i / 4) * 2.f);
  EXPECT_EQ(PatternExpansion(tight, Transformed(tight, 1.2, 0, {0, 0}), std::vector<uint8_t>(tight.size(), 1)), 0.0);
  // Two close pairs far apart: 6 ratios of 20 px or more, under the 8 needed.
  const std::vector<cv::Point2f> pairs = {{100, 100}, {110, 100}, {300, 300}, {310, 300}};
  EXPECT_EQ(PatternExpansion(pairs, Transformed(pairs, 1.2, 0, {0, 0}), std::vector<uint8_t>(4, 1)), 0.0);
}

// Facing a plane at depth Z_N from I_N, I_P `edge` m further back, the camera x m past I_P: the
// zoom of the view towards a key image is its depth over the view's.
struct ZoomModel {
  double z_n = 3.0, edge = 1.2;
  double z_a(double x) const { return z_n + edge - x; }
  double z_an(double x) const { return z_a(x) / z_n; }
  double z_ap(double x) const { return z_a(x) / (z_n + edge); }
  double z_pn() const { return (z_n + edge) / z_n; }
};

TEST(MiEdgeFractionTest, ExactZooms) {
  const ZoomModel z;
  for (double x : {0.0, 0.3, 0.6, 1.2, 1.5}) {
    EXPECT_NEAR(MiEdgeFraction(z.z_an(x), z.z_pn()), x / z.edge, 1e-12) << x;
    const auto both = MiEdgeFractionBothKeys(z.z_ap(x), z.z_an(x));
    ASSERT_TRUE(both.has_value()) << x;
    EXPECT_NEAR(*both, x / z.edge, 1e-12) << x;
  }
  // At I_P the zoom towards I_P is 1, at I_N the one towards I_N.
  EXPECT_NEAR(*MiEdgeFractionBothKeys(1.0, z.z_an(0.0)), 0.0, 1e-12);
  EXPECT_NEAR(*MiEdgeFractionBothKeys(z.z_ap(1.2), 1.0), 1.0, 1e-12);
}

TEST(MiEdgeFractionTest, BothKeysNoneWhereTheZoomsHardlyDiffer) {
  EXPECT_FALSE(MiEdgeFractionBothKeys(1.1, 1.1).has_value());
  EXPECT_FALSE(MiEdgeFractionBothKeys(1.1, 1.1 + 1e-8).has_value());
  EXPECT_TRUE(MiEdgeFractionBothKeys(1.1, 1.11).has_value());
}

TEST(JoinLineMatchesTest, JoinsOnTheKeyLine) {
  // Key image lines 2 and 6 are matched in both views.
  const std::vector<LineMatch> to_other = {{0, 5, 10}, {2, 7, 11}, {3, 1, 12}, {6, 2, 13}};
  const std::vector<LineMatch> to_a = {{1, 9, 20}, {2, 4, 21}, {6, 0, 22}, {8, 3, 23}};
  const auto j = JoinLineMatches(to_other, to_a);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0].key, 2);
  EXPECT_EQ(j[0].other, 7);
  EXPECT_EQ(j[0].a, 4);
  EXPECT_EQ(j[1].key, 6);
  EXPECT_EQ(j[1].other, 2);
  EXPECT_EQ(j[1].a, 0);
  EXPECT_TRUE(JoinLineMatches({}, to_a).empty());
  EXPECT_TRUE(JoinLineMatches(to_other, {}).empty());
  EXPECT_TRUE(JoinLineMatches({{1, 1, 0}, {3, 3, 0}}, {{0, 0, 0}, {2, 2, 0}, {4, 4, 0}}).empty());
}

// LinesEdgeFraction on vertical segments of a wall of poles: the place along the edge from
// their bearings (atan of the abscissa at the principal row), near the pinhole's exact value.
TEST(LinesEdgeFractionTest, VerticalLinesOfAWall) {
  const Camera cam = units::TestCamera();
  const NavCamera nc(cam);
  const double z_p = 5.0, edge = 1.0, x = 0.4;
  const std::vector<double> poles = {-1.2, -0.8, -0.5, -0.1, 0.3, 0.6, 1.0, 1.3};
  auto view = [&](double z) {
    DetectedLines d;
    for (double X : poles) {
      const double u = cam.cx + cam.fx * X / z;
      d.segments.push_back({Eigen::Vector2d(u, 100), Eigen::Vector2d(u, 380)});
    }
    return d;
  };
  const DetectedLines kp = view(z_p), kn = view(z_p - edge), a = view(z_p - x);
  std::vector<JoinedLine> three;
  for (int i = 0; i < int(poles.size()); ++i) three.push_back({i, i, i});
  const auto f = LinesEdgeFraction(three, kn, kp, a, nc);
  ASSERT_TRUE(f.has_value());
  EXPECT_NEAR(*f, x / edge, 0.03);
  // Horizontal lines tell nothing.
  DetectedLines hp, hn, ha;
  for (int i = 0; i < 8; ++i) {
    const double v = 100 + 30 * i;
    hp.segments.push_back({Eigen::Vector2d(100, v), Eigen::Vector2d(500, v)});
  }
  hn = hp;
  ha = hp;
  EXPECT_FALSE(LinesEdgeFraction(three, hn, hp, ha, nc).has_value());
}

}  // namespace
}  // namespace vmap
