// The safety supervisor with synthetic timestamps: every stop condition, its reason and detail,
// the slow-down band, latching and resume.
#include "libmap/daemon/safety.h"

#include <gtest/gtest.h>

#include <csignal>

namespace vmap {
namespace {

RobotState Clear() {
  RobotState s;
  s.sonar_mm.fill(kSonarNoEchoMm);
  return s;
}
RobotState WithFront(int mm, int disc = 3) {
  RobotState s = Clear();
  s.sonar_mm[disc] = mm;
  return s;
}

// A supervisor fed every 50 ms with a frame and a clear robot state up to `until`.
class SafetyTest : public ::testing::Test {
 protected:
  SafetyTest() : supervisor_(SafetyOptions{}) { supervisor_.Start(0.0); }
  void Healthy(double from, double until, const RobotState& state = Clear()) {
    for (double t = from; t <= until + 1e-9; t += 0.05) {
      supervisor_.OnFrame(t);
      supervisor_.OnRobotState(t, state);
    }
  }
  SafetySupervisor supervisor_;
};

TEST_F(SafetyTest, HealthyLoopDrivesAtFullSpeed) {
  Healthy(0.0, 1.0);
  const SafetyVerdict v = supervisor_.Check(1.0);
  EXPECT_FALSE(v.stop);
  EXPECT_DOUBLE_EQ(v.speed_scale, 1.0);
  const auto c = supervisor_.Filter(1.0, 0.3, 0.1);
  EXPECT_DOUBLE_EQ(c.v, 0.3);
  EXPECT_DOUBLE_EQ(c.omega, 0.1);
  EXPECT_FALSE(supervisor_.last_stop().has_value());
  EXPECT_TRUE(supervisor_.TakeEvents().empty());
}

TEST_F(SafetyTest, CameraSilentFor200msStops) {
  Healthy(0.0, 1.0);
  supervisor_.OnRobotState(1.15, Clear());
  EXPECT_FALSE(supervisor_.Check(1.19).stop);  // 190 ms since the last frame
  const SafetyVerdict v = supervisor_.Check(1.21);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::kCameraTimeout);
  const auto c = supervisor_.Filter(1.21, 0.3, 0.2);
  EXPECT_EQ(c.v, 0.0);
  EXPECT_EQ(c.omega, 0.0);
  auto events = supervisor_.TakeEvents();
  ASSERT_EQ(events.size(), 1u);  // logged once, however often it is checked
  EXPECT_EQ(events[0].reason, StopReason::kCameraTimeout);
  EXPECT_DOUBLE_EQ(events[0].time, 1.21);
  EXPECT_EQ(events[0].ToString(),
            "stop: camera_timeout: no camera frame for 0.210 s (limit 0.200 s)");
  // Latched: a new frame does not restart the robot by itself.
  supervisor_.OnFrame(1.3);
  EXPECT_TRUE(supervisor_.Check(1.3).stop);
  supervisor_.Resume(1.3);
  EXPECT_FALSE(supervisor_.Check(1.35).stop);
}

TEST_F(SafetyTest, CameraTimeoutIsConfigurableAndCountsFromStart) {
  SafetyOptions o;
  o.camera_timeout_s = 0.5;
  SafetySupervisor s(o);
  s.Start(10.0);
  s.OnRobotState(10.3, Clear());
  EXPECT_FALSE(s.Check(10.45).stop);  // no frame yet, but only 450 ms since start
  EXPECT_EQ(s.Check(10.55).reason, StopReason::kCameraTimeout);
}

TEST_F(SafetyTest, LocalizationFailureStops) {
  Healthy(0.0, 0.5);
  supervisor_.OnLocalizationFailed(0.5, "");
  const SafetyVerdict v = supervisor_.Check(0.5);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::kLocalizationFailed);
  EXPECT_EQ(supervisor_.last_stop()->ToString(),
            "stop: localization_failed: localization lost and recovery failed");
}

TEST_F(SafetyTest, ObstacleStopsAndSlowDownBandScalesForwardSpeed) {
  // Defaults: stop under 0.35 m, slow under 0.8 m down to 25 % at 0.35 m.
  Healthy(0.0, 0.2, WithFront(800));
  EXPECT_DOUBLE_EQ(supervisor_.Check(0.2).speed_scale, 1.0);
  Healthy(0.25, 0.3, WithFront(575));  // half way through the band
  SafetyVerdict v = supervisor_.Check(0.3);
  EXPECT_FALSE(v.stop);
  EXPECT_NEAR(v.speed_scale, 0.625, 1e-9);
  EXPECT_NEAR(v.nearest_front_m, 0.575, 1e-9);
  auto c = supervisor_.Filter(0.3, 0.4, 0.2);
  EXPECT_NEAR(c.v, 0.25, 1e-9);
  EXPECT_DOUBLE_EQ(c.omega, 0.2);
  // Reverse is never slowed by the front sonars.
  EXPECT_DOUBLE_EQ(supervisor_.Filter(0.3, -0.2, 0).v, -0.2);

  Healthy(0.35, 0.4, WithFront(340, 5));
  v = supervisor_.Check(0.4);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::kObstacle);
  c = supervisor_.Filter(0.4, 0.3, 0.2);
  EXPECT_EQ(c.v, 0.0);
  EXPECT_EQ(c.omega, 0.0);
  // Backing away is allowed during the hold.
  c = supervisor_.Filter(0.4, -0.1, 0.2);
  EXPECT_DOUBLE_EQ(c.v, -0.1);
  auto events = supervisor_.TakeEvents();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].ToString(),
            "stop: obstacle: obstacle 0.34 m ahead (limit 0.35 m) on sonar 5");

  // The hold ends after the way has been clear for 1 s.
  Healthy(0.45, 1.4, WithFront(600));
  EXPECT_TRUE(supervisor_.Check(1.4).stop);
  Healthy(1.45, 1.5, WithFront(600));
  v = supervisor_.Check(1.5);
  EXPECT_FALSE(v.stop);
  EXPECT_LT(v.speed_scale, 1.0);
}

