// The operation side of a navigation run, for `navd run` (issue 6 brings the localization and
// control that produce the wanted velocities). Between the navigation loop and the robot stand:
//   - the safety supervisor (safety.h): every command is filtered, every stop logged once;
//   - the operator's commands from the socket (operator_socket.h): pause, resume, stop, run;
//   - SIGINT/SIGTERM;
//   - the status `navd status` shows, published after every step.
// Per cycle the loop calls OnFrame when a frame arrived, OnLocalizationFailed / OnEndOfRoute
// when they happen, then Step(now, v, omega) and obeys its answer; Finish() at the end stops the
// robot. Holds (pause, camera timeout, obstacle, stall, STOP button) keep the run alive with the
// robot stopped until resume (or, for obstacles, a clear way); an operator stop, a signal, the
// end of the route, a failed localization, a robot fault or an error end it.
// Times are seconds on the caller's monotonic clock.
// Thread safety: one thread (the navigation loop) owns a DriveGuard; the mailbox is the only
// thing shared with the socket thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "libmap/daemon/log.h"
#include "libmap/daemon/operator_socket.h"
#include "libmap/daemon/safety.h"
#include "libmap/robot/robot.h"

namespace vmap {

struct DriveStep {
  double v = 0.0;        // sent to the robot, m/s
  double omega = 0.0;    // sent to the robot, rad/s
  bool holding = false;  // the robot is held still (pause or a safety stop)
  bool end = false;      // the run is over: call Finish
  StopReason end_reason = StopReason::kNone;
  std::optional<std::string> run_route;  // the operator asked to run this route
  std::vector<StopEvent> stops;          // stops the supervisor made in this cycle (logged)
};

class DriveGuard {
 public:
  // `robot` must outlive the guard; `mailbox` and `signal` may be null.
  DriveGuard(SafetyOptions safety, Robot& robot, LogFn log, OperatorMailbox* mailbox,
             const std::atomic<int>* signal);

  // A run of `route` begins: latched stops are cleared (not a signal), state "running".
  void Start(double now, const std::string& route);
  void OnFrame(double now) { supervisor_.OnFrame(now); }
  void OnLocalizationFailed(double now, const std::string& detail);
  void OnEndOfRoute(double now) { supervisor_.OnEndOfRoute(now); }
  // The loop cannot go on (a broken camera, a log that cannot be written): ends the run.
  void OnError(double now, const std::string& error) { supervisor_.OnError(now, error); }
  // Ends the run for `reason` although that stop alone only holds the robot (the camera stayed
  // silent for much longer than its timeout): the next Step ends with it.
  void EndFor(StopReason reason) {
    if (end_reason_ == StopReason::kNone) end_reason_ = reason;
  }
  // I_P and I_N for the status.
  void SetKeys(std::optional<int64_t> prev_key, std::optional<int64_t> next_key);

  // One control cycle with the loop's wanted velocities.
  DriveStep Step(double now, double v, double omega);

  // Stops the robot (zero velocities, motors disabled) and publishes the final state: "idle"
  // after a normal end, "stopped" after a failure or an operator stop, "error" when the robot
  // could not be stopped (the returned Status says why).
  Status Finish(double now);

  const SafetySupervisor& supervisor() const { return supervisor_; }
  const NavdStatus& status() const { return status_; }

 private:
  void Publish();

  SafetySupervisor supervisor_;
  Robot& robot_;
  const LogFn log_;
  OperatorMailbox* const mailbox_;
  const std::atomic<int>* const signal_;
  bool signalled_ = false;
  StopReason end_reason_ = StopReason::kNone;
  NavdStatus status_;
};

// True for the stop reasons that end a run (the others hold the robot until resume).
bool StopEndsRun(StopReason reason);

}  // namespace vmap
