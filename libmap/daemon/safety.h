// The safety supervisor of navd: pure logic that decides when the robot must stop or slow down,
// fed with timestamps by the loop that owns it (no clock, no threads, no I/O inside), so every
// rule is testable with synthetic times. Stop conditions (issue 7):
//   - the camera delivered no frame for camera_timeout_s
//   - localization was lost and recovery failed (reported by the navigation loop)
//   - a front sonar range under stop_distance_m (an obstacle hold, released when the way has
//     been clear for obstacle_clear_s); between stop_distance_m and slow_distance_m the forward
//     speed is scaled down linearly to slow_min_scale
//   - the robot reports a wheel stall or the STOP button, or its driver fails
//   - SIGINT/SIGTERM
//   - the operator (stop or pause)
// Every stop is latched (except the obstacle hold) until Resume(), and recorded once as a
// StopEvent with its reason; the caller logs TakeEvents() and sends zero velocities.
// Times are seconds on one monotonic clock of the caller's choice; distances metres.
// Thread safety: not thread safe; one thread (the navigation or recording loop) owns it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/robot/robot.h"

namespace vmap {

enum class StopReason {
  kNone = 0,
  kCameraTimeout,
  kLocalizationFailed,
  kObstacle,
  kStall,
  kStopButton,
  kRobotFault,
  kSignal,
  kOperatorStop,
  kOperatorPause,
  kEndOfRoute,
  kError,
};

// "camera_timeout", "localization_failed", "obstacle", "stall", "stop_button", "robot_fault",
// "signal", "operator_stop", "operator_pause", "end_of_route", "error"; "" for kNone.
const char* StopReasonName(StopReason reason);

struct SafetyOptions {
  double camera_timeout_s = 0.2;  // no frame for this long: stop
  double stop_distance_m = 0.35;  // front sonar under this: stop (hold)
  double slow_distance_m = 0.8;   // front sonar under this: slow down; >= stop_distance_m
  double slow_min_scale = 0.25;   // forward speed scale at stop_distance_m (1 at slow_distance_m)
  double obstacle_clear_s = 1.0;  // the way must be clear this long before an obstacle hold ends
  // Sonar discs that look ahead (0 = left ... 7 = right); the side discs 0 and 7 see walls.
  std::vector<int> front_sonars = {1, 2, 3, 4, 5, 6};
  bool stop_on_stall = true;
  // A robot state older than this is itself a fault (the driver normally reports its own).
  double robot_timeout_s = 1.0;

  // InvalidArgument naming the first bad field.
  Status Validate() const;
};

struct StopEvent {
  double time = 0.0;
  StopReason reason = StopReason::kNone;
  std::string detail;  // e.g. "no camera frame for 0.25 s (limit 0.2 s)"
  // "stop: camera_timeout: no camera frame for 0.25 s (limit 0.2 s)".
  std::string ToString() const;
};

// What the supervisor allows at a given time.
struct SafetyVerdict {
  bool stop = false;                      // send zero velocities (and keep them)
  StopReason reason = StopReason::kNone;  // the first active stop, when stop
  double speed_scale = 1.0;               // 0 when stopped, (0, 1) in the slow band, 1 otherwise
  double nearest_front_m = 0;             // nearest front sonar range seen last, m (5 m = no echo)
};

class SafetySupervisor {
 public:
  // `options` must be valid (checked by the caller with Validate()).
  explicit SafetySupervisor(SafetyOptions options);

  // The loop starts watching at `now` (the camera timeout counts from here until a frame).
  void Start(double now);

  // Inputs, each with the time it happened.
  void OnFrame(double now);
  void OnRobotState(double now, const RobotState& state);
  void OnRobotError(double now, const std::string& error);
  // The navigation loop gave up: localization lost and recovery failed.
  void OnLocalizationFailed(double now, const std::string& detail);
  void OnSignal(double now, int signal_number);
  void OnOperatorStop(double now);
  void OnOperatorPause(double now);
  void OnEndOfRoute(double now);
  void OnError(double now, const std::string& error);

  // Clears the latched stops (operator resume or a new run); conditions that still hold (a stale
  // camera, a pressed STOP button) stop again at the next Check. A signal is never cleared.
  void Resume(double now);

  // Evaluates the time-based rules at `now` and returns what is allowed.
  SafetyVerdict Check(double now);
  // The command to send at `now`: zero when a latched stop is active; during an obstacle hold
  // only backing away and turning (v <= 0) pass; in the slow band the forward speed is scaled
  // (omega is kept so the robot can still steer).
  struct Command {
    double v = 0.0;
    double omega = 0.0;
  };
  Command Filter(double now, double v, double omega);

  const SafetyOptions& options() const { return options_; }
  bool stopped() const { return !latched_.empty() || obstacle_hold_; }
  // The most recent stop (the "last stop reason" of `navd status`); nullopt before any.
  const std::optional<StopEvent>& last_stop() const { return last_stop_; }
  // Stops recorded since the last call, oldest first, for the log.
  std::vector<StopEvent> TakeEvents();

 private:
  void Latch(double now, StopReason reason, std::string detail);
  bool IsLatched(StopReason reason) const;

  const SafetyOptions options_;
  bool started_ = false;
  double start_time_ = 0.0;
  std::optional<double> last_frame_;
  std::optional<double> last_robot_state_;
  double nearest_front_m_ = kSonarNoEchoMm / 1000.0;
  bool stall_now_ = false;        // the last robot state reported a stall
  bool stop_button_now_ = false;  // ... the STOP button
  int nearest_disc_ = -1;
  bool obstacle_hold_ = false;
  std::optional<double> clear_since_;  // the way has been clear (>= stop distance) since
  bool signalled_ = false;
  std::vector<StopEvent> latched_;  // active latched stops, one per reason
  std::optional<StopEvent> last_stop_;
  std::vector<StopEvent> events_;
};

}  // namespace vmap
