#include "libmap/navigation/taught_path.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vmap {

std::optional<double> TaughtPath::EdgeTurn(int q) const {
  const NavKey& a = route_.keys[size_t(q)];
  const NavKey& b = route_.keys[size_t(q + 1)];
  if (!a.odometry || !b.odometry) return std::nullopt;
  return std::remainder(b.odometry->theta - a.odometry->theta, 2 * M_PI);
}

std::optional<double> TaughtPath::PathCurvature(int p) const {
  constexpr double kMinCurvatureSpan = 0.02;
  const NavKey& a = route_.keys[size_t(p)];
  if (!a.odometry) return std::nullopt;
  double len = 0;
  for (int q = p; q + 1 < n_keys(); ++q) {
    const NavKey& b = route_.keys[size_t(q + 1)];
    const double e = route_.edges[size_t(q)].length_m;
    if (!b.odometry || !(e >= 0)) return std::nullopt;
    len += e;
    if (len > kMinCurvatureSpan) return std::remainder(b.odometry->theta - a.odometry->theta, 2 * M_PI) / len;
  }
  return std::nullopt;
}

std::optional<double> TaughtPath::HeadingOnEdge(int prev, double place) const {
  if (prev < 0 || prev + 1 >= n_keys()) return std::nullopt;
  const NavKey& kp = route_.keys[size_t(prev)];
  const double len = EdgeLength(prev);
  const auto dn = EdgeTurn(prev);
  if (!dn || !(len > 0)) return std::nullopt;
  return kp.odometry->theta + std::clamp(place / len, 0.0, 1.0) * *dn;
}

std::optional<double> TaughtPath::HeadingAt(int prev, double place) const {
  if (prev < 0 || prev + 1 >= n_keys()) return std::nullopt;
  double pos = std::max(0.0, place);
  for (int q = prev; q + 1 < n_keys(); ++q) {
    const auto dn = EdgeTurn(q);
    const double len = EdgeLength(q);
    if (!dn || len < 0) return std::nullopt;
    if (pos <= len || q + 2 >= n_keys()) {
      return route_.keys[size_t(q)].odometry->theta + (len > 0 ? std::clamp(pos / len, 0.0, 1.0) : 1.0) * *dn;
    }
    pos -= len;
  }
  return std::nullopt;
}

std::optional<double> TaughtPath::LawLead(int prev, double here, const LawWeights& w) const {
  const NavKey& kn = route_.keys[size_t(prev + 1)];
  if (!kn.odometry) return std::nullopt;
  double lead = w.lambda * std::remainder(kn.odometry->theta - here, 2 * M_PI);
  if (prev + 2 < n_keys()) {
    const NavKey& knn = route_.keys[size_t(prev + 2)];
    if (!knn.odometry) return std::nullopt;
    const auto [wn, wnn] = SideWeights(true, true, w.h1, w.h2);
    lead = wn * lead + wnn * w.lambda * std::remainder(knn.odometry->theta - here, 2 * M_PI);
  }
  return lead;
}

std::optional<double> TaughtPath::HeadingChangeAhead(int prev, double place, double d) const {
  double acc = 0, remaining = d, pos = place;
  for (int q = prev; q + 1 < n_keys() && remaining > 0; ++q, pos = 0) {
    const auto dth = EdgeTurn(q);
    if (!dth) return std::nullopt;
    const double len = EdgeLength(q);
    if (!(len > 0)) {
      acc += *dth;
      continue;
    }
    const double at = std::clamp(pos, 0.0, len);
    const double take = std::min(remaining, len - at);
    acc += *dth * take / len;
    remaining -= take;
  }
  return acc;
}

double TaughtPath::RemainingRoute(int prev, double place) const {
  double left = 0;
  for (int q = prev; q + 1 < n_keys(); ++q) {
    const double len = EdgeLength(q);
    if (len < 0) return std::numeric_limits<double>::infinity();
    left += len;
  }
  return left - place;
}

}  // namespace vmap
