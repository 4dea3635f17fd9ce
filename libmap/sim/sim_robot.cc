#include "libmap/sim/sim_robot.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "libmap/robot/kinematics.h"

namespace vmap::sim {
namespace {

double Ramp(double current, double target, double up, double down, double dt) {
  // Speeding up (|v| growing, same sign) uses `up`; slowing down or reversing uses `down`.
  const bool speeding_up = std::abs(target) > std::abs(current) && current * target >= 0;
  const double rate = (speeding_up ? up : down) * dt;
  return current + std::clamp(target - current, -rate, rate);
}

}  // namespace

SimPioneer::SimPioneer(const World& world, const Pose2& world_from_base, SimPioneerOptions options)
    : world_(world),
      options_(options),
      truth_(world_from_base),
      odometry_rng_(HashMix(options_.seed)),
      sonar_rng_(HashMix(options_.seed ^ 0x50A4ull)) {
  const auto uniform = [&]() {
    return double(HashMix(odometry_rng_++) >> 11) * (1.0 / 9007199254740992.0);
  };
  const double common = options_.scale_error * (2.0 * uniform() - 1.0);
  left_scale_ = 1.0 + common + options_.differential_error * (2.0 * uniform() - 1.0);
  right_scale_ = 1.0 + common + options_.differential_error * (2.0 * uniform() - 1.0);
}

double SimPioneer::Gaussian(uint64_t* counter) {
  // Sum of 12 uniforms minus 6: unit variance, deterministic, no library distribution.
  double s = 0;
  for (int i = 0; i < 12; ++i)
    s += double(HashMix((*counter)++) >> 11) * (1.0 / 9007199254740992.0);
  return s - 6.0;
}

Status SimPioneer::SetVelocity(double v, double omega) {
  if (!std::isfinite(v) || !std::isfinite(omega))
    return InvalidArgument("SetVelocity: non-finite command");
  const RobotLimits& l = options_.limits;
  v_cmd_ = std::clamp(v, -l.max_v, l.max_v);
  omega_cmd_ = std::clamp(omega, -l.max_omega, l.max_omega);
  motors_enabled_ = true;
  return Status::Ok();
}

Status SimPioneer::Stop() {
  v_cmd_ = omega_cmd_ = 0.0;
  v_ = omega_ = 0.0;
  motors_enabled_ = false;
  return Status::Ok();
}

void SimPioneer::Advance(double seconds) {
  pending_ += seconds;
  while (pending_ >= options_.step - 1e-12) {
    Step(options_.step);
    pending_ -= options_.step;
  }
}

void SimPioneer::Step(double dt) {
  const RobotLimits& l = options_.limits;
  const bool drive = motors_enabled_ && !stop_button_;
  v_ = Ramp(v_, drive ? v_cmd_ : 0.0, l.max_accel, l.max_decel, dt);
  omega_ = Ramp(omega_, drive ? omega_cmd_ : 0.0, l.max_omega_accel, l.max_omega_accel, dt);
  time_ += dt;

  // True motion; blocked when it would bring the body closer than its radius to an obstacle.
  const Pose2 next = IntegrateUnicycle(truth_, v_, omega_, dt);
  obstacles_.clear();
  world_.AppendObstacles(time_, &obstacles_);
  const Eigen::Vector2d p_next(next.x, next.y), p_now(truth_.x, truth_.y);
  const double clear_next = Clearance(obstacles_, p_next, 0.0, 0.4);
  const bool blocked =
      clear_next < options_.radius && clear_next < Clearance(obstacles_, p_now, 0.0, 0.4);
  if (blocked) {
    // Pushing against a wall: the wheels stall, the robot may still turn in place.
    truth_ = IntegrateUnicycle(truth_, 0.0, omega_, dt);
  } else {
    truth_ = next;
  }
  left_stall_ = right_stall_ = blocked && std::abs(v_) > 1e-3;

  // Odometry from the wheel encoders: the wheels turn as commanded (they spin when stalled),
  // with scale errors and slip noise.
  const WheelSpeeds wheels = WheelsFromUnicycle(v_, omega_, options_.track);
  auto measured = [&](double speed, double scale) {
    const double travel = speed * dt;
    return (travel * scale +
            options_.slip_noise * std::sqrt(std::abs(travel)) * Gaussian(&odometry_rng_)) /
           dt;
  };
  const WheelSpeeds measured_wheels{measured(wheels.left, left_scale_),
                                    measured(wheels.right, right_scale_)};
  double v_odo = 0, omega_odo = 0;
  UnicycleFromWheels(measured_wheels, options_.track, &v_odo, &omega_odo);
  odometry_ = IntegrateUnicycle(odometry_, v_odo, omega_odo, dt);
}

std::array<int, kFrontSonars> SimPioneer::Sonar() {
  obstacles_.clear();
  world_.AppendObstacles(time_, &obstacles_);
  std::array<int, kFrontSonars> out{};
  const double c = std::cos(truth_.theta), s = std::sin(truth_.theta);
  for (int i = 0; i < kFrontSonars; ++i) {
    const SonarPose& sp = kP3dxFrontSonars[size_t(i)];
    const Eigen::Vector2d o(truth_.x + (c * sp.x_mm - s * sp.y_mm) / 1000.0,
                            truth_.y + (s * sp.x_mm + c * sp.y_mm) / 1000.0);
    const double heading = truth_.theta + sp.heading_deg * std::numbers::pi / 180.0;
    double best = options_.sonar_max_range;
    for (double da : {-options_.beam_half_angle, 0.0, options_.beam_half_angle}) {
      const Eigen::Vector2d dir(std::cos(heading + da), std::sin(heading + da));
      double cos_inc = 0;
      const double r =
          CastRay(obstacles_, o, dir, options_.sonar_height, options_.sonar_max_range, &cos_inc);
      if (r < options_.sonar_max_range && cos_inc >= std::cos(options_.max_incidence))
        best = std::min(best, r);
    }
    if (best >= options_.sonar_max_range) {
      out[size_t(i)] = kSonarNoEchoMm;
    } else {
      const double mm = best * 1000.0 + options_.sonar_noise_mm * Gaussian(&sonar_rng_);
      out[size_t(i)] = std::clamp(int(std::lround(mm)), 0, kSonarNoEchoMm - 1);
    }
  }
  return out;
}

StatusOr<RobotState> SimPioneer::Read() {
  RobotState st;
  st.time = time_;
  st.odometry = odometry_;
  st.v = v_;
  st.omega = omega_;
  st.sonar_mm = Sonar();
  st.left_stall = left_stall_;
  st.right_stall = right_stall_;
  st.motors_enabled = motors_enabled_;
  st.stop_button = stop_button_;
  // A slow linear discharge: about 0.3 V per hour of simulated time.
  st.battery_volts = options_.battery_volts - time_ * (0.3 / 3600.0);
  return st;
}

}  // namespace vmap::sim
