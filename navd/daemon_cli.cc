#include "navd/daemon_cli.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>

#include "libmap/daemon/config.h"
#include "libmap/daemon/operator_socket.h"
#include "libmap/daemon/record_robot.h"
#include "libmap/daemon/robot_factory.h"
#include "libmap/daemon/spdlog_sink.h"
#include "libmap/daemon/teleop.h"

namespace navd {
namespace {

// The one process-wide signal slot of the robot commands: the signal number, 0 = none.
std::atomic<int> g_signal{0};  // NOLINT: written by the signal handler only
void OnSignal(int signo) { g_signal.store(signo); }

// Options of `record --sim` reused with --robot, and the key each one sets.
std::vector<std::pair<std::string, std::string>> SharedRecordOptions() {
  return {{"--camera", "camera"},  {"--out", "out"},           {"--force", "force"},
          {"--fps", "camera-fps"}, {"--speed", "teach-speed"}, {"--max-seconds", "max-seconds"}};
}

void AddConfigOptions(CLI::App* app, DaemonCli& cli, const std::set<std::string>& skip) {
  for (const vmap::ConfigKey& key : vmap::NavdConfigKeys()) {
    if (skip.count(key.name) || app->get_option_no_throw("--" + key.name) != nullptr) continue;
    const std::string name = key.name;
    if (key.is_flag) {
      app->add_flag_callback(
          "--" + name, [&cli, name] { cli.overrides.emplace_back(name, "true"); }, key.help);
    } else {
      app->add_option_function<std::string>(
          "--" + name, [&cli, name](const std::string& v) { cli.overrides.emplace_back(name, v); },
          key.help);
    }
  }
}

bool FlagGiven(const CLI::App& app, const std::string& name) {
  const CLI::Option* o = app.get_option_no_throw(name);
  return o != nullptr && o->count() > 0;
}

vmap::StatusOr<vmap::NavdConfig> Resolve(DaemonCli& cli) {
  return vmap::ResolveNavdConfig(cli.config_file, cli.overrides);
}

int Fail(const char* command, const vmap::Status& s) {
  std::fprintf(stderr, "navd %s: %s\n", command, s.ToString().c_str());
  return 1;
}

}  // namespace

void AddRecordRobotOptions(CLI::App* record, DaemonCli& cli) {
  cli.record = record;
  // --sim or --robot: the simulator's option stops being mandatory.
  if (CLI::Option* sim = record->get_option_no_throw("--sim")) sim->required(false);
  record->add_option("--config", cli.config_file,
                     "navd.yaml with defaults for the options below (--robot runs)");
  if (CLI::Option* camera = record->get_option_no_throw("--camera")) {
    camera->description(
        "With --sim: calibration YAML (OpenCV or ROS) of the simulated camera. With --robot: "
        "camera URL, "
        "v4l2:/dev/video0[@640x480], cv:SOURCE, video:FILE or dir:FOLDER[@FPS]");
  }
  std::set<std::string> skip = {"db", "route", "socket"};  // not used by a recording
  for (const auto& [option, key] : SharedRecordOptions()) skip.insert(key);
  AddConfigOptions(record, cli, skip);
  CLI::Option* robot = record->get_option_no_throw("--robot");
  if (CLI::Option* sim = record->get_option_no_throw("--sim"); sim && robot) robot->excludes(sim);
}

void AddDaemonCommands(CLI::App& app, DaemonCli& cli) {
  auto add = [&](const char* name, const char* help) {
    CLI::App* sub = app.add_subcommand(name, help);
    sub->add_option("--config", cli.config_file, "navd.yaml (for its socket key)");
    sub->add_option_function<std::string>(
        "--socket", [&cli](const std::string& v) { cli.overrides.emplace_back("socket", v); },
        std::string("Operator socket (default ") + vmap::kDefaultSocketPath + ")");
    sub->add_flag("--json", cli.json, "Print navd's reply as JSON");
    return sub;
  };
  cli.status = add(
      "status", "Ask the running navd for its state, route, I_P/I_N, v, omega, battery, last stop");
  cli.pause = add("pause", "Pause the running navd (the robot stops and waits)");
  cli.resume = add("resume", "Resume after a pause or a stop that has cleared");
  cli.stop = add("stop", "Stop the robot and end the current run");
}

bool RecordWantsRobot(const DaemonCli& cli) {
  return cli.record && !FlagGiven(*cli.record, "--sim");
}

namespace {

int RecordRobot(DaemonCli& cli) {
  CLI::App& record = *cli.record;
  if (!FlagGiven(record, "--robot") && cli.config_file.empty()) {
    std::fputs(
        "navd record: give --sim WORLD.yaml (the simulator) or --robot URL --camera URL (a "
        "robot)\n",
        stderr);
    return 2;
  }
  for (const auto& [option, key] : SharedRecordOptions()) {
    const CLI::Option* o = record.get_option_no_throw(option);
    if (o == nullptr || o->count() == 0) continue;
    cli.overrides.emplace_back(key, key == "force" ? "true" : o->as<std::string>());
  }
  auto config = Resolve(cli);
  if (!config.ok()) return Fail("record", config.status());
  const bool json = FlagGiven(record, "--json");
  const bool quiet = FlagGiven(record, "--quiet");
  auto logger = vmap::MakeNavdLogger(config->log_level);
  const vmap::LogFn log = vmap::SpdlogLogFn(logger);

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::unique_ptr<vmap::TeleopInput> teleop;
  auto opened = vmap::OpenTeleop({STDIN_FILENO, config->joystick});
  if (!opened.ok()) return Fail("record", opened.status());
  teleop = std::move(*opened);
  if (!quiet && ::isatty(STDIN_FILENO)) {
    std::fputs("drive with the arrow keys (space: halt, q: finish recording, Ctrl-C: stop)\n",
               stderr);
  }
  const bool live = !quiet && !json && ::isatty(STDERR_FILENO);
  auto progress = [&](int64_t frames, double seconds, double v, double omega) {
    if (live && frames % 5 == 0) {
      std::fprintf(stderr, "\rrecording: %lld frames, %.1f s, v %.2f m/s, omega %.2f rad/s ",
                   (long long)frames, seconds, v, omega);
    }
  };
  vmap::RobotFactoryOptions robot_options;
  robot_options.log = log;
  auto result =
      vmap::RunRecordCommand(*config, {}, robot_options, teleop.get(), &g_signal, log, progress);
  teleop.reset();  // restores the terminal
  if (live) std::fputs("\r\033[K", stderr);
  if (!result.ok()) return Fail("record", result.status());
  if (json) {
    nlohmann::json stops = nlohmann::json::array();
    for (const auto& s : result->stops)
      stops.push_back(
          {{"time", s.time}, {"reason", vmap::StopReasonName(s.reason)}, {"detail", s.detail}});
    const nlohmann::json j = {{"robot", config->robot},     {"camera", config->camera},
                              {"out", config->out},         {"frames", result->frames},
                              {"seconds", result->seconds}, {"distance_m", result->distance_m},
                              {"end", result->end},         {"stops", stops}};
    std::printf("%s\n", j.dump(2).c_str());
  } else if (!quiet) {
    std::printf("recorded %lld frames in %.1f s (%.2f m by odometry) to %s; ended by %s\n",
                (long long)result->frames, result->seconds, result->distance_m, config->out.c_str(),
                result->end.c_str());
  }
  return 0;
}

}  // namespace

int RunRecordRobotCommand(DaemonCli& cli) {
  try {
    return RecordRobot(cli);
  } catch (const std::exception& e) {  // a bug or out of memory: report, never a bare abort
    std::fprintf(stderr, "navd record: internal error: %s\n", e.what());
    return 1;
  }
}

bool DaemonCommandParsed(const DaemonCli& cli) {
  for (const CLI::App* sub : {cli.status, cli.pause, cli.resume, cli.stop}) {
    if (sub && sub->parsed()) return true;
  }
  return false;
}

int RunDaemonCommand(DaemonCli& cli) {
  using C = vmap::OperatorRequest::Command;
  vmap::OperatorRequest request;
  const char* name = "status";
  if (cli.pause->parsed()) request.command = C::kPause, name = "pause";
  if (cli.resume->parsed()) request.command = C::kResume, name = "resume";
  if (cli.stop->parsed()) request.command = C::kStop, name = "stop";
  auto config = Resolve(cli);
  if (!config.ok()) return Fail(name, config.status());
  auto reply = vmap::OperatorCall(config->socket, request);
  if (!reply.ok()) return Fail(name, reply.status());
  const bool ok = reply->value("ok", false);
  if (cli.json) {
    std::printf("%s\n", reply->dump(2).c_str());
  } else if (!ok) {
    std::fprintf(stderr, "navd %s: %s\n", name,
                 reply->value("error", std::string("refused")).c_str());
  } else if (request.command == C::kStatus) {
    auto s = vmap::NavdStatus::FromJson(reply->value("status", nlohmann::json::object()));
    if (!s.ok()) return Fail(name, s.status());
    auto key = [](const std::optional<int64_t>& k) {
      return k ? std::to_string(*k) : std::string("-");
    };
    std::string stop = s->last_stop_reason.empty() ? "-" : s->last_stop_reason;
    if (!s->last_stop_detail.empty()) stop += " (" + s->last_stop_detail + ")";
    std::printf(
        "state: %s\nroute: %s\nI_P: %s  I_N: %s\nv: %.3f m/s  omega: %.3f rad/s\nbattery: %.1f V\n"
        "last stop: %s\n",
        s->state.c_str(), s->route.empty() ? "-" : s->route.c_str(), key(s->prev_key).c_str(),
        key(s->next_key).c_str(), s->v, s->omega, s->battery_volts, stop.c_str());
  } else {
    std::printf("navd: %s sent\n", name);
  }
  return ok ? 0 : 1;
}

}  // namespace navd
