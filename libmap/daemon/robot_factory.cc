#include "libmap/daemon/robot_factory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "libmap/daemon/config.h"
#include "libmap/robot/arcos_url.h"
#include "libmap/robot/kinematics.h"

namespace vmap {

StatusOr<std::unique_ptr<Robot>> OpenRobot(std::string_view url,
                                           const RobotFactoryOptions& options) {
  if (arcos::IsArcosUrl(url)) return arcos::OpenArcosRobot(url, options.arcos);
  if (url == "none")
    return std::unique_ptr<Robot>(std::make_unique<DryRunRobot>(options.arcos.limits, options.log));
  if (url == "sim" || url.starts_with("sim:")) {
    if (!options.sim_factory) {
      return NotSupported(
          "robot sim: the simulated robot needs a world (navd run/record --sim WORLD.yaml)");
    }
    return options.sim_factory(url);
  }
  return InvalidArgument("bad robot URL \"" + std::string(url) +
                         "\" (expected arcos:/dev/ttyS0[@9600], arcos-tcp:HOST:PORT, sim or none)");
}

StatusOr<std::unique_ptr<Robot>> OpenConfiguredRobot(const NavdConfig& config, const RobotFactoryOptions& options,
                                                     const LogFn& log) {
  RobotFactoryOptions ro = options;
  ro.arcos.limits = config.limits;
  ro.arcos.use_vel2 = config.use_vel2;
  if (!ro.log) ro.log = log;
  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<Robot> robot, OpenRobot(config.robot, ro));
  Log(log, LogLevel::kInfo, "robot " + robot->Name());
  return robot;
}

DryRunRobot::DryRunRobot(RobotLimits limits, LogFn log) : limits_(limits), log_(std::move(log)) {
  state_.sonar_mm.fill(kSonarNoEchoMm);
}

void DryRunRobot::AdvanceLocked(Clock::time_point now) {
  const double dt = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  state_.odometry = IntegrateUnicycle(state_.odometry, v_, omega_, dt);
  state_.time = std::chrono::duration<double>(now - epoch_).count();
  state_.v = v_;
  state_.omega = omega_;
}

Status DryRunRobot::SetVelocity(double v, double omega) {
  if (!std::isfinite(v) || !std::isfinite(omega))
    return InvalidArgument("dry-run robot: velocity is not a number");
  std::lock_guard lock(mutex_);
  AdvanceLocked(Clock::now());
  const double cv = std::clamp(v, -limits_.max_v, limits_.max_v);
  const double cw = std::clamp(omega, -limits_.max_omega, limits_.max_omega);
  if (cv != v_ || cw != omega_ || !logged_once_) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "dry run: v %.3f m/s, omega %.3f rad/s", cv, cw);
    Log(log_, LogLevel::kInfo, buf);
    logged_once_ = true;
  }
  v_ = cv;
  omega_ = cw;
  state_.motors_enabled = true;
  return Status::Ok();
}

StatusOr<RobotState> DryRunRobot::Read() {
  std::lock_guard lock(mutex_);
  AdvanceLocked(Clock::now());
  return state_;
}

Status DryRunRobot::Stop() {
  std::lock_guard lock(mutex_);
  AdvanceLocked(Clock::now());
  if (v_ != 0.0 || omega_ != 0.0 || state_.motors_enabled)
    Log(log_, LogLevel::kInfo, "dry run: stop (motors disabled)");
  v_ = omega_ = 0.0;
  state_.v = state_.omega = 0.0;
  state_.motors_enabled = false;
  return Status::Ok();
}

}  // namespace vmap
