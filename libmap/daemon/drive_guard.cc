#include "libmap/daemon/drive_guard.h"

namespace vmap {

bool StopEndsRun(StopReason reason) {
  switch (reason) {
    case StopReason::kLocalizationFailed:
    case StopReason::kRobotFault:
    case StopReason::kSignal:
    case StopReason::kOperatorStop:
    case StopReason::kEndOfRoute:
    case StopReason::kError:
      return true;
    default:
      return false;
  }
}

DriveGuard::DriveGuard(SafetyOptions safety, Robot& robot, LogFn log, OperatorMailbox* mailbox,
                       const std::atomic<int>* signal)
    : supervisor_(std::move(safety)),
      robot_(robot),
      log_(std::move(log)),
      mailbox_(mailbox),
      signal_(signal) {}

void DriveGuard::Start(double now, const std::string& route) {
  supervisor_.Start(now);
  supervisor_.Resume(now);
  end_reason_ = StopReason::kNone;
  status_.state = "running";
  status_.route = route;
  status_.prev_key.reset();
  status_.next_key.reset();
  Log(log_, LogLevel::kInfo, "run: route '" + route + "' on " + robot_.Name());
  Publish();
}

void DriveGuard::OnLocalizationFailed(double now, const std::string& detail) {
  supervisor_.OnLocalizationFailed(now, detail);
}

void DriveGuard::SetKeys(std::optional<int64_t> prev_key, std::optional<int64_t> next_key) {
  status_.prev_key = prev_key;
  status_.next_key = next_key;
}

DriveStep DriveGuard::Step(double now, double v, double omega) {
  DriveStep step;
  if (signal_ && signal_->load() != 0 && !signalled_) {
    signalled_ = true;
    supervisor_.OnSignal(now, signal_->load());
  }
  if (mailbox_) {
    while (auto request = mailbox_->commands().TryPop()) {
      switch (request->command) {
        case OperatorRequest::Command::kPause:
          supervisor_.OnOperatorPause(now);
          break;
        case OperatorRequest::Command::kResume:
          if (supervisor_.stopped()) Log(log_, LogLevel::kInfo, "run: resumed by the operator");
          supervisor_.Resume(now);
          break;
        case OperatorRequest::Command::kStop:
          supervisor_.OnOperatorStop(now);
          break;
        case OperatorRequest::Command::kRun:
          step.run_route = request->route;
          break;
        case OperatorRequest::Command::kStatus:
          break;
      }
    }
  }
  auto state = robot_.Read();
  if (state.ok()) {
    supervisor_.OnRobotState(now, *state);
    status_.battery_volts = state->battery_volts;
  } else {
    supervisor_.OnRobotError(now, state.status().ToString());
  }
  SafetySupervisor::Command cmd = supervisor_.Filter(now, v, omega);
  for (const StopEvent& e : supervisor_.TakeEvents()) {
    Log(log_,
        StopEndsRun(e.reason) && e.reason != StopReason::kEndOfRoute ? LogLevel::kError
                                                                     : LogLevel::kWarn,
        e.ToString());
    if (StopEndsRun(e.reason) && end_reason_ == StopReason::kNone) end_reason_ = e.reason;
    step.stops.push_back(e);
  }
  if (end_reason_ != StopReason::kNone) cmd = {0.0, 0.0};
  if (const Status s = robot_.SetVelocity(cmd.v, cmd.omega); !s.ok()) {
    supervisor_.OnRobotError(now, s.ToString());
    for (const StopEvent& e : supervisor_.TakeEvents()) {
      Log(log_, LogLevel::kError, e.ToString());
      if (end_reason_ == StopReason::kNone) end_reason_ = e.reason;
      step.stops.push_back(e);
    }
    cmd = {0.0, 0.0};
  }
  step.v = cmd.v;
  step.omega = cmd.omega;
  step.holding = supervisor_.stopped();
  step.end = end_reason_ != StopReason::kNone;
  step.end_reason = end_reason_;
  status_.v = cmd.v;
  status_.omega = cmd.omega;
  if (const auto& last = supervisor_.last_stop()) {
    status_.last_stop_reason = StopReasonName(last->reason);
    status_.last_stop_detail = last->detail;
  }
  if (!step.end) {
    const SafetyVerdict verdict = supervisor_.Check(now);
    status_.state = !verdict.stop                                  ? "running"
                    : verdict.reason == StopReason::kOperatorPause ? "paused"
                                                                   : "stopped";
  }
  Publish();
  return step;
}

Status DriveGuard::Finish(double) {
  const Status stopped = robot_.Stop();
  status_.v = status_.omega = 0.0;
  if (!stopped.ok()) {
    status_.state = "error";
    Log(log_, LogLevel::kError, "run: could not stop the robot: " + stopped.ToString());
  } else {
    status_.state = end_reason_ == StopReason::kNone || end_reason_ == StopReason::kEndOfRoute
                        ? "idle"
                        : "stopped";
    Log(log_, LogLevel::kInfo,
        "run: ended (" +
            std::string(end_reason_ == StopReason::kNone ? "by the loop"
                                                         : StopReasonName(end_reason_)) +
            "), robot stopped");
  }
  Publish();
  return stopped;
}

void DriveGuard::Publish() {
  if (mailbox_) mailbox_->Publish(status_);
}

}  // namespace vmap
