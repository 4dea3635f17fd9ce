// From the law's omega to the command: the lead compensation (LeadCompensation: the law's
// look-ahead taken out where the place along the edge is known, and MI's halfway version where it
// is not), the taught path's curvature fed forward (a proportional law on a turning reference
// lags by omega / lambda), and the velocity shaping (VelocityShaper: limits, rate, filter,
// the forward speed lowered while turning).
#pragma once

#include <optional>

#include "libmap/navigation/control.h"
#include "libmap/navigation/edge_place.h"
#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/taught_path.h"

namespace vmap {

struct ServoCommand {
  double v = 0.0;                  // m/s to command
  double omega = 0.0;              // rad/s to command (after limits and filter)
  double omega_law = 0.0;          // the law's omega less the lead compensation
  double omega_lead = 0.0;         // the lead compensation taken out (0 where none)
  double omega_feedforward = 0.0;  // the curvature feed-forward
};

class ServoController {
 public:
  ServoController(const TaughtPath& path, const NavigatorOptions& options, const NavProfile& profile, KeyFamily family);

  // One frame: the law's term (nullopt: no features), MI with I_N (MI's lead gates on it), the
  // place, whether the frame has odometry, and dt s since the previous frame (<= 0: the first).
  ServoCommand Command(const std::optional<LawTerm>& law, double mi_n, const EdgePlace& place, bool odometry, double dt);
  // The robot stopped: the next command ramps from zero.
  void Stop() { shaper_.Reset(); }

 private:
  // The taught path's curvature under the robot: edge (I_P, I_N)'s, or where MI's rule holds the
  // pair (from the middle of that edge to the middle of the next) the mean of it and the next's.
  std::optional<double> CurvatureUnderRobot(const EdgePlace& place) const;

  const TaughtPath& path_;
  const NavigatorOptions& o_;
  const NavProfile& profile_;
  const bool mi_;
  LawWeights weights_;
  VelocityShaper shaper_;
  double last_v_ = 0;  // the forward speed last commanded
};

}  // namespace vmap
