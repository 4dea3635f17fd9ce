// Where the robot is along the current edge (I_P, I_N): the route position of I_P and the
// odometry driven past I_P's place, carried across switches, pulled towards the places the view
// measures (its expansion: lines, corners, MI's zoom), and whether that place is known (measured
// within the profile's trust distance). Measures pass a gate where the place is known and a vote
// where it is not (Update). Pure state and arithmetic: no images.
#pragma once

#include <limits>
#include <optional>

#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/taught_path.h"

namespace vmap {

class EdgePlace {
 public:
  // `mi`: the route's family is MI (its image rule switches about halfway to I_NN, and its place
  // is trusted in the route's last metre; see Known).
  EdgePlace(const TaughtPath& path, const NavProfile& profile, const PlaceTuning& tuning, bool mi)
      : path_(path), profile_(profile), tuning_(tuning), mi_(mi) {}

  int prev() const { return prev_; }
  // Odometry past I_P's place, m (the place along the edge).
  double place_m() const { return since_switch_; }
  // The place counts from a switch or a measure (false after an initial localization until a
  // measure sets it: the place within the edge is unknown).
  bool counted() const { return counted_; }
  // The place is known: measured within NavProfile::place_trust_m of odometry; MI's also in the
  // route's last kBlindFinishM after a switch (the end wall's views share little).
  bool Known() const;
  // MI's image rule holds (I_P, I_N) from about the middle of an edge to the middle of the next;
  // where the place is known MI switches at I_N's place, as the other families do.
  bool MiHalfway() const { return mi_ && !Known(); }
  // The taught route still ahead of the place.
  double Remaining() const { return path_.RemainingRoute(prev_, since_switch_); }
  // The odometry expected from a switch onto edge p to the next switch: the edge's length, or
  // where MI's rule holds the pair (MiHalfway) from the middle of edge p to the middle of p + 1.
  double SwitchSpan(int p) const;

  // Enters edge (p, p + 1): by a switch (the place carries what the switch came late, and where
  // the place is known and the profile carries early switches, what it came early) or by a
  // localization or a move (the place within the edge unknown).
  void Enter(int p, bool by_switch);
  // The robot drove `travelled` m of odometry.
  void Advance(double travelled) {
    since_switch_ += travelled;
    since_anchor_ += travelled;
    since_localization_ += travelled;
  }
  // How far along the route (m of taught odometry from the first key image) the odometry allows
  // the robot to be: the place of the last localization (the middle of its edge, give or take
  // half of it) plus the odometry driven since, that times 1 + rate, plus margin. Infinity where
  // the route's edges have no length up to there or before the first localization.
  double MaxRouteByOdometry(double rate, double margin) const;
  // Where key image p is along the route, m (infinity where an edge before it has no length).
  double RouteAt(int p) const;
  // A measure of the place along the edge (fraction of it, 0 at I_P), or none; `by_lines`: the
  // lines measured it (not the corners or MI's zoom), `odometry`: the frame has odometry.
  // Returns the measure where it was taken (the gate and the votes may leave it out).
  std::optional<double> Update(std::optional<double> fraction, bool by_lines, bool odometry);

  static constexpr double kBlindFinishM = 1.0;

 private:
  const TaughtPath& path_;
  const NavProfile& profile_;
  const PlaceTuning& tuning_;
  const bool mi_;
  int prev_ = -1;
  double since_switch_ = 0;
  bool counted_ = false;
  // Odometry since the view last set or pulled the place.
  double since_anchor_ = std::numeric_limits<double>::infinity();
  // The last localization's place along the route, give or take localization_slack_, and the
  // odometry since (MaxRouteByOdometry).
  double localization_route_ = std::numeric_limits<double>::infinity();
  double localization_slack_ = 0;
  double since_localization_ = 0;
  // A place not yet trusted: its offset from since_switch_, and the measures in a row that agree.
  std::optional<double> candidate_;
  int candidate_votes_ = 0;
  // The measures the gate left out: the last one's offset, and how many in a row agree with it.
  std::optional<double> outlier_;
  int outlier_votes_ = 0;
};

}  // namespace vmap
