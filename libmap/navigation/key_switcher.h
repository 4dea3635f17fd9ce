// Successive localization: when the pair (I_P, I_N) moves on to (I_N, I_NN). The thesis's image
// criteria per family (5.2.3.1 MI, 6.2.3.1 lines, 7.2.2.1 lines + points), vmap's rules on the
// odometry (a veto while the known place is short of I_N, a switch on odometry where no image
// rule holds, a gate after each switch), and the votes over consecutive frames.
#pragma once

#include "libmap/navigation/edge_place.h"
#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/view_measure.h"

namespace vmap {

enum class SwitchRule {
  kNone,
  kThreeView,  // n(I_a, I_N, I_NN) > n(I_P, I_a, I_N) (6.2.3.1)
  kTwoView,    // n(I_a, I_NN) > n(I_a, I_N), n(I_a, I_P) (7.2.2.1)
  kAhead,      // lines + points: the relative pose puts the camera ahead of I_N's
  kMiHigher,   // MI with I_NN above MI with I_N (5.2.3.1)
  kMiLow,      // MI with both below epsilon (5.2.3.1)
  kOdometry,   // the odometry is past the edge
  kViewAhead,  // runs without odometry: the view ran ahead by more than one key image
};
// "", "three-view", "two-view", "ahead", "mi-higher", "mi-low", "odometry", "view-ahead".
const char* SwitchRuleName(SwitchRule rule);

struct SwitchDecision {
  SwitchRule rule = SwitchRule::kNone;  // the rule that holds on this frame (switching or not)
  bool now = false;                     // switch on this frame
};

class KeySwitcher {
 public:
  KeySwitcher(const TaughtPath& path, const SwitchTuning& tuning, const NavProfile& profile, KeyFamily family)
      : path_(path), tuning_(tuning), profile_(profile), family_(family) {}

  // The image criterion that holds for the view measured against (I_P = prev, I_N, I_NN).
  SwitchRule Criterion(const ViewMeasure& m, int prev) const;
  // With the place after this frame's measure: the veto, the odometry rule, the gate after the
  // last switch and the votes. `odometry`: the frame has odometry.
  SwitchDecision Decide(SwitchRule criterion, const EdgePlace& place, bool odometry);
  // After a switch: whether the robot is past the new I_N too and switches on (always after an
  // odometry switch; after an image switch where the edge is shorter than the robot goes in
  // switch_frames frames, which no image rule can keep up with).
  bool CatchUp(const EdgePlace& place, SwitchRule rule, double travelled) const;
  // A switch by `rule` is made (before the pair is entered).
  void Switched(SwitchRule rule) { last_by_low_mi_ = mi() && rule == SwitchRule::kMiLow; }
  // The pair moved: by a switch (or a catch-up after one), or by a localization or a move.
  void Entered(bool by_switch) {
    votes_ = 0;
    if (!by_switch) last_by_low_mi_ = false;
  }

 private:
  bool OdometryPastEdge(const EdgePlace& place) const;
  bool mi() const { return family_ == KeyFamily::kMi; }

  const TaughtPath& path_;
  const SwitchTuning& tuning_;
  const NavProfile& profile_;
  const KeyFamily family_;
  int votes_ = 0;
  bool last_by_low_mi_ = false;  // MI: the last switch was by the "both below epsilon" rule
};

}  // namespace vmap
