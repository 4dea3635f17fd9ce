#include "libmap/navigation/control.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace vmap {

PolarLine PolarLine::FromPoints(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  const Eigen::Vector2d d = q - p;
  Eigen::Vector2d n(-d.y(), d.x());
  const double len = n.norm();
  if (len <= 0) return {};
  n /= len;
  double rho = n.dot(p);
  if (rho < 0) {
    rho = -rho;
    n = -n;
  }
  return {rho, std::atan2(n.y(), n.x())};
}

double PolarLine::X() const { return rho * std::cos(theta); }

double PolarLine::JOmega() const {
  const double c = std::cos(theta);
  return c * c + rho * rho * std::cos(2 * theta);
}

Status LawWeights::Validate() const {
  if (!(lambda > 0) || !std::isfinite(lambda)) return InvalidArgument("control gain lambda must be > 0");
  if (!(h1 >= 0 && h2 >= 0 && h1 + h2 > 0)) return InvalidArgument("control weights h1, h2 must be >= 0, not both 0");
  if (!(epsilon > 0)) return InvalidArgument("control epsilon must be > 0");
  if (!(robust_scale_floor > 0)) return InvalidArgument("robust_scale_floor must be > 0");
  if (!(nn_line_cap >= 0)) return InvalidArgument("nn_line_cap must be >= 0");
  return Status::Ok();
}

namespace {

// J guarded away from zero, keeping its sign (6.13: J_a +- eps).
double Guard(double j, double eps) {
  if (std::abs(j) >= eps) return j;
  return j >= 0 ? eps : -eps;
}

}  // namespace

std::pair<double, double> SideWeights(bool have_n, bool have_nn, double h1, double h2) {
  if (have_n && have_nn) return {h1 / (h1 + h2), h2 / (h1 + h2)};
  if (have_n) return {1.0, 0.0};
  return {0.0, 1.0};
}

namespace {

// One line's equation in the robust lines law: e + J delta = 0, weighted by w (h1 or h2).
struct LineResidual {
  double e = 0, j = 0, w = 1;
  int side = 0;  // 0: to I_N, 1: to I_NN
};

// 1.4826 times the median |e_i + J_i delta| (the MAD's estimate of the residuals' standard
// deviation), floored.
double ResidualScale(const std::vector<LineResidual>& r, double delta, double floor) {
  if (r.empty()) return floor;
  std::vector<double> res;
  res.reserve(r.size());
  for (const auto& x : r) res.push_back(std::abs(x.e + x.j * delta));
  std::nth_element(res.begin(), res.begin() + res.size() / 2, res.end());
  return std::max(1.4826 * res[res.size() / 2], floor);
}

// The weighted median of the values, weights > 0.
double WeightedMedian(std::vector<std::pair<double, double>> vw) {
  std::sort(vw.begin(), vw.end());
  double total = 0;
  for (const auto& [v, w] : vw) total += w;
  double acc = 0;
  for (const auto& [v, w] : vw) {
    acc += w;
    if (acc >= 0.5 * total) return v;
  }
  return vw.back().first;
}

std::optional<LawTerm> RobustLinesLaw(const std::vector<LineResidual>& r, const LawWeights& w) {
  // Start: the weighted median of each line's own rotation -e_i / J_i, weights w_i J_i^2 (the
  // lines that see the rotation best). Lines with |J| below epsilon cannot vote.
  std::vector<std::pair<double, double>> votes;
  for (const auto& x : r) {
    if (std::abs(x.j) >= w.epsilon) votes.emplace_back(-x.e / x.j, x.w * x.j * x.j);
  }
  if (votes.empty()) return std::nullopt;
  double delta = WeightedMedian(std::move(votes));
  std::vector<double> robust(r.size(), 1.0);
  for (int it = 0; it < 8; ++it) {
    const double sigma = ResidualScale(r, delta, w.robust_scale_floor);
    const double c = 4.685 * sigma;  // Tukey's biweight constant (95 % efficiency)
    double num = 0, den = 0;
    for (size_t i = 0; i < r.size(); ++i) {
      const double u = (r[i].e + r[i].j * delta) / c;
      robust[i] = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
      num += robust[i] * r[i].w * r[i].j * r[i].e;
      den += robust[i] * r[i].w * r[i].j * r[i].j;
    }
    if (den < w.epsilon * w.epsilon * 1e-3) break;
    const double next = -num / den;
    const bool done = std::abs(next - delta) < 1e-6;
    delta = next;
    if (done) break;
  }
  double sw = 0, sjj = 0;
  int kept[2] = {0, 0};
  for (size_t i = 0; i < r.size(); ++i) {
    if (robust[i] <= 0) continue;
    sw += robust[i] * r[i].w;
    sjj += robust[i] * r[i].w * r[i].j * r[i].j;
    ++kept[r[i].side];
  }
  if (sw <= 0) return std::nullopt;
  LawTerm t;
  t.jacobian = std::max(std::sqrt(sjj / sw), w.epsilon);
  t.error = -delta * t.jacobian;
  t.omega = w.lambda * delta;  // = -lambda error / jacobian
  t.count = std::max(kept[0], kept[1]);  // lines, as the centroid form counts them
  t.scale = ResidualScale(r, delta, w.robust_scale_floor);
  return t;
}

}  // namespace

