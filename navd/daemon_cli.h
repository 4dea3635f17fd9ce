// navd's robot-side commands on the command line (issue 7), kept out of main.cc so the
// simulator's `record --sim` and the navigation commands can grow beside them:
//   navd record --robot URL --camera URL --out DIR [--calibration CAM.yaml] [--config navd.yaml]
//              [every navd.yaml key as --KEY VALUE]     teach run driven from the keyboard
//   navd status | pause | resume | stop [--socket PATH] [--config navd.yaml] [--json]
//                                                        clients of the operator socket
//   navd run --sim WORLD.yaml --db MAP.db --route NAME [...]   a repeat run in the simulator
//   navd run --robot URL --camera URL --db MAP.db [--route NAME] [--calibration CAM.yaml]
//            [--config navd.yaml] [every navd.yaml key]       a repeat run with a robot
//   navd replay --db MAP.db --route NAME --images DIR [--odometry CSV] [--json]
//   navd bench-sim [--work DIR] [--max-seconds S] [--seeds 1,2,...] [--reuse-teach] [--json]
//                  [--config navd.yaml] [the navigation keys]
//   navd config --reference | --example | [--config navd.yaml] [--tuning SECTION.KEY=VALUE ...]
// The configuration options come from navd.yaml's key table (libmap/daemon/config.h): each
// command takes --KEY VALUE for the settings it reads, and run, replay and bench-sim take
// --tuning SECTION.KEY=VALUE (repeatable) for the tuning keys.
// `record` shares --camera, --out, --force, --fps, --speed and --max-seconds with `record --sim`:
// with --sim they keep their simulator meaning, with --robot --camera is the camera URL, --fps
// the camera-fps key and --speed the teach-speed key.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace navd {

// The options of `navd run` that are not navd.yaml keys (the simulator's, and the output's).
struct RunCli {
  std::string world;               // --sim
  std::optional<double> start_at;  // --start-at, m
  std::string start_pose;          // --start-pose x,y,theta
  std::string start_offset;        // --start-offset M,DEG
  double odometry_error = 1.0;     // --odometry-error
  double wheel_slip = 1.0;         // --wheel-slip
  uint64_t seed = 0;
  std::string light;              // --light GAIN (or a LightSpec text)
  std::string occluders = "off";  // on | off
  std::optional<double> fps;      // --fps: the simulated camera's rate, or camera-fps
  std::string teach_truth;        // --teach-truth CSV
  std::string report;             // --report RUN.json
  bool json = false;
  bool quiet = false;
};

struct ReplayCli {
  std::string images, odometry;
  double fps = 15.0;
  bool json = false;
  bool quiet = false;
};

struct BenchCli {
  std::string work = "bench-sim";
  std::string worlds_dir;
  std::vector<std::string> worlds;
  double max_seconds = 0.0;
  double fps = 15.0;
  std::vector<uint64_t> seeds = {1};
  std::string occluders = "on";  // on, off or both
  int draws = 0;                 // --draws: conditions drawn at random per world and family
  std::string set = "held-out";  // --set tune | held-out
  int first_draw = 0;            // --first-draw
  int jobs = 1;                  // --jobs
  bool plan = false;             // --plan
  bool reuse_teach = false;
  bool json = false;
  bool quiet = false;
};

struct DaemonCli {
  std::string config_file;                                     // --config
  std::vector<std::pair<std::string, std::string>> overrides;  // --KEY VALUE, in order
  CLI::App* record = nullptr;
  CLI::App* status = nullptr;
  CLI::App* pause = nullptr;
  CLI::App* resume = nullptr;
  CLI::App* stop = nullptr;
  CLI::App* run = nullptr;
  CLI::App* replay = nullptr;
  CLI::App* bench_sim = nullptr;
  CLI::App* config = nullptr;
  bool config_reference = false;  // navd config --reference
  bool config_example = false;    // navd config --example
  bool json = false;  // client commands: print the reply as JSON
  RunCli run_cli;
  ReplayCli replay_cli;
  BenchCli bench_cli;
};

// Adds --robot, --config, --calibration and every other configuration key to `record`.
void AddRecordRobotOptions(CLI::App* record, DaemonCli& cli);
// Adds the operator-socket clients.
void AddDaemonCommands(CLI::App& app, DaemonCli& cli);

// True when `record` was asked for a real robot (no --sim).
bool RecordWantsRobot(const DaemonCli& cli);
int RunRecordRobotCommand(DaemonCli& cli);

// Adds `run`, `replay` and `bench-sim`.
void AddNavigationCommands(CLI::App& app, DaemonCli& cli);
// True when one of them was parsed; runs it and returns the exit code.
bool NavigationCommandParsed(const DaemonCli& cli);
int RunNavigationCommand(DaemonCli& cli);

// Adds `config` (the reference, the example file, a file's resolved configuration).
void AddConfigCommand(CLI::App& app, DaemonCli& cli);
bool ConfigCommandParsed(const DaemonCli& cli);
int RunConfigCommand(DaemonCli& cli);

// True when one of the client commands was parsed.
bool DaemonCommandParsed(const DaemonCli& cli);
int RunDaemonCommand(DaemonCli& cli);

}  // namespace navd
