// DriveGuard with a scripted robot and synthetic times: commands filtered by safety, operator
// commands from the mailbox, status published, the robot stopped at the end.
#include "libmap/daemon/drive_guard.h"

#include <gtest/gtest.h>

#include <csignal>

namespace vmap {
namespace {

class ScriptedRobot final : public Robot {
 public:
  ScriptedRobot() { state.sonar_mm.fill(kSonarNoEchoMm); }
  std::string Name() const override { return "scripted"; }
  Status SetVelocity(double v, double omega) override {
    commands.push_back({v, omega});
    return set_error;
  }
  StatusOr<RobotState> Read() override {
    if (!read_error.ok()) return read_error;
    return state;
  }
  Status Stop() override {
    ++stops;
    return Status::Ok();
  }
  RobotState state;
  Status read_error, set_error;
  std::vector<std::pair<double, double>> commands;
  int stops = 0;
};

class DriveGuardTest : public ::testing::Test {
 protected:
  DriveGuardTest() : guard_(SafetyOptions{}, robot_, Collect(), &mailbox_, &signal_) {
    robot_.state.battery_volts = 12.7;
  }
  LogFn Collect() {
    return
        [this](LogLevel l, const std::string& m) { log_.push_back(LogLevelName(l) + (" " + m)); };
  }
  // Frames every 50 ms from `from` to `to`, each followed by a step at (0.3, 0.1).
  DriveStep Drive(double from, double to) {
    DriveStep s;
    for (double t = from; t <= to + 1e-9; t += 0.05) {
      guard_.OnFrame(t);
      s = guard_.Step(t, 0.3, 0.1);
    }
    return s;
  }
  void Send(OperatorRequest::Command c, std::string route = "") {
    ASSERT_EQ(mailbox_.Handle({c, std::move(route)})["ok"], true);
  }