std::optional<LawTerm> LinesLaw(const std::vector<std::pair<PolarLine, PolarLine>>& to_n,
                                const std::vector<std::pair<PolarLine, PolarLine>>& to_nn, const LawWeights& w) {
  if (to_n.empty() && to_nn.empty()) return std::nullopt;
  // Each line's equation; each side's lines enter with its weight shared among them, as in the
  // centroid form (the robust fit uses the weights; the centroid form only the residual scale),
  // an I_NN line's bounded by LawWeights::nn_line_cap times an I_N line's.
  const auto [wn, wnn] = SideWeights(!to_n.empty(), !to_nn.empty(), w.h1, w.h2);
  const double wn_line = to_n.empty() ? 0 : wn / double(to_n.size());
  double wnn_line = to_nn.empty() ? 0 : wnn / double(to_nn.size());
  if (w.nn_line_cap > 0 && !to_n.empty()) wnn_line = std::min(wnn_line, w.nn_line_cap * wn_line);
  std::vector<LineResidual> r;
  r.reserve(to_n.size() + to_nn.size());
  for (const auto& [a, k] : to_n) r.push_back({a.X() - k.X(), a.JOmega(), wn_line, 0});
  for (const auto& [a, k] : to_nn) r.push_back({a.X() - k.X(), a.JOmega(), wnn_line, 1});
  if (w.lines_form == FeatureLawForm::kRobust) return RobustLinesLaw(r, w);
  // Centroid abscissae X_a, X_key over each matched set, J_a over the lines of I_a (6.11).
  auto centroid = [](const std::vector<std::pair<PolarLine, PolarLine>>& m, double* xa, double* xk, double* j) {
    *xa = *xk = *j = 0;
    for (const auto& [a, k] : m) {
      *xa += a.X();
      *xk += k.X();
      *j += a.JOmega();
    }
    const double n = double(m.size());
    *xa /= n;
    *xk /= n;
    *j /= n;
  };
  double e = 0, j = 0;
  double xa, xk, jj;
  if (!to_n.empty()) {
    centroid(to_n, &xa, &xk, &jj);
    e += wn * (xa - xk);
    j += wn * jj;
  }
  if (!to_nn.empty()) {
    centroid(to_nn, &xa, &xk, &jj);
    e += wnn * (xa - xk);
    j += wnn * jj;
  }
  LawTerm t;
  t.error = e;
  t.jacobian = Guard(j, w.epsilon);
  t.omega = -w.lambda / t.jacobian * e;  // (6.13)
  t.count = int(std::max(to_n.size(), to_nn.size()));
  t.scale = ResidualScale(r, t.omega / w.lambda, w.robust_scale_floor);
  return t;
}

