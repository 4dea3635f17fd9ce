// The image-based visual servoing laws of the thesis (ch. 4, 5.2.3.2, 6.2.3.2, 7.2.2.2): only the
// rotational velocity omega is servoed; the forward velocity is a constant, lowered when the
// commanded omega says the robot is turning. All image coordinates are normalized (K^-1 x, lens
// distortion removed). Sign convention: omega > 0 turns the robot left (counter-clockwise seen
// from above), which moves image features to the right (x grows).
//
// Everything here is pure computation except VelocityShaper, which keeps the previous command.
#pragma once

#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "libmap/core/status.h"

namespace vmap {

// A line in normalized image coordinates, (rho, theta) of x cos(theta) + y sin(theta) = rho
// (6.4), built from a segment's two endpoints.
struct PolarLine {
  double rho = 0.0;
  double theta = 0.0;
  static PolarLine FromPoints(const Eigen::Vector2d& p, const Eigen::Vector2d& q);
  // X = rho cos(theta): abscissa of the foot of the normal from the origin (Fig. 6.4).
  double X() const;
  // dX/domega for the robot's rotation (6.10 with delta neglected, (6.11)): cos^2(theta) +
  // rho^2 cos(2 theta). The extracted text of (6.11) prints a minus; (6.10) and the
  // finite-difference test (control_test.cc) give the plus.
  double JOmega() const;
};

// One line seen in I_a, I_N and I_NN (three-view match).
struct LineFeatureTriplet {
  PolarLine a, n, nn;
};
// One point tracked from a key image into I_a: its x in the key image and in I_a.
struct PointFeaturePair {
  double x_key = 0.0;
  double x_a = 0.0;
};

// How a family's law turns its matched features into one error and one Jacobian: the lines law
// (6.13, LawWeights::lines_form) and the points' (7.6, LawWeights::points_form, where J_i is
// 1 + x_i^2 and kCentroid is the thesis's). Described here for the lines.
enum class FeatureLawForm {
  // The thesis: the centroid of the foot-point abscissae and the mean of the lines' Jacobians,
  // omega = -lambda mean(e_i) / mean(J_i). One line matched to a wrong line of the key image
  // shifts the centroid by its error / n, and the mean Jacobian divides that: near-horizontal
  // lines have J_i = -rho^2 < 0 (cos^2 + rho^2 cos 2 theta at theta = 90 deg), so in a view of
  // skirting and ceiling tiles mean(J) is small and the shift is amplified (control_test.cc: one
  // wrong match of seven, mean J 0.13, omega off by more than 0.1 rad/s).
  kCentroid,
  // vmap (the default): the rotation that best explains every line's own error, a robust fit
  // of e_i + J_i delta = 0 over the lines (iteratively reweighted least squares with Tukey's
  // biweight, the scale from the median absolute deviation, started at the weighted median of
  // -e_i / J_i): omega = lambda delta. A wrong match is rejected, and lines that hardly move
  // with the rotation (J_i ~ 0) weigh little. For lines of equal J without outliers it is the
  // centroid law. In the simulator's room (lines, from the start, light 0.7) the run lost at the
  // second corner with the centroid law (the law's omega jumped by +-0.5 rad/s between frames)
  // completes with lateral p95 3.3 cm.
  kRobust,
};

// How least squares (7.10) weighs the lines' and the points' terms.
enum class LeastSquaresWeights {
  // The thesis's (7.10): by the squared Jacobians, -lambda (J_L e_L + J_P e_P) / (J_L^2 + J_P^2).
  // In views of mixed lines J_L is small (the lines' mean J_i^2 0.02-0.3 against the points'
  // about 1), so the law is nearly the points' alone, and in turns where the corners are few,
  // stuck or read the wrong way it follows them (full-size room from the start, walker seeds
  // 2-4: 5.6-14 cm).
  kJacobian,
  // vmap (the default): every feature's row e_i + J_i delta = 0 stacked as (7.8) does, each
  // family's rows divided by its residual scale sigma (LawTerm::scale): each family's omega
  // weighed by its information n J^2 / sigma^2. A family whose features agree on one rotation
  // weighs more than one whose features scatter (corners over a wide range of depths, outliers
  // of the centroid form); see docs/navigation-journal.md for the runs that chose it.
  kPrecision,
};

struct LawWeights {
  double lambda = 1.0;  // gain
  double h1 = 0.7;      // weight of the error to I_N (h1 for lines, g1 for points)
  double h2 = 0.3;      // weight of the error to I_NN (feed-forward)
  double epsilon = 0.01;  // guard on J_a (6.13): |J| is never below it
  FeatureLawForm lines_form = FeatureLawForm::kRobust;
  // kRobust: the least residual scale (normalized units; 0.003 is 1.5 px at f = 500 px), so that
  // lines that agree to the pixel are not rejected for tiny differences.
  double robust_scale_floor = 0.003;
  // The lines' robust form: where both sides have lines, an I_NN line weighs at most this many
  // times an I_N line (0 = no bound, the thesis's sharing). Each side's weight (h1, h2) is shared
  // among its lines, so where I_NN has few lines each weighs more than an I_N line, and a few
  // noisy ones swing the fit (the full-size room's key image 33: 14-23 lines to I_N, 3-5 to I_NN,
  // each of those weighing 1.2-3.3 times an I_N line). Off here; the navigator sets it from its
  // profile (NavProfile::nn_line_cap).
  double nn_line_cap = 0;
  // The points' law (7.6): the centroid of the corners' errors (kCentroid, the thesis's) or the
  // lines' robust form on them (kRobust: per corner, outliers rejected).
  FeatureLawForm points_form = FeatureLawForm::kCentroid;
  LeastSquaresWeights least_squares = LeastSquaresWeights::kPrecision;
  Status Validate() const;
};

// The output of one law: omega (rad/s) and its ingredients.
struct LawTerm {
  double omega = 0.0;
  double error = 0.0;  // the weighted feature error e (normalized units)
  double jacobian = 0.0;  // J_omega
  int count = 0;       // features that entered the law
  // The residual scale of the family's fit: 1.4826 times the median |e_i + J_i delta| over its
  // features (both sides), floored at LawWeights::robust_scale_floor; normalized units. 0 where
  // it is not measured (MI, a combined law).
  double scale = 0.0;
};

// The weights (w_N, w_NN) of the errors to I_N and I_NN: (h1, h2) normalized to sum 1, or all of
// it on the one side that has features.
std::pair<double, double> SideWeights(bool have_n, bool have_nn, double h1, double h2);

// (6.13): omega = -lambda / (J_a +- eps) (h1 (X_a - X_N) + h2 (X_a - X_NN)), X the centroid of
// the foot-point abscissae (FeatureLawForm::kCentroid), or its robust per-line form (kRobust, the
// default: see FeatureLawForm). `to_n` / `to_nn`: lines of I_a matched in I_N / I_NN (the thesis
// uses the three-view set for both; when only one side has matches its weight is 1). nullopt when
// no line is given. kRobust reports error and jacobian such that omega = -lambda error / jacobian
// and jacobian^2 is the mean J_i^2 of the lines kept (what (7.10) combines), count the lines kept.
std::optional<LawTerm> LinesLaw(const std::vector<std::pair<PolarLine, PolarLine>>& to_n,
                                const std::vector<std::pair<PolarLine, PolarLine>>& to_nn, const LawWeights& w);
// (7.6): omega = -lambda / J_wP (g1 (x_a - x_N) + g2 (x_a - x_NN)), J_wP = mean(1 + x_a^2).
std::optional<LawTerm> PointsLaw(const std::vector<PointFeaturePair>& to_n, const std::vector<PointFeaturePair>& to_nn,
                                 const LawWeights& w);
// (7.7): (n omega_L + m omega_P) / (n + m); either may be missing.
std::optional<LawTerm> WeightedLaw(const std::optional<LawTerm>& lines, const std::optional<LawTerm>& points);
// (7.10): -lambda (J_L e_L + J_P e_P) / (J_L^2 + J_P^2), e the weighted errors of each family
// (LeastSquaresWeights::kJacobian), or each family's omega weighed by n J^2 / scale^2
// (kPrecision, the default; a term whose scale is not measured falls back to kJacobian).
// Either may be missing: then it is the other's.
std::optional<LawTerm> LeastSquaresLaw(const std::optional<LawTerm>& lines, const std::optional<LawTerm>& points,
                                       const LawWeights& w);
// (5.23): omega = -lambda (h1 L_N / H_N + h2 L_NN / H_NN), L and H the gradient and Hessian of MI
// with respect to omega (MiRotationDerivatives). A term whose H is not negative (MI not locally
// concave there) contributes a bounded gradient step instead. `nn` may be missing (end of route).
struct MiTerm {
  double gradient = 0.0;
  double hessian = 0.0;
};
std::optional<LawTerm> MiLaw(const std::optional<MiTerm>& n, const std::optional<MiTerm>& nn, const LawWeights& w);

const char* FeatureLawFormName(FeatureLawForm form);  // "robust", "centroid"
StatusOr<FeatureLawForm> ParseFeatureLawForm(std::string_view name);

enum class CombineLaw { kWeighted, kLeastSquares };
const char* LeastSquaresWeightsName(LeastSquaresWeights w);  // "precision", "jacobian"
StatusOr<LeastSquaresWeights> ParseLeastSquaresWeights(std::string_view name);

const char* CombineLawName(CombineLaw law);  // "weighted", "least-squares"
StatusOr<CombineLaw> ParseCombineLaw(std::string_view name);

// Turns the law's omega into the command sent to the robot: v constant, lowered while turning;
// omega clamped, rate-limited and optionally low-pass filtered (the thesis's future work, 8.2).
struct VelocityOptions {
  double v_cruise = 0.15;        // m/s (ch. 7)
  double v_turn = 0.08;          // m/s while |omega| > turn_omega
  double turn_omega = 0.05;      // rad/s
  double max_omega = 0.6;        // rad/s
  double max_omega_rate = 1.5;   // rad/s^2
  // s, first-order low-pass on omega; 0 = off (the thesis fed the raw law). On by default: with
  // few matched features (a corner facing a wall) the law's omega jumps by +-0.4 rad/s from frame
  // to frame, and the simulator runs failed in such corners without it (room, lines: lost at the
  // second turn unfiltered; 9 cm lateral p95 with 0.3 s).
  double filter_tau = 0.3;
  Status Validate() const;
};
class VelocityShaper {
 public:
  explicit VelocityShaper(const VelocityOptions& options) : o_(options) {}
  // `omega` from the law, `dt` s since the previous command (<= 0: first command).
  // Returns (v, omega) to command.
  std::pair<double, double> Shape(double omega, double dt);
  // The robot stopped (lost, paused): the next command ramps from zero.
  void Reset() { last_omega_ = 0.0; filtered_ = 0.0; }

 private:
  VelocityOptions o_;
  double last_omega_ = 0.0;
  double filtered_ = 0.0;
};

}  // namespace vmap