  ScriptedRobot robot_;
  OperatorMailbox mailbox_;
  std::atomic<int> signal_{0};
  std::vector<std::string> log_;
  DriveGuard guard_;
};

TEST_F(DriveGuardTest, DrivesAndPublishesTheStatus) {
  guard_.Start(0.0, "corridor");
  guard_.SetKeys(3, 4);
  const DriveStep s = Drive(0.0, 0.5);
  EXPECT_FALSE(s.end);
  EXPECT_FALSE(s.holding);
  EXPECT_DOUBLE_EQ(s.v, 0.3);
  EXPECT_DOUBLE_EQ(robot_.commands.back().first, 0.3);
  const NavdStatus st = mailbox_.status();
  EXPECT_EQ(st.state, "running");
  EXPECT_EQ(st.route, "corridor");
  EXPECT_EQ(st.prev_key, 3);
  EXPECT_EQ(st.next_key, 4);
  EXPECT_DOUBLE_EQ(st.v, 0.3);
  EXPECT_DOUBLE_EQ(st.omega, 0.1);
  EXPECT_DOUBLE_EQ(st.battery_volts, 12.7);
  EXPECT_EQ(st.last_stop_reason, "");
}

TEST_F(DriveGuardTest, PauseHoldsResumeDrivesStopEnds) {
  guard_.Start(0.0, "r");
  Drive(0.0, 0.2);
  Send(OperatorRequest::Command::kPause);
  DriveStep s = Drive(0.25, 0.4);
  EXPECT_TRUE(s.holding);
  EXPECT_FALSE(s.end);
  EXPECT_EQ(robot_.commands.back(), std::make_pair(0.0, 0.0));
  EXPECT_EQ(mailbox_.status().state, "paused");
  EXPECT_EQ(mailbox_.status().last_stop_reason, "operator_pause");
  Send(OperatorRequest::Command::kResume);
  s = Drive(0.45, 0.5);
  EXPECT_FALSE(s.holding);
  EXPECT_DOUBLE_EQ(robot_.commands.back().first, 0.3);
  Send(OperatorRequest::Command::kRun, "other");
  s = Drive(0.55, 0.55);
  EXPECT_EQ(s.run_route, "other");
  Send(OperatorRequest::Command::kStop);
  s = Drive(0.6, 0.6);
  EXPECT_TRUE(s.end);
  EXPECT_EQ(s.end_reason, StopReason::kOperatorStop);
  EXPECT_EQ(robot_.commands.back(), std::make_pair(0.0, 0.0));
  ASSERT_TRUE(guard_.Finish(0.6).ok());
  EXPECT_EQ(robot_.stops, 1);
  EXPECT_EQ(mailbox_.status().state, "stopped");
  EXPECT_EQ(mailbox_.status().last_stop_reason, "operator_stop");
}

TEST_F(DriveGuardTest, CameraTimeoutHoldsUntilResume) {
  guard_.Start(0.0, "r");
  Drive(0.0, 0.2);
  DriveStep s = guard_.Step(0.45, 0.3, 0.0);  // no frame for 250 ms
  EXPECT_TRUE(s.holding);
  EXPECT_FALSE(s.end);
  EXPECT_EQ(robot_.commands.back(), std::make_pair(0.0, 0.0));
  EXPECT_EQ(mailbox_.status().state, "stopped");
  EXPECT_EQ(mailbox_.status().last_stop_reason, "camera_timeout");
  bool logged = false;
  for (const auto& l : log_) logged = logged || l.find("warn stop: camera_timeout") == 0;
  EXPECT_TRUE(logged);
  s = Drive(0.5, 0.6);  // frames again: still held
  EXPECT_TRUE(s.holding);
  Send(OperatorRequest::Command::kResume);
  s = Drive(0.65, 0.7);
  EXPECT_FALSE(s.holding);
}

TEST_F(DriveGuardTest, FailuresEndTheRun) {
  guard_.Start(0.0, "r");
  Drive(0.0, 0.1);
  guard_.OnLocalizationFailed(0.15, "");
  DriveStep s = Drive(0.15, 0.15);
  EXPECT_TRUE(s.end);
  EXPECT_EQ(s.end_reason, StopReason::kLocalizationFailed);
  EXPECT_EQ(robot_.commands.back(), std::make_pair(0.0, 0.0));
  ASSERT_TRUE(guard_.Finish(0.15).ok());
  EXPECT_EQ(mailbox_.status().state, "stopped");

  guard_.Start(1.0, "r");
  Drive(1.0, 1.1);
  signal_.store(SIGTERM);
  s = Drive(1.15, 1.15);
  EXPECT_TRUE(s.end);
  EXPECT_EQ(s.end_reason, StopReason::kSignal);
}

TEST_F(DriveGuardTest, RobotFaultEndsAndEndOfRouteIsIdle) {
  guard_.Start(0.0, "r");
  Drive(0.0, 0.1);
  robot_.read_error = IoError("tcp 127.0.0.1:8101: the robot is silent");
  DriveStep s = Drive(0.15, 0.15);
  EXPECT_TRUE(s.end);
  EXPECT_EQ(s.end_reason, StopReason::kRobotFault);
  EXPECT_NE(mailbox_.status().last_stop_detail.find("the robot is silent"), std::string::npos);
  robot_.read_error = Status::Ok();

  DriveGuard guard(SafetyOptions{}, robot_, {}, &mailbox_, nullptr);
  guard.Start(0.0, "r");
  guard.OnFrame(0.0);
  guard.Step(0.0, 0.3, 0.0);
  guard.OnEndOfRoute(0.05);
  guard.OnFrame(0.05);
  s = guard.Step(0.05, 0.3, 0.0);
  EXPECT_TRUE(s.end);
  EXPECT_EQ(s.end_reason, StopReason::kEndOfRoute);
  ASSERT_TRUE(guard.Finish(0.05).ok());
  EXPECT_EQ(mailbox_.status().state, "idle");
}

}  // namespace
}  // namespace vmap
