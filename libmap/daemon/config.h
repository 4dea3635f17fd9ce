// navd's configuration (issue 7): one NavdConfig filled from defaults, then a `navd.yaml` file,
// then the command line, in that order, so the command line always wins. Every command-line
// option of navd's robot commands is a key of the table NavdConfigKeys(): the file uses the
// option's long name (`camera-timeout-ms: 200`; `camera_timeout_ms` is accepted too), and navd
// adds one command-line option per key from the same table. Errors name the file and line
// ("navd.yaml:7: stop-distance: expected a number, got 'near'"); unknown keys are errors.
// Thread safety: value types and pure functions.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/daemon/log.h"
#include "libmap/daemon/safety.h"
#include "libmap/mapping/trackers.h"
#include "libmap/navigation/navigator.h"
#include "libmap/robot/robot.h"

namespace vmap {

inline constexpr const char* kDefaultSocketPath = "/run/navd/navd.sock";

struct NavdConfig {
  // Connections.
  std::string robot = "none";  // robot URL: arcos:DEV[@BAUD], arcos-tcp:HOST:PORT, sim, none
  std::string camera;          // camera URL (libmap/camera/frame_source.h)
  double camera_fps = 0.0;     // replay rate of dir:/video: cameras; 0 = the source's own
  std::string calibration;     // camera calibration YAML (OpenCV or ROS)
  // The map and the route (navd run).
  std::string db;
  std::string route;  // empty: navd run waits for the operator's `run ROUTE`
  // Navigation (navd run): the family to navigate with (nullopt = the one the route was mapped
  // with) and the Navigator's localization, control-law and velocity options.
  std::optional<KeyFamily> features;
  NavigatorOptions navigator;
  // A run ends (failed) when the camera has delivered nothing for this long; the robot is held
  // still from safety.camera_timeout_s on.
  double camera_lost_s = 3.0;
  // navd run stays up after a run, robot stopped, for the operator's next `run ROUTE`.
  bool serve = false;
  // Operation.
  std::string socket = kDefaultSocketPath;  // operator socket
  LogLevel log_level = LogLevel::kInfo;
  SafetyOptions safety;   // camera timeout, sonar distances, stall
  RobotLimits limits;     // every velocity command is clamped to these
  bool use_vel2 = false;  // ARCOS: VEL2 instead of VEL + RVEL
  // Teach recording with a robot (navd record --robot).
  std::string out;               // output folder
  bool force = false;            // replace an earlier recording there
  double max_seconds = 0.0;      // stop recording (or a run) after this long; 0 = no limit
  double teach_speed = 0.3;      // m/s: fastest forward speed from the keyboard (5 steps)
  double teach_turn_rate = 0.5;  // rad/s: fastest turn from the keyboard (5 steps)
  std::string joystick = "/dev/input/js0";  // used when present; "" = never

  // InvalidArgument naming the first bad key.
  Status Validate() const;
};

struct ConfigKey {
  std::string name;      // the long option name and the YAML key: "camera-timeout-ms"
  std::string help;      // one line, with units
  bool is_flag = false;  // a command-line flag without value (true when given)
  // Parses `value` into the config; the message says what was expected (no origin).
  std::function<Status(NavdConfig&, const std::string& value)> set;
  // The current value as text (for `navd config`-style dumps and the example file).
  std::function<std::string(const NavdConfig&)> get;
};

// Every key, in the order of the example file.
std::vector<ConfigKey> NavdConfigKeys();

// Sets one key ("_" and "-" are the same); `origin` prefixes errors ("navd.yaml:7", "--fps").
Status SetConfigValue(NavdConfig& config, const std::string& key, const std::string& value,
                      const std::string& origin);

// Applies a navd.yaml file on top of `config`. The file is a mapping of keys to scalars (a list
// for front-sonars); an empty file is fine.
Status ApplyConfigFile(NavdConfig& config, const std::filesystem::path& path);
Status ApplyConfigText(NavdConfig& config, const std::string& text, const std::string& origin);

// Defaults, then the file (when `file` is not empty), then the command-line values (key, value)
// in their order; then Validate().
StatusOr<NavdConfig> ResolveNavdConfig(
    const std::filesystem::path& file,
    const std::vector<std::pair<std::string, std::string>>& command_line);

// The configuration as navd.yaml text, every key with its help as a comment.
std::string FormatNavdConfig(const NavdConfig& config);

}  // namespace vmap
