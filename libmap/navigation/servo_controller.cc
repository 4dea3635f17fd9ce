#include "libmap/navigation/servo_controller.h"

#include <cmath>

#include "libmap/navigation/view_measure.h"

namespace vmap {

ServoController::ServoController(const TaughtPath& path, const NavigatorOptions& options, const NavProfile& profile,
                                 KeyFamily family)
    : path_(path),
      o_(options),
      profile_(profile),
      mi_(family == KeyFamily::kMi),
      weights_(LawWeightsFor(options, profile, false)),
      shaper_(VelocityFor(options)) {}

std::optional<double> ServoController::CurvatureUnderRobot(const EdgePlace& place) const {
  const auto k = path_.PathCurvature(place.prev());
  if (!k || !place.MiHalfway()) return k;
  const auto k2 = path_.PathCurvature(place.prev() + 1);
  return k2 ? 0.5 * (*k + *k2) : *k;
}

ServoCommand ServoController::Command(const std::optional<LawTerm>& law, double mi_n, const EdgePlace& place, bool odometry,
                                      double dt) {
  ServoCommand out;
  double omega = law ? law->omega : 0.0;
  const LeadCompensation& lc = profile_.lead;
  const std::optional<double> path_curvature = CurvatureUnderRobot(place);
  const int prev = place.prev();
  // MI only where the view registers with I_N: where MI is low its law gives little of its
  // look-ahead, and taking it out anyway turned the robot out of the turns.
  if (lc.fraction > 0 && law && odometry && place.Known() && (!mi_ || mi_n >= kMiRegisteredMin)) {
    const auto here = path_.HeadingOnEdge(prev, place.place_m());
    const auto lead = here ? path_.LawLead(prev, *here, weights_) : std::nullopt;
    const auto ahead = path_.HeadingChangeAhead(prev, place.place_m(), lc.aim_m);
    if (lead && ahead) out.omega_lead = lc.fraction * (*lead - o_.settings.gain * *ahead);
    omega -= out.omega_lead;
  } else if (profile_.lead_halfway > 0 && law && odometry && place.MiHalfway() && mi_n >= kMiRegisteredMin) {
    // MI where its place is not known: its rule holds (I_P, I_N) from about the middle of the
    // edge, so the robot is taken to be half the edge plus the odometry since the switch past
    // I_P. Only in turns (kHalfwayLeadCurvature or more): on the straights the look-ahead is the
    // teach run's wiggle.
    constexpr double kHalfwayLeadCurvature = 0.1;  // 1/m
    const double len = path_.EdgeLength(prev);
    if (len > 0 && std::abs(path_curvature.value_or(0.0)) >= kHalfwayLeadCurvature) {
      const auto at = path_.HeadingAt(prev, 0.5 * len + place.place_m());
      const auto lead = at ? path_.LawLead(prev, *at, weights_) : std::nullopt;
      if (lead) out.omega_lead = profile_.lead_halfway * *lead;
      omega -= out.omega_lead;
    }
  }
  out.omega_law = omega;
  // The taught path's curvature times the forward speed, so that the law corrects around the
  // turn the path makes instead of lagging behind it.
  const double feedforward = o_.tuning.law.curvature_feedforward && path_curvature ? last_v_ * *path_curvature : 0.0;
  out.omega_feedforward = feedforward;
  const auto [v, w] = shaper_.Shape(omega + feedforward, dt);
  last_v_ = v;
  out.v = v;
  out.omega = w;
  return out;
}

}  // namespace vmap
