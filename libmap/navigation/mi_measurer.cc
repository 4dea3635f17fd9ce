#include "libmap/navigation/mi_measurer.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "libmap/navigation/taught_path.h"
#include "libmap/navigation/view_geometry.h"
#include "libmap/similarity/mutual_information.h"

namespace vmap {
namespace {

// The view's zoom needs a peak sharper than this (MiZoom::curvature, MI per (log z)^2): a flat
// peak is one a walker or a plain wall has drawn.
constexpr double kMinViewZoomCurvature = 30;
// Near I_N the view's zoom towards it is about 1 and the fraction's noise is the zoom's over the
// edge's zoom - 1: past I_N the measure runs far ahead. It is capped this far past I_N (m).
constexpr double kMiPastNextM = 0.1;
// The zoom of the edge where it can tell the place: an edge that hardly expands tells nothing,
// and in a turn the rotation's image motion is no zoom. Straight edges (turning by
// kMiStraightTurn rad at most) need a zoom of kMiStraightZoom; edges turning up to kMiMaxTurn
// need kMiTurnZoom.
constexpr double kMiStraightTurn = 0.05, kMiMaxTurn = 0.2;
constexpr double kMiStraightZoom = 0.02, kMiTurnZoom = 0.05;

class MiMeasurer final : public ViewMeasurer {
 public:
  MiMeasurer(const NavRoute& route, const NavigatorOptions& o)
      : route_(route),
        o_(o),
        path_(route),
        weights_(LawWeightsFor(o, o.tuning.Profile(route.family, o.settings.law), false)),
        measure_place_(o.tuning.Profile(route.family, o.settings.law).place_gain > 0) {}

  ViewMeasure Measure(const NavFrame& c, int prev) override;
  void Keep(int prev) override {
    std::erase_if(control_images_, [prev](const auto& e) { return e.first < prev || e.first > prev + 2; });
  }

 private:
  int n_keys() const { return int(route_.keys.size()); }
  const cv::Mat& ControlImage(int k);
  std::optional<double> EdgeZoom(int k);
  std::optional<double> ControlZoom(const cv::Mat& moving, const cv::Mat& reference, const Eigen::Vector2d& shift,
                                    double min_curvature = 0) const;
  std::optional<double> EdgeZoomUsable(int prev);
  std::optional<double> IteratedMiRotation(const cv::Mat& current, const cv::Mat& key, const Camera& cam) const;

