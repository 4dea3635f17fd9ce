#include "libmap/navigation/nav_options.h"

#include <cmath>
#include <string>

namespace vmap {
namespace {

bool Finite(double x) { return std::isfinite(x); }

}  // namespace

Status NavSettings::Validate() const {
  if (!(gain > 0) || !Finite(gain)) return InvalidArgument("gain must be > 0");
  if (!(cruise_speed >= 0 && turn_speed >= 0) || !Finite(cruise_speed) || !Finite(turn_speed)) {
    return InvalidArgument("cruise and turn speeds must be >= 0");
  }
  if (!(max_omega > 0) || !Finite(max_omega)) return InvalidArgument("max_omega must be > 0");
  if (!(max_omega_rate > 0) || !Finite(max_omega_rate)) return InvalidArgument("max_omega_rate must be > 0");
  if (!(omega_filter_s >= 0) || !Finite(omega_filter_s)) return InvalidArgument("omega_filter_s must be >= 0");
  if (!(lost_seconds > 0) || !Finite(lost_seconds)) return InvalidArgument("lost_seconds must be > 0");
  if (!(relocalize_seconds >= 0) || !Finite(relocalize_seconds)) return InvalidArgument("relocalize_seconds must be >= 0");
  return Status::Ok();
}

Status NavProfile::Validate(const char* name) const {
  const std::string n(name);
  if (!(lead.fraction >= 0 && lead.fraction <= 1)) return InvalidArgument(n + ".lead.fraction must be in [0, 1]");
  if (!(lead.aim_m >= 0 && lead.aim_m <= 1)) return InvalidArgument(n + ".lead.aim_m must be in [0, 1] m");
  if (!(lead_halfway >= 0 && lead_halfway <= 1)) return InvalidArgument(n + ".lead_halfway must be in [0, 1]");
  if (!(expansion_veto >= 0 && expansion_veto <= 1)) return InvalidArgument(n + ".expansion_veto must be in [0, 1]");
  if (!(turned_first_track_rad >= 0) || !Finite(turned_first_track_rad)) {
    return InvalidArgument(n + ".turned_first_track_rad must be >= 0");
  }
  if (!(nn_line_cap >= 0) || !Finite(nn_line_cap)) return InvalidArgument(n + ".nn_line_cap must be >= 0");
  if (!(place_gain >= 0 && place_gain <= 1)) return InvalidArgument(n + ".place_gain must be in [0, 1]");
  if (!(place_trust_m >= 0) || !Finite(place_trust_m)) return InvalidArgument(n + ".place_trust_m must be >= 0");
  return Status::Ok();
}

Status LocalizationTuning::Validate() const {
  if (shortlist < 0) return InvalidArgument("shortlist must be >= 0");
  if (shortlist_min_matches < 0) return InvalidArgument("shortlist_min_matches must be >= 0");
  if (min_initial_matches < 1) return InvalidArgument("min_initial_matches must be >= 1");
  if (!(min_initial_mi_ratio > 0 && min_initial_mi_ratio < 1)) return InvalidArgument("min_initial_mi_ratio must be in (0, 1)");
  if (!(scale_sigma >= 0) || !Finite(scale_sigma)) return InvalidArgument("scale_sigma must be >= 0");
  if (relocalize_window < 0) return InvalidArgument("relocalize_window must be >= 0");
  return Status::Ok();
}

Status SwitchTuning::Validate() const {
  if (switch_frames < 1) return InvalidArgument("switch_frames must be >= 1");
  if (!(mi_epsilon > 0 && mi_epsilon < 1)) return InvalidArgument("mi_epsilon must be in (0, 1)");
  if (!(mi_higher_floor >= 0 && mi_higher_floor < 1)) return InvalidArgument("mi_higher_floor must be in [0, 1)");
  if (min_three_view < 0 || min_pose_points < 8) return InvalidArgument("min_three_view must be >= 0, min_pose_points >= 8");
  if (min_two_view < 0) return InvalidArgument("min_two_view must be >= 0");
  if (!(switch_margin >= 0) || !Finite(switch_margin)) return InvalidArgument("switch_margin must be >= 0");
  if (!(min_switch_fraction >= 0 && min_switch_fraction <= 1)) return InvalidArgument("min_switch_fraction must be in [0, 1]");
  if (!(max_switch_wait_m >= 0) || !Finite(max_switch_wait_m)) return InvalidArgument("max_switch_wait_m must be >= 0");
  if (!(odometry_switch_factor >= 0 && odometry_switch_margin_m >= 0) || !Finite(odometry_switch_factor) ||
      !Finite(odometry_switch_margin_m)) {
    return InvalidArgument("odometry_switch_factor and odometry_switch_margin_m must be >= 0");
  }
  if (!(odometry_bound_rate >= 0 && odometry_bound_rate <= 10 && odometry_bound_margin_m >= 0 &&
        odometry_bound_margin_m <= 100))
    return InvalidArgument("odometry_bound_rate must be in [0, 10] and odometry_bound_margin_m in [0, 100]");
  return Status::Ok();
}

Status PlaceTuning::Validate() const {
  if (!(corner_pair_epipolar_px >= 0) || !Finite(corner_pair_epipolar_px)) {
    return InvalidArgument("corner_pair_epipolar_px must be >= 0");
  }
  if (place_recover_votes < 0) return InvalidArgument("place_recover_votes must be >= 0");
  if (!(view_rotation_min_response >= 0 && view_rotation_min_response < 1)) {
    return InvalidArgument("view_rotation_min_response must be in [0, 1)");
  }
  return Status::Ok();
}

Status ProgressTuning::Validate() const {
  if (lost_max_shared < 0) return InvalidArgument("lost_max_shared must be >= 0");
  if (!(lost_mi_ratio >= 0 && lost_mi_ratio < 1)) return InvalidArgument("lost_mi_ratio must be in [0, 1)");
  if (view_ahead_window < 0) return InvalidArgument("view_ahead_window must be >= 0");
  if (!(view_ahead_fraction >= 0 && view_ahead_fraction <= 1)) return InvalidArgument("view_ahead_fraction must be in [0, 1]");
  if (!(view_ahead_ratio >= 1) || !Finite(view_ahead_ratio)) return InvalidArgument("view_ahead_ratio must be >= 1");
  return Status::Ok();
}

Status LawTuning::Validate() const {
  if (!(h1 >= 0 && h2 >= 0 && h1 + h2 > 0) || !Finite(h1 + h2)) return InvalidArgument("h1, h2 must be >= 0, not both 0");
  if (!(epsilon > 0) || !Finite(epsilon)) return InvalidArgument("epsilon must be > 0");
  if (!(robust_scale_floor > 0) || !Finite(robust_scale_floor)) return InvalidArgument("robust_scale_floor must be > 0");
  if (min_three_view < 0) return InvalidArgument("law min_three_view must be >= 0");
  if (!(turn_omega >= 0) || !Finite(turn_omega)) return InvalidArgument("turn_omega must be >= 0");
  return Status::Ok();
}

const NavProfile& NavTuning::Profile(KeyFamily family, CombineLaw law) const {
  switch (family) {
    case KeyFamily::kLines: return lines;
    case KeyFamily::kMi: return mi;
    case KeyFamily::kLinesPoints: break;
  }
  return law == CombineLaw::kWeighted ? lines_points_weighted : lines_points_least_squares;
}

NavProfile& NavTuning::Profile(KeyFamily family, CombineLaw law) {
  return const_cast<NavProfile&>(static_cast<const NavTuning&>(*this).Profile(family, law));
}

Status NavTuning::Validate() const {
  VMAP_RETURN_IF_ERROR(localization.Validate());
  VMAP_RETURN_IF_ERROR(switching.Validate());
  VMAP_RETURN_IF_ERROR(place.Validate());
  VMAP_RETURN_IF_ERROR(progress.Validate());
  VMAP_RETURN_IF_ERROR(law.Validate());
  VMAP_RETURN_IF_ERROR(lines.Validate("lines"));
  VMAP_RETURN_IF_ERROR(lines_points_weighted.Validate("lines_points_weighted"));
  VMAP_RETURN_IF_ERROR(lines_points_least_squares.Validate("lines_points_least_squares"));
  return mi.Validate("mi");
}

Status NavigatorOptions::Validate() const {
  VMAP_RETURN_IF_ERROR(settings.Validate());
  return tuning.Validate();
}

LawWeights LawWeightsFor(const NavigatorOptions& o, const NavProfile& profile, bool lines) {
  LawWeights w;
  w.lambda = o.settings.gain;
  w.h1 = o.tuning.law.h1;
  w.h2 = o.tuning.law.h2;
  w.epsilon = o.tuning.law.epsilon;
  w.lines_form = o.tuning.law.lines_form;
  w.points_form = o.tuning.law.points_form;
  w.least_squares = o.tuning.law.least_squares;
  w.robust_scale_floor = o.tuning.law.robust_scale_floor;
  w.nn_line_cap = lines ? profile.nn_line_cap : 0.0;
  return w;
}

VelocityOptions VelocityFor(const NavigatorOptions& o) {
  VelocityOptions v;
  v.v_cruise = o.settings.cruise_speed;
  v.v_turn = o.settings.turn_speed;
  v.turn_omega = o.tuning.law.turn_omega;
  v.max_omega = o.settings.max_omega;
  v.max_omega_rate = o.settings.max_omega_rate;
  v.filter_tau = o.settings.omega_filter_s;
  return v;
}

}  // namespace vmap
