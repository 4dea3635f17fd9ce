// Robot URLs of navd (issue 7): `arcos:/dev/ttyS0[@BAUD]` and `arcos-tcp:HOST:PORT` (the ARCOS
// driver, libmap/robot/arcos_url.h), `none` (a dry-run robot that logs its commands and
// integrates them into odometry, for trying navd without hardware) and `sim` (the simulator,
// through RobotFactoryOptions::sim_factory, which navd installs when it runs with a world).
// Thread safety: OpenRobot may be called from any thread; the Robot contract applies after.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "libmap/core/status.h"
#include "libmap/daemon/log.h"
#include "libmap/robot/arcos_robot.h"
#include "libmap/robot/robot.h"

namespace vmap {

using SimRobotFactory = std::function<StatusOr<std::unique_ptr<Robot>>(std::string_view url)>;

struct RobotFactoryOptions {
  arcos::ArcosOptions arcos;    // limits, VEL2, timeouts
  LogFn log;                    // the dry-run robot logs here
  SimRobotFactory sim_factory;  // the hook for `sim` / `sim:ARGS`
};

// InvalidArgument listing the accepted forms for an unknown URL; NotSupported for `sim` without
// a factory; the ARCOS driver's errors (naming the link and step) otherwise.
StatusOr<std::unique_ptr<Robot>> OpenRobot(std::string_view url,
                                           const RobotFactoryOptions& options);

struct NavdConfig;

// The robot of a navd configuration (`navd record --robot`, `navd run --robot`): OpenRobot of
// config.robot with the configuration's velocity limits and VEL2 setting, the dry-run robot
// logging to `log` unless `options` has a log of its own. Logs the robot's name.
StatusOr<std::unique_ptr<Robot>> OpenConfiguredRobot(const NavdConfig& config, const RobotFactoryOptions& options,
                                                     const LogFn& log);

// `--robot none`: accepts every command, logs each change of setpoint at info, and reports the
// commanded velocities (clamped to the limits, no ramps) integrated into odometry, no obstacles,
// motors enabled while a non-zero command is held. Time is the steady clock since creation.
// Thread safety: every method may be called from any thread.
class DryRunRobot final : public Robot {
 public:
  DryRunRobot(RobotLimits limits, LogFn log);
  std::string Name() const override { return "none (dry run)"; }
  Status SetVelocity(double v, double omega) override;
  StatusOr<RobotState> Read() override;
  Status Stop() override;

 private:
  using Clock = std::chrono::steady_clock;
  void AdvanceLocked(Clock::time_point now);  // requires mutex_

  const RobotLimits limits_;
  const LogFn log_;
  const Clock::time_point epoch_ = Clock::now();
  std::mutex mutex_;
  Clock::time_point last_ = epoch_;  // guarded by mutex_
  RobotState state_;                 // guarded by mutex_
  double v_ = 0.0, omega_ = 0.0;     // guarded by mutex_: the command being driven
  bool logged_once_ = false;         // guarded by mutex_
};

}  // namespace vmap
