// navd's configuration (issues 7, 41): one NavdConfig filled from defaults, then a `navd.yaml`
// file, then the command line, in that order, so the command line always wins. One table,
// NavdConfigKeys(), holds every key: the file parser, navd's command-line options and their help,
// the reference (`navd config --reference`, docs/configuration.md) and the example file
// (`navd config --example`, navd/navd.example.yaml) all come from it. A setting (NavSettings and
// the rest of NavdConfig) is a top-level key (`camera-timeout-ms: 200`; `camera_timeout_ms` is the
// same key) and an option --camera-timeout-ms of the commands that read it; a tuning key (a
// NavTuning constant) is only written nested under `tuning:` (`tuning: {switching:
// {switch-frames: 2}}`) or given as `--tuning switching.switch-frames=2`. Errors name the file and
// line ("navd.yaml:7: stop-distance: expected a number, got 'near'"); unknown keys are errors, and
// the keys of earlier versions say where they went. Thread safety: value types and pure functions.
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
  // Navigation (navd run, replay, bench-sim): the family to navigate with (nullopt = the one the
  // route was mapped with) and the Navigator's settings and tuning (nav_options.h).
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

// The navd commands that read keys.
enum class NavdCommand {
  kRun,       // navd run (--sim and --robot)
  kReplay,    // navd replay
  kBenchSim,  // navd bench-sim
  kRecord,    // navd record --robot
  kOperator,  // navd status | pause | resume | stop
};
const char* NavdCommandName(NavdCommand command);  // "run", ..., "status/pause/resume/stop"

enum class ConfigKeyKind {
  kSetting,  // a top-level navd.yaml key and the option --NAME of the commands that read it
  kTuning,   // only under `tuning: SECTION:` in navd.yaml and as --tuning SECTION.NAME=VALUE
};

struct ConfigKey {
  ConfigKeyKind kind = ConfigKeyKind::kSetting;
  // kSetting: the heading it is listed under ("safety"); kTuning: its section under `tuning:`
  // ("switching", "lines-points-weighted"). One of NavdConfigSections().
  std::string section;
  std::string name;  // "camera-timeout-ms"; tuning keys: "switch-frames" (the field's name)
  std::string help;  // one sentence, with units
  std::vector<NavdCommand> commands;  // the commands that read it
  bool is_flag = false;               // settings: an option without value (true when given)
  std::vector<std::string> choices;   // the names an enum key takes; empty for other keys
  // Parses `value` into the config; the message says what was expected (no origin, no key).
  std::function<Status(NavdConfig&, const std::string& value)> set;
  // The current value as text, which `set` parses back to the same value.
  std::function<std::string(const NavdConfig&)> get;

  // "camera-timeout-ms"; tuning keys "tuning.switching.switch-frames".
  std::string Path() const;
  // The value in a default-constructed NavdConfig.
  std::string Default() const;
  bool UsedBy(NavdCommand command) const;
};

// A heading of the reference and the example file: a group of settings, or a tuning section.
struct ConfigSection {
  ConfigKeyKind kind = ConfigKeyKind::kSetting;
  std::string name;   // ConfigKey::section
  std::string title;  // "Safety"
  std::string about;  // a sentence or two for the reference (may be empty)
};

// Every heading, in the order of the example file.
std::vector<ConfigSection> NavdConfigSections();
// Every key, in the order of the example file (by section).
std::vector<ConfigKey> NavdConfigKeys();

// A key of an earlier navd.yaml: `now` names the tuning keys it became ("lines.place-gain"), or is
// empty where its experiment was removed. Such a key in a file or on the command line is an error
// that says so.
struct RetiredConfigKey {
  std::string name;
  std::vector<std::string> now;
};
std::vector<RetiredConfigKey> RetiredNavdConfigKeys();

// The settings `command` takes as --NAME options (tuning keys go through --tuning).
std::vector<ConfigKey> CommandLineKeys(NavdCommand command);
// True where `command` reads tuning keys (and so takes --tuning).
bool TakesTuning(NavdCommand command);
// The text of one --tuning option, "SECTION.NAME=VALUE" ("tuning." in front is allowed), as the
// (key, value) that SetConfigValue and ResolveNavdConfig take: ("tuning.switching.switch-frames",
// "3"). InvalidArgument where the form is wrong or the key is not a tuning key (the message names
// no origin; the value is parsed later, by SetConfigValue).
StatusOr<std::pair<std::string, std::string>> ParseTuningOption(const std::string& text);

// Sets one key ("_" and "-" are the same): a setting's name or a tuning key's Path();
// `origin` prefixes errors ("navd.yaml:7", "--fps").
Status SetConfigValue(NavdConfig& config, const std::string& key, const std::string& value,
                      const std::string& origin);

// Applies a navd.yaml file on top of `config`. The file is a mapping of settings to scalars (a
// list for front-sonars) and an optional `tuning:` mapping of sections to mappings of tuning keys
// to scalars; an empty file is fine.
Status ApplyConfigFile(NavdConfig& config, const std::filesystem::path& path);
Status ApplyConfigText(NavdConfig& config, const std::string& text, const std::string& origin);

// Defaults, then the file (when `file` is not empty), then the command-line values (key, value)
// in their order; then Validate().
StatusOr<NavdConfig> ResolveNavdConfig(
    const std::filesystem::path& file,
    const std::vector<std::pair<std::string, std::string>>& command_line);

// The configuration as navd.yaml text, every key with its help as a comment, the tuning keys in
// their `tuning:` section.
std::string FormatNavdConfig(const NavdConfig& config);
// navd/navd.example.yaml: the settings with their defaults and the `tuning:` section, with its
// defaults, commented out.
std::string NavdConfigExample();
// The markdown reference of docs/configuration.md (between its CONFIG KEYS markers): a table per
// section, key, default, (commands,) meaning.
std::string NavdConfigReference();

}  // namespace vmap
