#include "libmap/navigation/key_switcher.h"

#include <algorithm>
#include <cmath>

namespace vmap {

const char* SwitchRuleName(SwitchRule rule) {
  switch (rule) {
    case SwitchRule::kNone: return "";
    case SwitchRule::kThreeView: return "three-view";
    case SwitchRule::kTwoView: return "two-view";
    case SwitchRule::kAhead: return "ahead";
    case SwitchRule::kMiHigher: return "mi-higher";
    case SwitchRule::kMiLow: return "mi-low";
    case SwitchRule::kOdometry: return "odometry";
    case SwitchRule::kViewAhead: return "view-ahead";
  }
  return "";
}

SwitchRule KeySwitcher::Criterion(const ViewMeasure& m, int prev) const {
  if (prev + 2 >= path_.n_keys()) return SwitchRule::kNone;
  if (mi()) {
    const double eps = tuning_.mi_epsilon;
    // "MI with I_NN above MI with I_N" means something only where I_NN registers at all: with
    // both low (a walker filling the view) it is noise and raced along the route. The second rule
    // ("both below epsilon") moves on past a key image that no longer registers; fired again
    // right after, it would race along the route while the view matches nothing: then the robot
    // is lost rather than further along.
    if (m.mi_nn > m.mi_n && m.mi_nn >= std::max(eps, tuning_.mi_higher_floor)) return SwitchRule::kMiHigher;
    return m.mi_nn < eps && m.mi_n < eps && !last_by_low_mi_ ? SwitchRule::kMiLow : SwitchRule::kNone;
  }
  // The three-view and two-view criteria need support and a margin: with key images far apart
  // few lines survive either match and the comparison of two small counts is noise.
  const double margin = 1.0 + tuning_.switch_margin;
  const bool three = m.three_next > margin * m.three_prev && m.three_next >= tuning_.min_three_view;
  const bool two = m.two_nn > margin * m.two_n && m.two_nn > margin * m.two_p && m.two_nn >= tuning_.min_two_view;
  if (family_ == KeyFamily::kLinesPoints && m.pose_known) {
    // vmap deviation (lines + points): where the relative pose of I_a and I_N is known it
    // replaces the three-view rule: lines + points key images lie too far apart for lines to
    // match between them, and the three-view counts are a few lines that differ by noise.
    return m.passed_n ? SwitchRule::kAhead : two ? SwitchRule::kTwoView : SwitchRule::kNone;
  }
  return three ? SwitchRule::kThreeView : two ? SwitchRule::kTwoView : SwitchRule::kNone;
}

// The odometry rule's length test: the odometry since the last switch exceeds
// odometry_switch_factor times the edge's taught length plus the margin, or where the place is
// known the length itself. Not for MI where its place is not known: its switches race ahead where
// the view matches little, and the fallback pushed on from them.
bool KeySwitcher::OdometryPastEdge(const EdgePlace& place) const {
  const double len = path_.EdgeLength(place.prev());
  if (!(len > 0)) return false;
  if (place.Known()) return place.place_m() > len;
  if (mi()) return false;
  return tuning_.odometry_switch_factor > 0 &&
         place.place_m() > tuning_.odometry_switch_factor * len + tuning_.odometry_switch_margin_m;
}

SwitchDecision KeySwitcher::Decide(SwitchRule criterion, const EdgePlace& place, bool odometry) {
  SwitchDecision d{criterion, false};
  const int prev = place.prev();
  const bool has_nn = prev + 2 < path_.n_keys();
  const double edge_len = path_.EdgeLength(prev);
  // The veto, in metres at least kMinVetoM: on edges of a few centimetres (facing a wall near the
  // route's end, in turns) the image rules must keep up with the key images.
  constexpr double kMinVetoM = 0.03;
  const double veto = profile_.expansion_veto;
  if (place.Known() && veto > 0 && edge_len > 0 && has_nn &&
      edge_len - place.place_m() > std::max((1 - veto) * edge_len, kMinVetoM)) {
    d.rule = SwitchRule::kNone;
  }
  // An image rule that would put I_P (the new one: I_N) further along than the odometry allows is
  // a walker or a repeated pattern, not the robot's progress (SwitchTuning::odometry_bound).
  if (d.rule != SwitchRule::kNone && odometry && tuning_.odometry_bound) {
    const double at = place.RouteAt(prev + 1);
    if (std::isfinite(at) && at > place.MaxRouteByOdometry(tuning_.odometry_bound_rate, tuning_.odometry_bound_margin_m))
      d.rule = SwitchRule::kNone;
  }
  // (A known place implies a counted one: a place measured after an initial localization counts.)
  if (d.rule == SwitchRule::kNone && place.counted() && odometry && has_nn && OdometryPastEdge(place)) {
    d.rule = SwitchRule::kOdometry;
  }
  // After a switch the next waits for the odometry gate. MI's "both below epsilon" rule right
  // after an initial localization is the view hidden, not a key image passed: it waits too.
  bool gated = false;
  const bool low_after_localization = !place.counted() && d.rule == SwitchRule::kMiLow;
  if ((place.counted() || low_after_localization) && tuning_.min_switch_fraction > 0 && odometry) {
    const double len = place.SwitchSpan(prev);
    gated = len > 0 && place.place_m() < std::min(tuning_.min_switch_fraction * len, tuning_.max_switch_wait_m);
  }
  // A criterion that holds while the gate is closed does not vote: it must hold again on
  // switch_frames frames after the gate opens.
  if (d.rule != SwitchRule::kNone && !gated) {
    if (++votes_ >= tuning_.switch_frames) d.now = true;
  } else {
    votes_ = 0;
  }
  return d;
}

bool KeySwitcher::CatchUp(const EdgePlace& place, SwitchRule rule, double travelled) const {
  const int prev = place.prev();
  if (place.MiHalfway() || prev + 2 >= path_.n_keys()) return false;
  const double len = path_.EdgeLength(prev);
  if (!(len > 0) || place.place_m() <= len) return false;
  return rule == SwitchRule::kOdometry || len < tuning_.switch_frames * travelled;
}

}  // namespace vmap
