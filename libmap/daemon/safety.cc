#include "libmap/daemon/safety.h"

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>

namespace vmap {
namespace {

std::string Fmt(const char* format, double a, double b = 0.0) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), format, a, b);
  return buf;
}

}  // namespace

const char* StopReasonName(StopReason reason) {
  switch (reason) {
    case StopReason::kNone:
      return "";
    case StopReason::kCameraTimeout:
      return "camera_timeout";
    case StopReason::kLocalizationFailed:
      return "localization_failed";
    case StopReason::kObstacle:
      return "obstacle";
    case StopReason::kStall:
      return "stall";
    case StopReason::kStopButton:
      return "stop_button";
    case StopReason::kRobotFault:
      return "robot_fault";
    case StopReason::kSignal:
      return "signal";
    case StopReason::kOperatorStop:
      return "operator_stop";
    case StopReason::kOperatorPause:
      return "operator_pause";
    case StopReason::kEndOfRoute:
      return "end_of_route";
    case StopReason::kError:
      return "error";
  }
  return "unknown";
}

std::string StopEvent::ToString() const {
  return std::string("stop: ") + StopReasonName(reason) + (detail.empty() ? "" : ": " + detail);
}

Status SafetyOptions::Validate() const {
  if (!(camera_timeout_s > 0 && camera_timeout_s <= 10))
    return InvalidArgument("camera timeout must be in (0, 10] s");
  if (!(stop_distance_m >= 0 && stop_distance_m < 5))
    return InvalidArgument("stop distance must be in [0, 5) m");
  if (!(slow_distance_m >= stop_distance_m && slow_distance_m <= 5)) {
    return InvalidArgument("slow distance must be at least the stop distance and at most 5 m");
  }
  if (!(slow_min_scale > 0 && slow_min_scale <= 1))
    return InvalidArgument("slow-down scale must be in (0, 1]");
  if (!(obstacle_clear_s >= 0 && obstacle_clear_s <= 60))
    return InvalidArgument("obstacle clear time must be in [0, 60] s");
  if (!(robot_timeout_s > 0 && robot_timeout_s <= 10))
    return InvalidArgument("robot timeout must be in (0, 10] s");
  for (int disc : front_sonars) {
    if (disc < 0 || disc >= kFrontSonars) return InvalidArgument("front sonar discs are 0..7");
  }
  return Status::Ok();
}

SafetySupervisor::SafetySupervisor(SafetyOptions options) : options_(std::move(options)) {}

void SafetySupervisor::Start(double now) {
  started_ = true;
  start_time_ = now;
}

bool SafetySupervisor::IsLatched(StopReason reason) const {
  return std::any_of(latched_.begin(), latched_.end(),
                     [&](const StopEvent& e) { return e.reason == reason; });
}

void SafetySupervisor::Latch(double now, StopReason reason, std::string detail) {
  if (IsLatched(reason)) return;
  StopEvent e{now, reason, std::move(detail)};
  latched_.push_back(e);
  last_stop_ = e;
  events_.push_back(std::move(e));
}

void SafetySupervisor::OnFrame(double now) { last_frame_ = now; }

void SafetySupervisor::OnRobotState(double now, const RobotState& state) {
  last_robot_state_ = now;
  stall_now_ = state.left_stall || state.right_stall;
  stop_button_now_ = state.stop_button;
  if (stop_button_now_) Latch(now, StopReason::kStopButton, "the robot's STOP button is pressed");
  if (stall_now_ && options_.stop_on_stall) {
    Latch(now, StopReason::kStall,
          std::string("wheel stall (") +
              (state.left_stall && state.right_stall ? "both wheels"
               : state.left_stall                    ? "left wheel"
                                                     : "right wheel") +
              ")");
  }
  int nearest_mm = kSonarNoEchoMm;
  int disc = -1;
  for (int d : options_.front_sonars) {
    const int mm = state.sonar_mm[d];
    if (mm > 0 && mm < nearest_mm) {  // 0 = no reading yet on some firmware
      nearest_mm = mm;
      disc = d;
    }
  }
  nearest_front_m_ = nearest_mm / 1000.0;
  nearest_disc_ = disc;
  if (nearest_front_m_ < options_.stop_distance_m) {
    clear_since_.reset();
    if (!obstacle_hold_) {
      obstacle_hold_ = true;
      StopEvent e{
          now, StopReason::kObstacle,
          Fmt("obstacle %.2f m ahead (limit %.2f m)", nearest_front_m_, options_.stop_distance_m) +
              " on sonar " + std::to_string(disc)};
      last_stop_ = e;
      events_.push_back(std::move(e));
    }
  } else if (!clear_since_) {
    clear_since_ = now;
  }
}