std::optional<LawTerm> PointsLaw(const std::vector<PointFeaturePair>& to_n, const std::vector<PointFeaturePair>& to_nn,
                                 const LawWeights& w) {
  if (to_n.empty() && to_nn.empty()) return std::nullopt;
  // The points' residuals x_a - x_key and Jacobians J_wP (7.4), weighted as the lines'.
  const auto [wn, wnn] = SideWeights(!to_n.empty(), !to_nn.empty(), w.h1, w.h2);
  std::vector<LineResidual> r;
  r.reserve(to_n.size() + to_nn.size());
  for (const auto& p : to_n) r.push_back({p.x_a - p.x_key, 1 + p.x_a * p.x_a, wn / double(to_n.size()), 0});
  for (const auto& p : to_nn) r.push_back({p.x_a - p.x_key, 1 + p.x_a * p.x_a, wnn / double(to_nn.size()), 1});
  // kRobust: the lines' robust form on them.
  if (w.points_form == FeatureLawForm::kRobust) return RobustLinesLaw(r, w);
  auto centroid = [](const std::vector<PointFeaturePair>& m, double* e, double* j) {
    *e = *j = 0;
    for (const auto& p : m) {
      *e += p.x_a - p.x_key;
      *j += 1 + p.x_a * p.x_a;  // J_wP (7.4)
    }
    *e /= double(m.size());
    *j /= double(m.size());
  };
  double e = 0, j = 0, ee, jj;
  if (!to_n.empty()) {
    centroid(to_n, &ee, &jj);
    e += wn * ee;
    j += wn * jj;
  }
  if (!to_nn.empty()) {
    centroid(to_nn, &ee, &jj);
    e += wnn * ee;
    j += wnn * jj;
  }
  LawTerm t;
  t.error = e;
  t.jacobian = j;  // >= 1: no guard needed
  t.omega = -w.lambda / j * e;  // (7.6)
  t.count = int(std::max(to_n.size(), to_nn.size()));
  t.scale = ResidualScale(r, t.omega / w.lambda, w.robust_scale_floor);
  return t;
}

std::optional<LawTerm> WeightedLaw(const std::optional<LawTerm>& lines, const std::optional<LawTerm>& points) {
  if (!lines) return points;
  if (!points) return lines;
  const double n = lines->count, m = points->count;
  if (n + m <= 0) return std::nullopt;
  LawTerm t;
  t.omega = (n * lines->omega + m * points->omega) / (n + m);  // (7.7)
  t.error = (n * lines->error + m * points->error) / (n + m);
  t.jacobian = (n * lines->jacobian + m * points->jacobian) / (n + m);
  t.count = lines->count + points->count;
  return t;
}

std::optional<LawTerm> LeastSquaresLaw(const std::optional<LawTerm>& lines, const std::optional<LawTerm>& points,
                                       const LawWeights& w) {
  if (!lines && !points) return std::nullopt;
  if (w.least_squares == LeastSquaresWeights::kPrecision && lines && points && lines->scale > 0 && points->scale > 0) {
    // Each family's omega weighed by its information n J^2 / sigma^2: the stacked rows of its
    // features (n of them, Jacobian J), divided by their residual scale.
    double sum_info = 0, sum = 0;
    for (const LawTerm* term : {&*lines, &*points}) {
      const double info = term->count * term->jacobian * term->jacobian / (term->scale * term->scale);
      sum_info += info;
      sum += info * term->omega;
    }
    if (sum_info > 0) {
      LawTerm t;
      t.omega = sum / sum_info;
      t.jacobian = 1.0;
      t.error = -t.omega / w.lambda;  // omega = -lambda error / jacobian
      t.count = lines->count + points->count;
      return t;
    }
  }
  double num = 0, den = 0;
  int count = 0;
  for (const auto* term : {&lines, &points}) {
    if (!*term) continue;
    num += (*term)->jacobian * (*term)->error;
    den += (*term)->jacobian * (*term)->jacobian;
    count += (*term)->count;
  }
  LawTerm t;
  t.jacobian = std::sqrt(std::max(den, w.epsilon * w.epsilon));
  t.error = num / t.jacobian;
  t.omega = -w.lambda * num / std::max(den, w.epsilon * w.epsilon);  // (7.10)
  t.count = count;
  return t;
}

