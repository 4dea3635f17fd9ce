// The one robot interface of vmap. The simulated Pioneer (libmap/sim) and the real Pioneer 3-DX
// ARCOS driver (libmap/robot/arcos) both implement it, so navigation code never knows which one
// it drives. Units: metres, radians, seconds; angles counter-clockwise; the odometry frame is the
// robot's own (x forward at connect time). Thread safety: one thread drives a Robot.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "libmap/core/status.h"
#include "libmap/core/types.h"

namespace vmap {

// Pioneer 3-DX front sonar ring: discs 0..7, left (+90 deg) to right (-90 deg).
inline constexpr int kFrontSonars = 8;
inline constexpr int kSonarNoEchoMm = 5000;

struct RobotState {
  double time = 0.0;          // seconds since the robot was connected (robot or sim clock)
  Pose2 odometry;             // integrated wheel odometry, metres / radians
  double v = 0.0;             // measured forward velocity, m/s
  double omega = 0.0;         // measured rotational velocity, rad/s
  std::array<int, kFrontSonars> sonar_mm{};  // latest range per front disc, mm; kSonarNoEchoMm = none
  bool left_stall = false;
  bool right_stall = false;
  bool motors_enabled = false;
  bool stop_button = false;   // the red STOP button (or the sim's emergency stop) is pressed
  double battery_volts = 0.0;
};

// Limits applied to every velocity command (Pioneer 3-DX defaults, ARCOS.md section 9 with the
// margins ARIA uses for indoor driving).
struct RobotLimits {
  double max_v = 0.75;            // m/s
  double max_omega = 1.745;       // rad/s (100 deg/s)
  double max_accel = 0.3;         // m/s^2
  double max_decel = 0.3;         // m/s^2
  double max_omega_accel = 1.745; // rad/s^2
};

class Robot {
 public:
  virtual ~Robot() = default;

  // A short human name: "sim", "arcos:/dev/ttyS0 (Pioneer p3dx-sh)", ...
  virtual std::string Name() const = 0;

  // Commands forward velocity v (m/s) and rotational velocity omega (rad/s). The robot clamps
  // to its limits and ramps with its accelerations. Fails when the robot is not connected.
  virtual Status SetVelocity(double v, double omega) = 0;

  // The latest state the robot reported.
  virtual StatusOr<RobotState> Read() = 0;

  // Zero velocities and disable the motors. Safe to call repeatedly and after errors.
  virtual Status Stop() = 0;
};

}  // namespace vmap