void SafetySupervisor::OnRobotError(double now, const std::string& error) {
  Latch(now, StopReason::kRobotFault, error);
}
void SafetySupervisor::OnLocalizationFailed(double now, const std::string& detail) {
  Latch(now, StopReason::kLocalizationFailed,
        detail.empty() ? "localization lost and recovery failed" : detail);
}
void SafetySupervisor::OnSignal(double now, int signal_number) {
  signalled_ = true;
  const char* name = signal_number == SIGINT    ? "SIGINT"
                     : signal_number == SIGTERM ? "SIGTERM"
                                                : nullptr;
  Latch(
      now, StopReason::kSignal,
      name ? std::string("received ") + name : "received signal " + std::to_string(signal_number));
}
void SafetySupervisor::OnOperatorStop(double now) {
  Latch(now, StopReason::kOperatorStop, "the operator said stop");
}
void SafetySupervisor::OnOperatorPause(double now) {
  Latch(now, StopReason::kOperatorPause, "paused by the operator");
}
void SafetySupervisor::OnEndOfRoute(double now) {
  Latch(now, StopReason::kEndOfRoute, "the route is complete");
}
void SafetySupervisor::OnError(double now, const std::string& error) {
  Latch(now, StopReason::kError, error);
}

void SafetySupervisor::Resume(double now) {
  std::erase_if(latched_, [&](const StopEvent& e) {
    return !(signalled_ && e.reason == StopReason::kSignal);
  });
  // The camera and robot timeouts count again from the resume (a paused loop may not grab).
  start_time_ = now;
  last_frame_ = now;
  if (last_robot_state_) last_robot_state_ = std::max(*last_robot_state_, now);
}

SafetyVerdict SafetySupervisor::Check(double now) {
  if (!started_) Start(now);
  const double since_frame = now - last_frame_.value_or(start_time_);
  if (since_frame > options_.camera_timeout_s) {
    Latch(now, StopReason::kCameraTimeout,
          Fmt("no camera frame for %.3f s (limit %.3f s)", since_frame, options_.camera_timeout_s));
  }
  const double since_state = now - last_robot_state_.value_or(start_time_);
  if (since_state > options_.robot_timeout_s) {
    Latch(now, StopReason::kRobotFault,
          Fmt("no robot state for %.3f s (limit %.3f s)", since_state, options_.robot_timeout_s));
  }
  if (stop_button_now_) Latch(now, StopReason::kStopButton, "the robot's STOP button is pressed");
  if (stall_now_ && options_.stop_on_stall) Latch(now, StopReason::kStall, "wheel stall");
  if (obstacle_hold_ && clear_since_ && now - *clear_since_ >= options_.obstacle_clear_s)
    obstacle_hold_ = false;

  SafetyVerdict v;
  v.nearest_front_m = nearest_front_m_;
  if (!latched_.empty()) {
    v.stop = true;
    v.reason = latched_.front().reason;
    v.speed_scale = 0.0;
    return v;
  }
  if (obstacle_hold_) {
    v.stop = true;
    v.reason = StopReason::kObstacle;
    v.speed_scale = 0.0;
    return v;
  }
  if (nearest_front_m_ < options_.slow_distance_m &&
      options_.slow_distance_m > options_.stop_distance_m) {
    const double f = (nearest_front_m_ - options_.stop_distance_m) /
                     (options_.slow_distance_m - options_.stop_distance_m);
    v.speed_scale =
        options_.slow_min_scale + (1.0 - options_.slow_min_scale) * std::clamp(f, 0.0, 1.0);
  }
  return v;
}

SafetySupervisor::Command SafetySupervisor::Filter(double now, double v, double omega) {
  const SafetyVerdict verdict = Check(now);
  if (!latched_.empty()) return {0.0, 0.0};
  if (verdict.stop) return {std::min(v, 0.0), v <= 0 ? omega : 0.0};  // obstacle hold
  return {v > 0 ? v * verdict.speed_scale : v, omega};
}

std::vector<StopEvent> SafetySupervisor::TakeEvents() {
  std::vector<StopEvent> out;
  out.swap(events_);
  return out;
}

}  // namespace vmap
