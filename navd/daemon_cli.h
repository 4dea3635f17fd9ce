// navd's robot-side commands on the command line (issue 7), kept out of main.cc so the
// simulator's `record --sim` and the navigation commands can grow beside them:
//   navd record --robot URL --camera URL --out DIR [--calibration CAM.yaml] [--config navd.yaml]
//              [every navd.yaml key as --KEY VALUE]     teach run driven from the keyboard
//   navd status | pause | resume | stop [--socket PATH] [--config navd.yaml] [--json]
//                                                        clients of the operator socket
// `record` shares --camera, --out, --force, --fps, --speed and --max-seconds with `record --sim`:
// with --sim they keep their simulator meaning, with --robot --camera is the camera URL, --fps
// the camera-fps key and --speed the teach-speed key.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <utility>
#include <vector>

namespace navd {

struct DaemonCli {
  std::string config_file;                                     // --config
  std::vector<std::pair<std::string, std::string>> overrides;  // --KEY VALUE, in order
  CLI::App* record = nullptr;
  CLI::App* status = nullptr;
  CLI::App* pause = nullptr;
  CLI::App* resume = nullptr;
  CLI::App* stop = nullptr;
  bool json = false;  // client commands: print the reply as JSON
};

// Adds --robot, --config, --calibration and every other configuration key to `record`.
void AddRecordRobotOptions(CLI::App* record, DaemonCli& cli);
// Adds the operator-socket clients.
void AddDaemonCommands(CLI::App& app, DaemonCli& cli);

// True when `record` was asked for a real robot (no --sim).
bool RecordWantsRobot(const DaemonCli& cli);
int RunRecordRobotCommand(DaemonCli& cli);

// True when one of the client commands was parsed.
bool DaemonCommandParsed(const DaemonCli& cli);
int RunDaemonCommand(DaemonCli& cli);

}  // namespace navd
