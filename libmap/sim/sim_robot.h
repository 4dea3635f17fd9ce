// The simulated Pioneer 3-DX behind the Robot interface: unicycle kinematics integrated at a
// fixed step (>= 100 Hz) with the shared kinematics of libmap/robot, velocity and acceleration
// limits, wheel-slip and encoder-scale noise (so that odometry drifts from the ground truth),
// collisions with walls (the wheels stall), and the 8 front sonars as ray casts.
//
// Simulated time advances only through Advance(); Read() reports the state at the current
// simulated time. Frames: ground truth is in the world frame; odometry is in the robot's own frame
// (the pose at construction is its origin), as on the real robot.
// Thread safety: one thread drives a SimPioneer. The World must outlive it.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "libmap/robot/robot.h"
#include "libmap/sim/world.h"

namespace vmap::sim {

// Pioneer 3-DX front sonar discs 0..7 (ARCOS.md section 9): x, y in mm, heading in degrees.
struct SonarPose {
  double x_mm, y_mm, heading_deg;
};
inline constexpr std::array<SonarPose, kFrontSonars> kP3dxFrontSonars = {{{69, 136, 90},
                                                                          {114, 119, 50},
                                                                          {148, 78, 30},
                                                                          {166, 27, 10},
                                                                          {166, -27, -10},
                                                                          {148, -78, -30},
                                                                          {114, -119, -50},
                                                                          {69, -136, -90}}};

struct SimPioneerOptions {
  RobotLimits limits;
  double step = 0.01;    // s: integration step (100 Hz)
  double track = 0.33;   // m: wheel separation of a P3-DX
  double radius = 0.25;  // m: collision radius (RobotRadius 250 mm)
  // Odometry error: the encoders' scale is off by a fixed random factor drawn once per robot,
  // common to both wheels in [-scale_error, scale_error] (distance error) plus a per-wheel part
  // in [-differential_error, differential_error] (heading drift, amplified by track / distance);
  // each step's wheel travel also gets zero-mean noise of standard deviation
  // slip_noise * sqrt(|travel| * 1 m) (slip). Defaults give about 1-3 % of the distance driven.
  double scale_error = 0.005;
  double differential_error = 0.0005;
  double slip_noise = 0.0005;
  // Sonar: 5000 mm = no echo; beams are three rays over +-beam_half_angle; echoes from walls hit
  // at more than max_incidence from the normal are lost (specular reflection).
  double sonar_height = 0.2;      // m
  double sonar_max_range = 5.0;   // m
  double beam_half_angle = 0.13;  // rad (about 7.5 deg)
  double max_incidence = 1.2;     // rad (about 70 deg)
  double sonar_noise_mm = 5.0;    // standard deviation
  double battery_volts = 12.8;
  uint64_t seed = 0;
};

class SimPioneer final : public Robot {
 public:
  // The robot starts at `world_from_base` (ground truth); odometry starts at (0, 0, 0).
  SimPioneer(const World& world, const Pose2& world_from_base, SimPioneerOptions options = {});

  std::string Name() const override { return "sim:" + world_.name; }
  Status SetVelocity(double v, double omega) override;
  StatusOr<RobotState> Read() override;
  Status Stop() override;

  // Advances simulated time by `seconds` in fixed steps (a partial last step is carried over).
  void Advance(double seconds);

  double time() const { return time_; }
  const Pose2& ground_truth() const { return truth_; }
  const Pose2& odometry() const { return odometry_; }
  // The wheels stalled on the last step: the robot pushed against an obstacle (it may still turn).
  bool stalled() const { return left_stall_ || right_stall_; }
  // Actual velocities (after limits and ramps).
  double v() const { return v_; }
  double omega() const { return omega_; }
  // The front sonar ranges (mm) at the current time, from the true pose.
  std::array<int, kFrontSonars> Sonar();
  // Presses or releases the simulated red STOP button: while pressed the robot does not move.
  void SetStopButton(bool pressed) { stop_button_ = pressed; }

 private:
  void Step(double dt);
  // Unit-variance noise from a counter: odometry and sonar draw from separate streams, so that
  // reading the sonar more or less often does not change the odometry.
  static double Gaussian(uint64_t* counter);

  const World& world_;
  SimPioneerOptions options_;
  Pose2 truth_;
  Pose2 odometry_;
  double time_ = 0.0;
  double pending_ = 0.0;  // s of simulated time not yet stepped
  double v_cmd_ = 0.0, omega_cmd_ = 0.0;
  double v_ = 0.0, omega_ = 0.0;
  double left_scale_ = 1.0, right_scale_ = 1.0;
  bool motors_enabled_ = false;
  bool stop_button_ = false;
  bool left_stall_ = false, right_stall_ = false;
  uint64_t odometry_rng_ = 0;
  uint64_t sonar_rng_ = 0;
  std::vector<Obstacle> obstacles_;  // scratch
};

}  // namespace vmap::sim
