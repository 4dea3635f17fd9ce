#include "libmap/navigation/lines_measurer.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "libmap/navigation/corner_tracker.h"

namespace vmap {

std::optional<double> LinesEdgeFraction(const std::vector<JoinedLine>& three, const DetectedLines& kn,
                                        const DetectedLines& kp, const DetectedLines& a, const NavCamera& camera) {
  constexpr double kMaxTilt = 0.17;  // |sin| of a line's angle to the image's vertical
  struct Vertical {
    double n, p, a;  // bearing (rad) of the line at the principal row in I_N, I_P, I_a
  };
  auto bearing = [&](const LineSegment2& seg) -> std::optional<double> {
    const PolarLine l = camera.Polar(seg);
    const double cs = std::cos(l.theta);
    if (std::abs(std::sin(l.theta)) > kMaxTilt || std::abs(cs) < 1e-6) return std::nullopt;
    return std::atan(l.rho / cs);
  };
  std::vector<Vertical> v;
  for (const auto& j : three) {
    const auto xn = bearing(kn.segments[size_t(j.key)]);
    const auto xp = bearing(kp.segments[size_t(j.other)]);
    const auto xa = bearing(a.segments[size_t(j.a)]);
    if (xn && xp && xa) v.push_back({*xn, *xp, *xa});
  }
  std::vector<double> f;
  for (size_t i = 0; i < v.size(); ++i) {
    for (size_t k = i + 1; k < v.size(); ++k) AddPairFraction(v[i].p - v[k].p, v[i].n - v[k].n, v[i].a - v[k].a, f);
  }
  return AgreedFraction(f);
}

namespace {

class LinesMeasurer final : public ViewMeasurer {
 public:
  LinesMeasurer(const NavRoute& route, const NavigatorOptions& o)
      : route_(route),
        o_(o),
        camera_(route.camera),
        profile_(o.tuning.Profile(route.family, o.settings.law)),
        lines_weights_(LawWeightsFor(o, profile_, true)),
        points_weights_(LawWeightsFor(o, profile_, false)),
        corners_(route, camera_, o.tuning, profile_) {}

  ViewMeasure Measure(const NavFrame& c, int prev) override;
  void Keep(int prev) override { corners_.Keep(prev); }

 private:
  int n_keys() const { return int(route_.keys.size()); }

