// Navigation along a taught route (thesis 4, 5.2.3, 6.2.3, 7.2.2): initial localization of the
// current image among the route's key images (I_P, I_N), successive localization (switching
// I_P <- I_N, I_N <- I_NN with the thesis's criteria for each family), the visual servoing law
// giving omega, and the lost / relocalize / fail logic. One Navigator is fed the camera frames of
// one run, in order; it never talks to the robot: the caller sends the (v, omega) it returns (the
// simulator loop in libmap/navsim, navd on the real robot, `navd replay` open-loop).
//
// Thread safety: a Navigator is used by one thread. The route it shares is immutable.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/navigation/control.h"
#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/localizer.h"
#include "libmap/navigation/nav_route.h"

namespace vmap {

// The route options a navigator with options `o` runs on: `ro`, with the MI key images' ORB
// points left out where initial localization does not use them
// (LocalizationTuning::mi_initial_points). navd run, navd replay and RunNavSim load their routes
// with it.
inline NavRouteOptions RouteOptionsFor(NavRouteOptions ro, const NavigatorOptions& o) {
  ro.mi_points = ro.mi_points && o.tuning.localization.mi_initial_points;
  return ro;
}

enum class NavState {
  kLocalized,  // servoing between I_P and I_N
  kLost,       // stopped, relocalizing
  kEnd,        // the route's end was reached: stopped (final)
  kFailed,     // lost and relocalization failed, or initial localization failed: stopped (final)
};
const char* NavStateName(NavState s);  // "localized", "lost", "end", "failed"

struct NavStep {
  NavState state = NavState::kLocalized;
  int prev = -1, next = -1;   // route positions of I_P and I_N (-1 when not localized)
  double v = 0.0;             // m/s to command
  double omega = 0.0;         // rad/s to command (after limits and filter)
  double omega_law = 0.0;     // rad/s as the law gave it, less its lead compensation (LeadCompensation)
  double omega_feedforward = 0.0;  // rad/s of the path-curvature feed-forward (NavigatorOptions)
  double omega_lead = 0.0;    // rad/s of the lead compensation taken out of the law (0 where none)
  // Each family's law term before (7.7) / (7.10) combine them (lines families; nullopt where the
  // family had no term). omega_law + omega_lead is the combined law's omega.
  std::optional<double> omega_lines, omega_points;
  bool switched = false;      // I_P, I_N moved forward on this frame
  // The criterion that held on this frame (whether or not it switched yet): "" none,
  // "three-view", "two-view", "ahead" (lines+points pose), "mi-higher", "mi-low", "odometry"
  // (the odometry past the edge), "view-ahead" (moved on by more than one key image; runs
  // without odometry): SwitchRuleName of the rule (key_switcher.h).
  const char* switch_rule = "";
  bool relocalized = false;   // initial localization ran (again) and succeeded on this frame
  int lines = 0;              // lines used by the law (three-view set, or two-view)
  int points = 0;             // points used by the law
  int shared_n = 0;           // features shared with I_N (lines + points), MI: 0
  int shared_nn = 0;          // with I_NN
  double mi_n = 0.0;          // MI families: normalized MI with I_N / I_NN
  double mi_nn = 0.0;
  // The place along (I_P, I_N) by the view's expansion, 0 at I_P, 1 at I_N (measured before this
  // frame's switch; lines families: vertical lines, MI: the zoom); nullopt when nothing tells or
  // (MI) the measure was left out.
  std::optional<double> edge_fraction;
  // The same measure before the gates and votes that may leave it out (MI: capped 0.1 m past I_N,
  // mi_measurer.cc), and what made it:
  // "lines" (vertical lines), "corners" (lines + points), "zoom" (MI); "" where none.
  std::optional<double> edge_fraction_measured;
  const char* edge_fraction_source = "";
  // The navigator's place along (I_P, I_N) after this frame's switch, m: the odometry it counts
  // from I_P's place (early and late switches carried, pulled towards the measured places; after
  // an initial localization, from there until a place is measured; 0 without odometry). And
  // whether it holds the place as known (a place measured within the trust distance).
  double place_m = 0.0;
  bool place_known = false;
  double ms = 0.0;            // processing time of this frame (measurement + localization + control)
  std::string reason;         // why a final state was entered
};

class Navigator {
 public:
  static StatusOr<std::unique_ptr<Navigator>> Create(std::shared_ptr<const NavRoute> route,
                                                     const NavigatorOptions& options = {});
  ~Navigator();

  const NavRoute& route() const { return *route_; }

  // Initial localization of `image` (8-bit gray or BGR of the route camera's size) over the
  // whole route; does not change the navigator's state.
  StatusOr<InitialLocalization> Localize(const cv::Mat& image);
  // Starts (or restarts) at a known pair (I_P, I_N) = (prev, prev + 1) instead of localizing.
  Status StartAt(int prev);

  // One frame: `t` s (monotonic, any origin), `odometry` when the robot reports it. The first
  // frame runs initial localization (unless StartAt was called). After kEnd or kFailed every
  // further step returns the same state with zero velocities. InvalidArgument for an image of
  // the wrong size or type (the state is unchanged).
  StatusOr<NavStep> Step(const cv::Mat& image, double t, const std::optional<Pose2>& odometry = std::nullopt);

  int key_switches() const;
  int relocalizations() const;
  const std::optional<InitialLocalization>& first_localization() const;

 private:
  struct Impl;
  Navigator(std::shared_ptr<const NavRoute> route, const NavigatorOptions& options);

  std::shared_ptr<const NavRoute> route_;
  NavigatorOptions options_;
  std::unique_ptr<Impl> impl_;

 public:
  Navigator(const Navigator&) = delete;
  Navigator& operator=(const Navigator&) = delete;
};

}  // namespace vmap