TEST_F(SafetyTest, SideSonarsAndEmptyReadingsAreIgnored) {
  RobotState s = Clear();
  s.sonar_mm[0] = 100;  // a wall at the left
  s.sonar_mm[7] = 100;
  s.sonar_mm[3] = 0;  // no reading yet
  Healthy(0.0, 0.5, s);
  EXPECT_FALSE(supervisor_.Check(0.5).stop);
  EXPECT_DOUBLE_EQ(supervisor_.Check(0.5).speed_scale, 1.0);
}

TEST_F(SafetyTest, StallAndStopButtonStopAndStayWhileActive) {
  RobotState stalled = Clear();
  stalled.left_stall = true;
  Healthy(0.0, 0.1);
  Healthy(0.15, 0.15, stalled);
  EXPECT_EQ(supervisor_.Check(0.15).reason, StopReason::kStall);
  EXPECT_EQ(supervisor_.last_stop()->detail, "wheel stall (left wheel)");
  supervisor_.Resume(0.2);
  EXPECT_TRUE(supervisor_.Check(0.2).stop);  // still stalled: stops again
  Healthy(0.25, 0.3);
  supervisor_.Resume(0.3);
  EXPECT_FALSE(supervisor_.Check(0.3).stop);

  RobotState button = Clear();
  button.stop_button = true;
  Healthy(0.35, 0.35, button);
  EXPECT_EQ(supervisor_.Check(0.35).reason, StopReason::kStopButton);
  auto events = supervisor_.TakeEvents();
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events.front().reason, StopReason::kStall);
  EXPECT_EQ(events.back().ToString(), "stop: stop_button: the robot's STOP button is pressed");
}

TEST_F(SafetyTest, SilentRobotAndDriverErrorsAreFaults) {
  Healthy(0.0, 0.5);
  for (double t = 0.55; t < 1.6; t += 0.05) supervisor_.OnFrame(t);
  EXPECT_FALSE(supervisor_.Check(1.45).stop);
  EXPECT_EQ(supervisor_.Check(1.55).reason, StopReason::kRobotFault);
  SafetySupervisor s{SafetyOptions{}};
  s.Start(0);
  s.OnFrame(0.1);
  s.OnRobotState(0.1, Clear());
  s.OnRobotError(0.1, "IoError: tcp 127.0.0.1:8101: connection closed by the robot");
  EXPECT_EQ(s.Check(0.1).reason, StopReason::kRobotFault);
  EXPECT_EQ(s.last_stop()->ToString(),
            "stop: robot_fault: IoError: tcp 127.0.0.1:8101: connection closed by the robot");
}

TEST_F(SafetyTest, SignalsAndOperatorCommands) {
  Healthy(0.0, 0.2);
  supervisor_.OnOperatorPause(0.2);
  EXPECT_EQ(supervisor_.Check(0.2).reason, StopReason::kOperatorPause);
  supervisor_.Resume(0.25);
  Healthy(0.25, 0.3);
  EXPECT_FALSE(supervisor_.Check(0.3).stop);
  supervisor_.OnOperatorStop(0.3);
  EXPECT_EQ(supervisor_.Check(0.3).reason, StopReason::kOperatorStop);
  supervisor_.Resume(0.35);
  supervisor_.OnSignal(0.4, SIGTERM);
  EXPECT_EQ(supervisor_.Check(0.4).reason, StopReason::kSignal);
  supervisor_.Resume(0.45);  // a signal is never cleared
  Healthy(0.45, 0.5);
  EXPECT_EQ(supervisor_.Check(0.5).reason, StopReason::kSignal);
  EXPECT_EQ(supervisor_.last_stop()->ToString(), "stop: signal: received SIGTERM");
  auto events = supervisor_.TakeEvents();
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].reason, StopReason::kOperatorPause);
  EXPECT_EQ(events[1].reason, StopReason::kOperatorStop);
  EXPECT_EQ(events[2].reason, StopReason::kSignal);
}

TEST(SafetyOptionsTest, Validate) {
  EXPECT_TRUE(SafetyOptions{}.Validate().ok());
  SafetyOptions o;
  o.slow_distance_m = 0.2;  // under the stop distance
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.camera_timeout_s = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.front_sonars = {8};
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace vmap