  const NavRoute& route_;
  const NavigatorOptions& o_;
  NavCamera camera_;
  const NavProfile& profile_;
  LawWeights lines_weights_, points_weights_;
  CornerTracker corners_;
};

ViewMeasure LinesMeasurer::Measure(const NavFrame& c, int prev) {
  ViewMeasure m;
  const int p = prev, nx = prev + 1, nn = prev + 2;
  const bool has_nn = nn < n_keys();
  const NavKey& kp = route_.keys[size_t(p)];
  const NavKey& kn = route_.keys[size_t(nx)];
  const std::vector<LineMatch> n_a = MatchLines(kn.lines, c.lines);
  const std::vector<LineMatch> p_a = MatchLines(kp.lines, c.lines);
  m.two_n = int(n_a.size());
  m.two_p = int(p_a.size());
  // n(I_P, I_a, I_N): lines of I_N matched in I_P (precomputed) and in I_a.
  const std::vector<JoinedLine> three_p =
      VerifyThreeView(JoinLineMatches(route_.edges[size_t(p)].lines_backward, n_a), kn.lines, kp.lines, c.lines);
  m.three_prev = int(three_p.size());
  m.edge_fraction = LinesEdgeFraction(three_p, kn.lines, kp.lines, c.lines, camera_);
  m.place_by_lines = m.edge_fraction.has_value();
  std::vector<std::pair<PolarLine, PolarLine>> to_n, to_nn;
  if (has_nn) {
    const NavKey& knn = route_.keys[size_t(nn)];
    const std::vector<LineMatch> nn_a = MatchLines(knn.lines, c.lines);
    m.two_nn = int(nn_a.size());
    const std::vector<JoinedLine> three =
        VerifyThreeView(JoinLineMatches(route_.edges[size_t(nx)].lines_forward, n_a), kn.lines, knn.lines, c.lines);
    m.three_next = int(three.size());
    // A vmap rule: the three-view set only where at least law_min_three_view lines survive it
    // (with key images far apart it can be 3-5 lines while 20-30 match each key image).
    if (three.size() >= size_t(std::max(3, o_.tuning.law.min_three_view))) {
      // (6.13) on the lines seen in I_a, I_N and I_NN.
      for (const auto& j : three) {
        const PolarLine a = camera_.Polar(c.lines.segments[size_t(j.a)]);
        to_n.emplace_back(a, camera_.Polar(kn.lines.segments[size_t(j.key)]));
        to_nn.emplace_back(a, camera_.Polar(knn.lines.segments[size_t(j.other)]));
      }
    } else {
      for (const auto& x : nn_a) {
        to_nn.emplace_back(camera_.Polar(c.lines.segments[size_t(x.b)]), camera_.Polar(knn.lines.segments[size_t(x.a)]));
      }
    }
  }
  if (to_n.empty()) {
    for (const auto& x : n_a) to_n.emplace_back(camera_.Polar(c.lines.segments[size_t(x.b)]), camera_.Polar(kn.lines.segments[size_t(x.a)]));
  }
  std::optional<LawTerm> lines_law = LinesLaw(to_n, to_nn, lines_weights_);
  m.law_lines = lines_law ? lines_law->count : 0;
  if (lines_law) m.omega_lines = lines_law->omega;
  if (route_.family == KeyFamily::kLines) {
    m.law = lines_law;
    return m;
  }
  // Points (7.2.2): corners of I_P, I_N, I_NN tracked into I_a. They enter the two-view switching
  // criterion and the law; the three-view criterion counts lines only (a vmap deviation from
  // 7.2.2.1): its point part needs corners tracked between key images, which KLT loses over the
  // key spacing, and the few survivors made the two sides of the criterion equal up to noise.
  const TrackedCorners tn = corners_.Track(c, nx, true);
  m.two_n += tn.count;
  m.pose_known = tn.pose_known;
  // The pose's sign is unreliable when the tracked corners lie mostly on one far plane (the wall
  // ahead): the view must also have expanded past I_N's.
  m.passed_n = tn.ahead && tn.expansion > 1.0;
  if (o_.tuning.place.corner_place && !m.edge_fraction) m.edge_fraction = corners_.EdgeFraction(c, p, tn);
  std::vector<PointFeaturePair> pn, pnn;
  for (size_t i = 0; i < tn.inlier.size(); ++i) {
    if (tn.inlier[i]) pn.push_back({camera_.NormalizeX(kn.corners[i]), camera_.NormalizeX(tn.where[i])});
  }
  if (has_nn) {
    const NavKey& knn = route_.keys[size_t(nn)];
    const TrackedCorners tnn = corners_.Track(c, nn, false);
    m.two_nn += tnn.count;
    for (size_t i = 0; i < tnn.inlier.size(); ++i) {
      if (tnn.inlier[i]) pnn.push_back({camera_.NormalizeX(knn.corners[i]), camera_.NormalizeX(tnn.where[i])});
    }
  }
  // n(I_P, I_a) enters only the two-view rule, and only once n(I_a, I_NN) > n(I_a, I_N) (and the
  // pose has not already decided): I_P's corners are tracked then only. Between such frames its
  // KLT predictions are older, which the pyramid absorbs.
  if (m.two_nn > m.two_n && !(m.pose_known && m.passed_n)) m.two_p += corners_.Track(c, p, false).count;
  std::optional<LawTerm> points_law = PointsLaw(pn, pnn, points_weights_);
  m.law_points = points_law ? points_law->count : 0;
  if (points_law) m.omega_points = points_law->omega;
  m.law = o_.settings.law == CombineLaw::kWeighted ? WeightedLaw(lines_law, points_law)
                                                   : LeastSquaresLaw(lines_law, points_law, points_weights_);
  return m;
}

}  // namespace

std::unique_ptr<ViewMeasurer> MakeLinesMeasurer(const NavRoute& route, const NavigatorOptions& options) {
  return std::make_unique<LinesMeasurer>(route, options);
}

}  // namespace vmap
