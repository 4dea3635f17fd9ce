// `navd run` with a robot (issue 7 around the Navigator of issue 6): a taught route of a map is
// repeated with a real (or dry-run) robot and a camera. Per camera frame the loop
//   1. reads the robot's odometry and steps the Navigator (localization, key switching, the
//      visual servoing law, lost / relocalize / fail),
//   2. hands the wanted (v, omega) to the DriveGuard, which filters it through the safety
//      supervisor (camera timeout, sonar slow-down and stop, stall, STOP button, robot fault),
//      the operator's pause / resume / stop / run ROUTE and SIGINT/SIGTERM, and sends it,
//   3. appends one line to the run's record in MAP.db.runs/ (run_log.h).
// Between frames the guard is stepped every few tens of milliseconds with the last wanted
// velocities, so every safety rule is looked at even while the camera is silent. The run ends at
// the end of the route (success), when localization failed, the robot or the camera failed,
// the camera stayed silent for camera_lost_s, or on an operator stop, a signal, max_seconds or
// the operator's `run OTHER` (stopped); on every path the robot is stopped (zero velocities,
// motors disabled) before the function returns.
//
// RunNavCommand is everything `navd run --robot URL --camera URL` does after parsing: it loads
// the route (refusing a calibration that is not the map's camera), opens the camera, the
// operator socket and the robot, runs, and in serve mode (or without a route) stays up with the
// robot stopped, answering `navd status`, until the operator sends `run ROUTE` or a signal comes.
// Times are seconds on the steady clock since the run started.
// Thread safety: runs in the caller's thread; `signal` may be set from a signal handler; the
// operator socket has its own thread (operator_socket.h).
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "libmap/camera/frame_source.h"
#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/daemon/config.h"
#include "libmap/daemon/drive_guard.h"
#include "libmap/daemon/log.h"
#include "libmap/daemon/robot_factory.h"
#include "libmap/daemon/safety.h"
#include "libmap/navigation/nav_route.h"
#include "libmap/navigation/navigator.h"
#include "libmap/robot/robot.h"

namespace vmap {

struct NavRunOptions {
  std::filesystem::path map_path;  // the run record goes to MAP.db.runs/
  NavigatorOptions navigator;
  double camera_lost_s = 3.0;          // no frame for this long ends the run (failed)
  double max_seconds = 0.0;            // 0 = no limit
  double first_frame_timeout_s = 5.0;  // the camera must deliver its first frame within this
  bool write_log = true;               // false: no run record (tests of the loop alone)

  Status Validate() const;
};

// What the loop did with one camera frame, for a progress display.
struct NavRunFrame {
  double t = 0.0;                             // s since the run started
  int64_t frame = 0;                          // 0, 1, 2 ... frames of this run
  NavStep step;                               // the Navigator's answer
  DriveStep drive;                            // what was sent
  std::optional<int64_t> prev_key, next_key;  // key image ids of I_P, I_N
  Pose2 odometry;
};
using NavRunProgressFn = std::function<void(const NavRunFrame& frame)>;

struct NavRunResult {
  std::string route;
  std::string result;  // "success", "failed" or "stopped" (the run record's end line)
  // What ended it: a StopReasonName ("end_of_route", "localization_failed", "robot_fault",
  // "operator_stop", "signal", "error", "camera_timeout"), or "max_seconds", "operator_run".
  std::string reason;
  std::string detail;                     // human words for the reason
  std::optional<std::string> next_route;  // the operator asked to run this route next
  int64_t frames = 0;
  double seconds = 0.0;
  double distance_m = 0.0;  // odometry path length
  int key_switches = 0;
  int relocalizations = 0;
  int64_t commands = 0;          // velocity commands handed to the robot
  double command_rate_hz = 0.0;  // commands per second of run time
  double processing_ms_median = 0.0;
  double processing_ms_p95 = 0.0;
  std::vector<StopEvent> stops;    // every stop the supervisor made, in order
  std::filesystem::path log_path;  // the run record (empty without one)
  bool robot_stopped = true;       // false when stopping the robot at the end failed
};

// One run of `route` with an open robot and camera through `guard` (which owns the safety
// supervisor, the mailbox and the signal). Errors before the robot moved (bad options, a camera
// of another size than the route's, no first frame, a run record that cannot be created) are
// returned; everything after the first frame ends in a result, the robot stopped.
StatusOr<NavRunResult> RunNavigation(const NavRunOptions& options,
                                     std::shared_ptr<const NavRoute> route, Robot& robot,
                                     FrameSource& camera, DriveGuard& guard, const LogFn& log,
                                     const NavRunProgressFn& progress = {});

struct NavCommandResult {
  std::vector<NavRunResult> runs;  // in order; several when the operator asked for more
  bool signalled = false;          // ended by SIGINT/SIGTERM
};

// Everything `navd run --robot URL --camera URL` does after parsing (see the top of this file).
// Errors that come before any run (no map, an unknown route, a calibration or camera that does not
// match the map's camera, a camera or robot that does not open, a live operator socket in serve
// mode) are returned and leave the robot untouched or stopped; a route the operator asks for
// later that cannot be loaded is logged and skipped.
// `robot_options` supplies the sim hook and the log; the robot's limits and VEL2 choice come from
// `config`.
StatusOr<NavCommandResult> RunNavCommand(const NavdConfig& config,
                                         const CameraOptions& camera_options,
                                         const RobotFactoryOptions& robot_options,
                                         const std::atomic<int>* signal, const LogFn& log,
                                         const NavRunProgressFn& progress = {});

}  // namespace vmap