std::optional<LawTerm> MiLaw(const std::optional<MiTerm>& n, const std::optional<MiTerm>& nn, const LawWeights& w) {
  if (!n && !nn) return std::nullopt;
  // One Newton step -L/H per key image (5.23). Where H >= 0 the MI is not concave in omega: a
  // gradient step scaled as if the curvature were eps instead (bounded by the velocity limits).
  auto step = [&](const MiTerm& m) {
    const double h = m.hessian < -1e-12 ? m.hessian : -std::max(w.epsilon, std::abs(m.hessian));
    return m.gradient / h;
  };
  const auto [wn, wnn] = SideWeights(n.has_value(), nn.has_value(), w.h1, w.h2);
  double s = 0;
  if (n) s += wn * step(*n);
  if (nn) s += wnn * step(*nn);
  LawTerm t;
  t.omega = -w.lambda * s;
  t.error = s;
  t.jacobian = 1.0;
  t.count = int(n.has_value()) + int(nn.has_value());
  return t;
}

const char* LeastSquaresWeightsName(LeastSquaresWeights w) {
  return w == LeastSquaresWeights::kPrecision ? "precision" : "jacobian";
}

StatusOr<LeastSquaresWeights> ParseLeastSquaresWeights(std::string_view name) {
  if (name == "precision") return LeastSquaresWeights::kPrecision;
  if (name == "jacobian") return LeastSquaresWeights::kJacobian;
  return InvalidArgument("unknown least-squares weights '" + std::string(name) + "' (expected precision or jacobian)");
}

const char* FeatureLawFormName(FeatureLawForm form) { return form == FeatureLawForm::kRobust ? "robust" : "centroid"; }

StatusOr<FeatureLawForm> ParseFeatureLawForm(std::string_view name) {
  if (name == "robust") return FeatureLawForm::kRobust;
  if (name == "centroid") return FeatureLawForm::kCentroid;
  return InvalidArgument("unknown law form '" + std::string(name) + "' (expected robust or centroid)");
}

const char* CombineLawName(CombineLaw law) { return law == CombineLaw::kWeighted ? "weighted" : "least-squares"; }

StatusOr<CombineLaw> ParseCombineLaw(std::string_view name) {
  if (name == "weighted") return CombineLaw::kWeighted;
  if (name == "least-squares") return CombineLaw::kLeastSquares;
  return InvalidArgument("unknown control law '" + std::string(name) + "' (expected weighted or least-squares)");
}

Status VelocityOptions::Validate() const {
  if (!(v_cruise >= 0 && v_turn >= 0)) return InvalidArgument("forward speeds must be >= 0");
  if (!(turn_omega >= 0)) return InvalidArgument("turn_omega must be >= 0");
  if (!(max_omega > 0)) return InvalidArgument("max_omega must be > 0");
  if (!(max_omega_rate > 0)) return InvalidArgument("max_omega_rate must be > 0");
  if (!(filter_tau >= 0)) return InvalidArgument("filter_tau must be >= 0");
  return Status::Ok();
}

std::pair<double, double> VelocityShaper::Shape(double omega, double dt) {
  if (!std::isfinite(omega)) omega = 0;
  omega = std::clamp(omega, -o_.max_omega, o_.max_omega);
  if (dt > 0 && o_.filter_tau > 0) {
    const double a = dt / (o_.filter_tau + dt);
    filtered_ += a * (omega - filtered_);
    omega = filtered_;
  } else {
    filtered_ = omega;
  }
  if (dt > 0) {
    const double step = o_.max_omega_rate * dt;
    omega = std::clamp(omega, last_omega_ - step, last_omega_ + step);
  }
  last_omega_ = omega;
  const double v = std::abs(omega) > o_.turn_omega ? o_.v_turn : o_.v_cruise;
  return {v, omega};
}

}  // namespace vmap
