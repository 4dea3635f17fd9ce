// How the run goes along the route, apart from the switches: lost (the view shares too little
// with I_N and I_NN for NavSettings::lost_seconds), the relocalization timeout, the end of the
// route (I_N is the last key image: the odometry length of the last edge, or a view that is nearly
// the last key image), and the votes of the view-ahead rule in runs without odometry.
#pragma once

#include <optional>

#include "libmap/navigation/edge_place.h"
#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/nav_route.h"
#include "libmap/navigation/view_measure.h"

namespace vmap {

class RouteProgress {
 public:
  RouteProgress(const NavRoute& route, const NavTuning& tuning);

  // The pair (I_P = prev, I_N) was entered: by a switch, or by a localization or a move.
  void Entered(int prev, bool by_switch);

  // The similarity to I_N and I_NN collapsed on this frame (the lost rule's test). In the last
  // metre where the place is known the robot finishes by odometry (the end wall shares little).
  bool Collapsed(const ViewMeasure& m, const EdgePlace& place) const;
  // Feeds this frame's collapse at time t: true when it has lasted `lost_seconds` (the run is
  // lost from t).
  bool LostAfter(bool collapsed, double t, double lost_seconds);
  // The time the run was lost or first failed to localize (relocalize timeout), if it is.
  std::optional<double> lost_since() const { return lost_since_; }
  void LostAt(double t) {
    if (!lost_since_) lost_since_ = t;
  }
  void Relocalized() { lost_since_.reset(); }

  // Whether the route's end is reached with I_N the last key image. `switched`: this frame
  // switched onto the last edge, so the measure of I_NN was the last key image's
  // (`measured_before`); `run_has_odometry`: some frame of the run had odometry; `odometry`: this
  // one has; `travelled`: its odometry since the previous frame.
  bool AtEnd(const ViewMeasure& m, const EdgePlace& place, bool switched, bool measured_before, bool run_has_odometry,
             bool odometry, double travelled);

  // The view-ahead rule (ProgressTuning::view_ahead_window): true once the view has shared
  // little with I_N and I_NN for switch_frames frames in a run without odometry (the votes then
  // start again); the caller scans the key images ahead.
  bool ViewAheadDue(const ViewMeasure& m, int prev, bool run_has_odometry);

 private:
  // The features of key image k the lines families match: its lines, and for lines + points its
  // corners.
  int KeyFeatures(int k) const;
  int n_keys() const { return int(route_.keys.size()); }

  const NavRoute& route_;
  const NavTuning& tuning_;
  std::optional<double> collapsed_since_;
  std::optional<double> lost_since_;
  double end_remaining_ = -1;  // odometry still to drive once I_N is the last key image
  bool end_armed_ = false;
  int view_ahead_votes_ = 0;
};

}  // namespace vmap