  const NavRoute& route_;
  const NavigatorOptions& o_;
  TaughtPath path_;
  LawWeights weights_;
  bool measure_place_;
  std::map<int, cv::Mat> control_images_;  // key images at the control level (I_P .. I_NN)
  std::map<int, std::optional<double>> edge_zooms_;  // the zoom from key image k to k + 1
};

// Key image k at the control level (its MI image reduced once more), made once per key while it
// is compared.
const cv::Mat& MiMeasurer::ControlImage(int k) {
  auto it = control_images_.find(k);
  if (it == control_images_.end()) {
    cv::Mat ck;
    cv::pyrDown(route_.keys[size_t(k)].mi_image, ck);
    it = control_images_.emplace(k, ck).first;
  }
  return it->second;
}

// The zoom of the view from key image k to k + 1 at the control level (RegisterMiZoom after a
// registration of the shift between them), made once per edge; nullopt where it has no peak
// inside the searched range.
std::optional<double> MiMeasurer::EdgeZoom(int k) {
  auto it = edge_zooms_.find(k);
  if (it != edge_zooms_.end()) return it->second;
  std::optional<double> z;
  const NavKey& a = route_.keys[size_t(k)];
  const NavKey& b = route_.keys[size_t(k + 1)];
  auto r = RegisterMi(a.mi_image, b.mi_image, NavRegistrationOptions(false));
  if (r.ok()) z = ControlZoom(ControlImage(k), ControlImage(k + 1), 0.5 * r->shift);
  return edge_zooms_.emplace(k, z).first->second;
}

// RegisterMiZoom of two control-level images about the principal point; nullopt without a peak
// whose curvature exceeds min_curvature.
std::optional<double> MiMeasurer::ControlZoom(const cv::Mat& moving, const cv::Mat& reference,
                                              const Eigen::Vector2d& shift, double min_curvature) const {
  const Camera cam = ReducedCamera(route_.camera, 2 * route_.mi_downscale);
  MiZoomOptions zo;
  auto z = RegisterMiZoom(moving, reference, Eigen::Vector2d(cam.cx, cam.cy), shift, zo);
  if (!z.ok() || z->at_bound || !(z->curvature > min_curvature)) return std::nullopt;
  return z->zoom;
}

std::optional<double> MiMeasurer::EdgeZoomUsable(int prev) {
  double min_zoom = kMiStraightZoom;
  if (const auto edge_turn = path_.EdgeTurn(prev)) {
    const double turn = std::abs(*edge_turn);
    if (turn > kMiMaxTurn) return std::nullopt;
    if (turn > kMiStraightTurn) min_zoom = kMiTurnZoom;
  }
  const auto z_pn = EdgeZoom(prev);
  if (!z_pn || *z_pn - 1 < min_zoom) return std::nullopt;
  return z_pn;
}

// The rotation p (the parameter of MiRotationDerivatives) maximizing MI(I_a warped by p, I_k):
// (5.23) iterated, Newton steps -L/H, the current image re-warped by the rotation found so far.
std::optional<double> MiMeasurer::IteratedMiRotation(const cv::Mat& current, const cv::Mat& key, const Camera& cam) const {
  double p = 0;
  // Each iterate warps the caller's image by the whole rotation found so far, into a buffer of
  // its own.
  cv::Mat warped;
  const cv::Mat* image = &current;
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  bool any = false;
  for (int it = 0; it < 6; ++it) {
    if (it > 0) {
      // Image motion of a parameter p: x' ~ x - p (1 + x^2) (L_x of (5.19)), i.e. the rotation
      // R_y(-p) of the camera frame; dst(M x) = src(x).
      const double a = -p;
      const cv::Matx33d R(std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a));
      const cv::Matx33d M = K * R * K.inv();
      cv::warpPerspective(current, warped, cv::Mat(M), current.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      image = &warped;
    }
    auto d = MiRotationDerivatives(*image, key, cam, MiOptions{}, cv::Mat());
    if (!d.ok()) break;
    any = true;
    const double g = d->gradient(0), h = d->hessian(0, 0);
    double step = h < -1e-12 ? -g / h : g / std::max(weights_.epsilon, std::abs(h));
    step = std::clamp(step, -0.1, 0.1);
    // Every warp blurs the image a little, which lowers MI by more than a small step raises it:
    // the iterates' values are not comparable, so the steps are bounded (0.1 rad each, 0.3 in
    // all) instead of line-searched.
    step = std::clamp(p + step, -0.3, 0.3) - p;
    p += step;
    if (std::abs(step) < 2e-4) break;
  }
  if (!any) return std::nullopt;
  return p;
}

ViewMeasure MiMeasurer::Measure(const NavFrame& c, int prev) {
  ViewMeasure m;
  const int nx = prev + 1, nn = prev + 2;
  const Camera cam_control = ReducedCamera(route_.camera, 2 * route_.mi_downscale);
  // The current image at the control level, for the rotation and the zoom.
  cv::Mat ca;
  cv::pyrDown(c.mi_image, ca);
  // The edge's zoom where the place along it can be measured, and the view's zoom towards I_N.
  std::optional<double> z_pn, z_an;
  if (measure_place_) z_pn = EdgeZoomUsable(prev);
  auto term = [&](int k, double* normalized) -> std::optional<MiTerm> {
    const NavKey& key = route_.keys[size_t(k)];
    auto r = RegisterMi(c.mi_image, key.mi_image, NavRegistrationOptions(true));
    if (r.ok() && c.mi_self > 0) *normalized = r->mi / c.mi_self;
    // The converged rotation p* is passed to the law as the quadratic model with its maximum at
    // p* (L = p*, H = -1): the law gives lambda (h1 p*_N + h2 p*_NN). On a level reduced twice
    // more than the MI images, whose basin is wide enough for a run's heading errors.
    if (k == nx && r.ok() && z_pn && *normalized >= kMiRegisteredMin) {
      z_an = ControlZoom(ca, ControlImage(k), 0.5 * r->shift, kMinViewZoomCurvature);
    }
    auto p = IteratedMiRotation(ca, ControlImage(k), cam_control);
    if (!p) return std::nullopt;
    return MiTerm{*p, -1.0};
  };
  std::optional<MiTerm> tn = term(nx, &m.mi_n);
  std::optional<MiTerm> tnn;
  if (nn < n_keys()) tnn = term(nn, &m.mi_nn);
  m.law = MiLaw(tn, tnn, weights_);
  if (z_an) m.edge_fraction = MiEdgeFraction(*z_an, *z_pn);
  if (z_an && o_.tuning.place.mi_place_both_keys) {
    // The view's zoom towards I_P, registered as towards I_N.
    auto rp = RegisterMi(c.mi_image, route_.keys[size_t(prev)].mi_image, NavRegistrationOptions(true));
    std::optional<double> z_ap;
    if (rp.ok()) z_ap = ControlZoom(ca, ControlImage(prev), 0.5 * rp->shift, kMinViewZoomCurvature);
    if (z_ap) {
      if (auto both = MiEdgeFractionBothKeys(*z_ap, *z_an)) m.edge_fraction = both;
    }
  }
  const double len = path_.EdgeLength(prev);
  if (m.edge_fraction && len > 0) m.edge_fraction = std::min(*m.edge_fraction, 1 + kMiPastNextM / len);
  return m;
}

}  // namespace

std::unique_ptr<ViewMeasurer> MakeMiMeasurer(const NavRoute& route, const NavigatorOptions& options) {
  return std::make_unique<MiMeasurer>(route, options);
}

}  // namespace vmap
