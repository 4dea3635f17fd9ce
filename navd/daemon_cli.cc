#include "navd/daemon_cli.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <string_view>

#include "libmap/daemon/config.h"
#include "libmap/daemon/nav_run.h"
#include "libmap/daemon/operator_socket.h"
#include "libmap/daemon/record_robot.h"
#include "libmap/daemon/robot_factory.h"
#include "libmap/daemon/spdlog_sink.h"
#include "libmap/daemon/teleop.h"
#include "libmap/navigation/replay.h"
#include "libmap/navsim/navsim.h"

namespace navd {
namespace {

// The one process-wide signal slot of the robot commands: the signal number, 0 = none; and the
// same as a flag for the library functions that take a cancel flag.
std::atomic<int> g_signal{0};       // NOLINT: written by the signal handler only
std::atomic<bool> g_cancel{false};  // NOLINT: written by the signal handler only
void OnSignal(int signo) {
  g_signal.store(signo);
  g_cancel.store(true);
}

// Options of `record --sim` reused with --robot, and the key each one sets.
std::vector<std::pair<std::string, std::string>> SharedRecordOptions() {
  return {{"--camera", "camera"},  {"--out", "out"},           {"--force", "force"},
          {"--fps", "camera-fps"}, {"--speed", "teach-speed"}, {"--max-seconds", "max-seconds"}};
}

// --tuning SECTION.KEY=VALUE, repeatable: the tuning keys (navd.yaml's `tuning:` section).
void AddTuningOption(CLI::App* app, DaemonCli& cli) {
  app->add_option_function<std::vector<std::string>>(
         "--tuning",
         [&cli](const std::vector<std::string>& values) {
           for (const std::string& v : values) {
             if (auto kv = vmap::ParseTuningOption(v); kv.ok()) cli.overrides.push_back(*kv);
           }
         },
         "A tuned constant of the method, SECTION.KEY=VALUE (repeatable), e.g. "
         "switching.switch-frames=3; `navd config --reference` lists them (navd.yaml: tuning: "
         "{SECTION: {KEY: VALUE}})")
      ->allow_extra_args(false)
      ->check(CLI::Validator(
          [](std::string& v) {
            auto kv = vmap::ParseTuningOption(v);
            return kv.ok() ? std::string() : kv.status().message();
          },
          "SECTION.KEY=VALUE"));
}

// One option per setting `command` reads (from the key table, with its help and default), except
// those in `skip` (set by another option of the command) or already added; and --tuning where
// the command reads tuning keys.
void AddConfigOptions(CLI::App* app, DaemonCli& cli, vmap::NavdCommand command,
                      const std::set<std::string>& skip = {}) {
  for (const vmap::ConfigKey& key : vmap::CommandLineKeys(command)) {
    if (skip.count(key.name) > 0 || app->get_option_no_throw("--" + key.name) != nullptr) continue;
    const std::string name = key.name;
    CLI::Option* o = nullptr;
    if (key.is_flag) {
      o = app->add_flag_callback(
          "--" + name, [&cli, name] { cli.overrides.emplace_back(name, "true"); }, key.help);
    } else {
      o = app->add_option_function<std::string>(
          "--" + name, [&cli, name](const std::string& v) { cli.overrides.emplace_back(name, v); },
          key.help);
      const std::string d = key.Default();
      o->default_str(d.empty() ? "\"\"" : d);
    }
  }
  if (vmap::TakesTuning(command)) AddTuningOption(app, cli);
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
  std::set<std::string> skip;  // set through the options shared with `record --sim`
  for (const auto& [option, key] : SharedRecordOptions()) skip.insert(key);
  AddConfigOptions(record, cli, vmap::NavdCommand::kRecord, skip);
  CLI::Option* robot = record->get_option_no_throw("--robot");
  if (CLI::Option* sim = record->get_option_no_throw("--sim"); sim && robot) robot->excludes(sim);
}

void AddDaemonCommands(CLI::App& app, DaemonCli& cli) {
  auto add = [&](const char* name, const char* help) {
    CLI::App* sub = app.add_subcommand(name, help);
    sub->add_option("--config", cli.config_file, "navd.yaml (for its socket key)");
    AddConfigOptions(sub, cli, vmap::NavdCommand::kOperator);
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

// ---- navd run, navd replay, navd bench-sim ----

namespace {

// Options of `run` that only mean something in the simulator.
const char* const kSimOnlyRunOptions[] = {"--start-at",       "--start-pose", "--start-offset", "--seed",
                                          "--light",          "--occluders",  "--teach-truth",  "--report",
                                          "--odometry-error", "--wheel-slip"};

std::optional<double> ParseDouble(const std::string& text) {
  double v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

std::optional<vmap::Pose2> ParsePose(const std::string& text) {
  std::vector<double> values;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    auto v = ParseDouble(text.substr(start, comma - start));
    if (!v) return std::nullopt;
    values.push_back(*v);
    start = comma + 1;
  }
  if (values.size() != 3) return std::nullopt;
  return vmap::Pose2{values[0], values[1], values[2]};
}

int Usage(const char* command, const std::string& message) {
  std::fprintf(stderr, "navd %s: %s\n", command, message.c_str());
  return 2;
}

std::string KeyText(const std::optional<int64_t>& k) {
  return k ? std::to_string(*k) : std::string("-");
}

// A progress line: rewritten in place on a terminal (at most every `every` calls), a plain line
// at most every `seconds` of run time otherwise; nothing when quiet.
class ProgressLine {
 public:
  ProgressLine(bool quiet, double seconds) : quiet_(quiet), seconds_(seconds) {
    live_ = !quiet && ::isatty(STDERR_FILENO);
  }
  ~ProgressLine() { Clear(); }
  void Show(double t, const std::string& line) {
    if (quiet_) return;
    if (live_) {
      if (++calls_ % 3 != 1) return;
      std::fprintf(stderr, "\r%s\033[K", line.c_str());
      shown_ = true;
    } else if (t >= next_) {
      std::fprintf(stderr, "%s\n", line.c_str());
      next_ = t + seconds_;
    }
  }
  void Clear() {
    if (shown_) std::fputs("\r\033[K", stderr);
    shown_ = false;
  }

 private:
  bool quiet_, live_ = false, shown_ = false;
  double seconds_, next_ = 0.0;
  int64_t calls_ = 0;
};

nlohmann::json StopsJson(const std::vector<vmap::StopEvent>& stops) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& s : stops)
    out.push_back(
        {{"t", s.time}, {"reason", vmap::StopReasonName(s.reason)}, {"detail", s.detail}});
  return out;
}

nlohmann::json RunJson(const vmap::NavRunResult& r) {
  return {{"route", r.route},
          {"result", r.result},
          {"reason", r.reason},
          {"detail", r.detail},
          {"next_route", r.next_route ? nlohmann::json(*r.next_route) : nlohmann::json(nullptr)},
          {"frames", r.frames},
          {"seconds", r.seconds},
          {"distance_m", r.distance_m},
          {"key_switches", r.key_switches},
          {"relocalizations", r.relocalizations},
          {"commands", r.commands},
          {"command_rate_hz", r.command_rate_hz},
          {"processing_ms", {{"median", r.processing_ms_median}, {"p95", r.processing_ms_p95}}},
          {"stops", StopsJson(r.stops)},
          {"log", r.log_path.string()},
          {"robot_stopped", r.robot_stopped}};
}

int RunSim(DaemonCli& cli) {
  RunCli& r = cli.run_cli;
  auto config = Resolve(cli);
  if (!config.ok()) return Fail("run", config.status());
  if (config->db.empty() || config->route.empty())
    return Usage("run", "--sim needs the map (--db MAP.db) and the route (--route NAME)");
  vmap::navsim::SimRunOptions so;
  so.map_path = config->db;
  so.route = config->route;
  so.world_file = r.world;
  so.route_options.family = config->features;
  so.navigator = config->navigator;
  so.start_at = r.start_at;
  if (!r.start_pose.empty()) {
    so.start_pose = ParsePose(r.start_pose);
    if (!so.start_pose)
      return Usage("run",
                   "--start-pose: expected x,y,theta (m, m, rad), got '" + r.start_pose + "'");
  }
  if (!r.start_offset.empty()) {
    const auto comma = r.start_offset.find(',');
    const auto lateral = ParseDouble(r.start_offset.substr(0, comma));
    const auto degrees = comma == std::string::npos ? std::optional<double>(0.0)
                                                    : ParseDouble(r.start_offset.substr(comma + 1));
    if (!lateral || !degrees)
      return Fail("run", vmap::InvalidArgument("--start-offset: expected M[,DEG] (m to the left, degrees), got '" +
                                               r.start_offset + "'"));
    so.start_lateral_m = *lateral;
    so.start_heading_rad = *degrees * M_PI / 180.0;
  }
  so.odometry_error = r.odometry_error;
  so.wheel_slip = r.wheel_slip;
  so.seed = r.seed;
  if (!r.light.empty()) {
    if (auto gain = ParseDouble(r.light)) {
      so.light_gain = *gain;
    } else {
      so.light = r.light;
    }
  }
  so.occluders = r.occluders == "on";
  so.fps = r.fps.value_or(15.0);
  so.max_seconds = config->max_seconds;
  so.teach_truth = r.teach_truth;
  if (!r.report.empty()) so.report_path = r.report;
  if (const vmap::Status s = so.Validate(); !s.ok()) return Fail("run", s);

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  ProgressLine line(r.quiet, 2.0);
  int64_t frames = 0;
  auto progress = [&](const vmap::navsim::SimRunFrame& f) {
    ++frames;
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "run: %lld frames, %.1f s, key %lld -> %lld, %s, lateral error %.3f m",
                  (long long)frames, f.t, (long long)f.prev_key.value, (long long)f.next_key.value,
                  vmap::NavStateName(f.step.state), f.lateral_error);
    line.Show(f.t, buf);
  };
  auto summary = vmap::navsim::RunNavSim(so, progress, &g_cancel);
  line.Clear();
  if (!summary.ok()) {
    if (summary.status().code() == vmap::StatusCode::kCancelled) {
      std::fprintf(stderr, "navd run: interrupted (%s)\n", summary.status().ToString().c_str());
      return 130;
    }
    return Fail("run", summary.status());
  }
  const auto& m = *summary;
  if (r.json) {
    std::printf("%s\n", vmap::navsim::ToJson(m, false).dump(2).c_str());
  } else if (!r.quiet) {
    const bool lp = m.features == "lines+points";
    std::printf("route '%s' in world '%s' (%s%s%s): %s\n", m.route.c_str(), m.world.c_str(),
                m.features.c_str(), lp ? ", " : "", lp ? m.law.c_str() : "",
                m.success ? "success" : "failed");
    std::printf("  %s; end error %.2f m; drove %.2f m in %.1f s simulated\n",
                m.reached_end ? "reached the end" : "did not reach the end", m.end_error_m,
                m.distance_m, m.sim_seconds);
    std::printf("  lateral error to the taught path: median %.3f m, p95 %.3f m, max %.3f m\n",
                m.lateral_error_m.median, m.lateral_error_m.p95, m.lateral_error_m.max);
    if (m.place_known_frames > 0) {
      std::printf("  place along the edge against the truth: median %.3f m, p95 %.3f m, max %.3f m (%lld frames with the place known)\n",
                  m.place_error_m.median, m.place_error_m.p95, m.place_error_m.max, (long long)m.place_known_frames);
    }
    std::printf(
        "  %d key switches, %d relocalizations; %lld frames, %.1f ms per frame (p95 %.1f), "
        "%.1f frames/s\n",
        m.key_switches, m.relocalizations, (long long)m.frames, m.processing_ms.median,
        m.processing_ms.p95, m.rate_hz);
    if (!r.report.empty()) std::printf("  report: %s\n", r.report.c_str());
  }
  if (!m.success) {
    std::fprintf(stderr, "navd run: the run failed: %s\n",
                 m.failure.empty() ? "no reason given" : m.failure.c_str());
    return 1;
  }
  return 0;
}

int RunRobot(DaemonCli& cli) {
  CLI::App& run = *cli.run;
  RunCli& r = cli.run_cli;
  if (!FlagGiven(run, "--robot") && cli.config_file.empty()) {
    return Usage("run",
                 "give --sim WORLD.yaml (the simulator) or --robot URL --camera URL (a robot)");
  }
  for (const char* option : kSimOnlyRunOptions) {
    if (FlagGiven(run, option))
      return Usage("run", std::string(option) + " needs --sim WORLD.yaml");
  }
  if (r.fps) cli.overrides.emplace_back("camera-fps", std::to_string(*r.fps));
  auto config = Resolve(cli);
  if (!config.ok()) return Fail("run", config.status());
  auto logger = vmap::MakeNavdLogger(config->log_level);
  const vmap::LogFn log = vmap::SpdlogLogFn(logger);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  ProgressLine line(r.quiet, 2.0);
  auto progress = [&](const vmap::NavRunFrame& f) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "run: %lld frames, %.1f s, key %s -> %s, %s%s, v %.2f m/s, omega %.2f rad/s",
                  (long long)f.frame + 1, f.t, KeyText(f.prev_key).c_str(),
                  KeyText(f.next_key).c_str(), vmap::NavStateName(f.step.state),
                  f.drive.holding ? " (held)" : "", f.drive.v, f.drive.omega);
    line.Show(f.t, buf);
  };
  vmap::RobotFactoryOptions robot_options;
  robot_options.log = log;
  auto result = vmap::RunNavCommand(*config, {}, robot_options, &g_signal, log, progress);
  line.Clear();
  if (!result.ok()) return Fail("run", result.status());
  const bool serve = config->serve || config->route.empty();
  if (r.json) {
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& x : result->runs) runs.push_back(RunJson(x));
    std::printf("%s\n",
                nlohmann::json{{"runs", runs}, {"signalled", result->signalled}}.dump(2).c_str());
  } else if (!r.quiet) {
    for (const auto& x : result->runs) {
      std::printf("route '%s': %s (%s%s%s)\n", x.route.c_str(), x.result.c_str(), x.reason.c_str(),
                  x.detail.empty() ? "" : ": ", x.detail.c_str());
      std::printf(
          "  %lld frames in %.1f s, %.2f m by odometry; %d key switches, %d relocalizations\n",
          (long long)x.frames, x.seconds, x.distance_m, x.key_switches, x.relocalizations);
      std::printf("  %.1f velocity commands/s; %.1f ms per frame (p95 %.1f); %zu stops\n",
                  x.command_rate_hz, x.processing_ms_median, x.processing_ms_p95, x.stops.size());
      if (!x.log_path.empty()) std::printf("  record: %s\n", x.log_path.string().c_str());
    }
  }
  if (result->signalled) return serve ? 0 : 130;
  if (result->runs.empty()) {
    if (serve) return 0;
    std::fputs("navd run: no run took place\n", stderr);
    return 1;
  }
  const vmap::NavRunResult& last = result->runs.back();
  if (last.result == "success") return 0;
  if (!serve) {
    std::fprintf(stderr, "navd run: route '%s' %s: %s%s%s\n", last.route.c_str(),
                 last.result.c_str(), last.reason.c_str(), last.detail.empty() ? "" : ": ",
                 last.detail.c_str());
    return 1;
  }
  return 0;
}

int Run(DaemonCli& cli) { return FlagGiven(*cli.run, "--sim") ? RunSim(cli) : RunRobot(cli); }

int Replay(DaemonCli& cli) {
  ReplayCli& r = cli.replay_cli;
  auto config = Resolve(cli);
  if (!config.ok()) return Fail("replay", config.status());
  if (config->db.empty() || config->route.empty())
    return Usage("replay", "give the map (--db MAP.db) and the route (--route NAME)");
  vmap::ReplayOptions o;
  o.map_path = config->db;
  o.route = config->route;
  o.images_dir = r.images;
  o.odometry_file = r.odometry;
  o.fps = r.fps;
  o.route_options.family = config->features;
  o.navigator = config->navigator;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  ProgressLine line(r.quiet || r.json, 2.0);
  auto progress = [&](const vmap::ReplayFrame& f, int64_t total) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "replay: %lld/%lld frames, %s", (long long)f.frame + 1,
                  (long long)total, vmap::NavStateName(f.step.state));
    line.Show(double(f.frame) / r.fps, buf);
  };
  auto result = vmap::RunReplay(o, progress, &g_cancel);
  line.Clear();
  if (!result.ok()) {
    if (result.status().code() == vmap::StatusCode::kCancelled) {
      std::fputs("navd replay: interrupted\n", stderr);
      return 130;
    }
    return Fail("replay", result.status());
  }
  if (r.json) {
    std::printf("%s\n", vmap::ToJson(*result).dump(2).c_str());
    return 0;
  }
  std::printf("%6s  %-16s  %-9s  %-14s  %-14s  %7s  %8s\n", "frame", "name", "state", "I_P (frame)",
              "I_N (frame)", "v m/s", "omega");
  for (const auto& f : result->frames) {
    auto key = [](vmap::KeyId id, int64_t frame) {
      return id.value < 0 ? std::string("-")
                          : std::to_string(id.value) + " (" + std::to_string(frame) + ")";
    };
    // A switch names its rule where it was not the usual one-key-image step (view-ahead).
    const std::string_view rule = f.step.switch_rule;
    const std::string mark = !f.step.switched ? "" : rule == "view-ahead" ? "  switch (view-ahead)" : "  switch";
    std::printf("%6lld  %-16s  %-9s  %-14s  %-14s  %7.3f  %8.4f%s\n", (long long)f.frame,
                f.name.c_str(), vmap::NavStateName(f.step.state),
                key(f.prev_key, f.prev_key_frame).c_str(),
                key(f.next_key, f.next_key_frame).c_str(), f.step.v, f.step.omega, mark.c_str());
  }
  const auto& m = result->summary;
  std::printf(
      "%lld frames: %lld localized, %lld lost; %d key switches, %d relocalizations; %s; final "
      "state %s; %.1f ms per frame (p95 %.1f)\n",
      (long long)m.frames, (long long)m.localized_frames, (long long)m.lost_frames, m.key_switches,
      m.relocalizations,
      m.reached_end ? "reached the end" : (m.failed ? "failed" : "did not reach the end"),
      m.final_state.c_str(), m.processing_ms_median, m.processing_ms_p95);
  return 0;
}

int BenchSim(DaemonCli& cli) {
  BenchCli& b = cli.bench_cli;
  vmap::navsim::BenchSimOptions o;
  o.work_dir = b.work;
  o.worlds_dir = !b.worlds_dir.empty() ? std::filesystem::path(b.worlds_dir)
                 : std::filesystem::is_directory("data/worlds")
                     ? std::filesystem::path("data/worlds")
                     : std::filesystem::path(VMAP_WORLDS_DIR);
  if (!b.worlds.empty()) o.worlds = b.worlds;
  o.teach_max_seconds = b.max_seconds;
  o.fps = b.fps;
  o.seeds = b.seeds;
  // The bench's own lights (BenchSimOptions::conditions), with the walkers, without, or both.
  const auto lights = o.conditions;
  o.conditions.clear();
  for (const auto& c : lights) {
    if (b.occluders != "off") o.conditions.push_back({c.light_gain, true});
    if (b.occluders != "on") o.conditions.push_back({c.light_gain, false});
  }
  o.reuse_teach = b.reuse_teach;
  o.draws = b.draws;
  o.first_draw = b.first_draw;
  o.seed_set = b.set == "tune" ? vmap::navsim::SeedSet::kTune : vmap::navsim::SeedSet::kHeldOut;
  o.jobs = b.jobs;
  o.plan_only = b.plan;
  auto config = Resolve(cli);
  if (!config.ok()) return Fail("bench-sim", config.status());
  o.navigator = config->navigator;
  for (const std::string& w : o.worlds) {
    const auto file = o.worlds_dir / (w + ".yaml");
    if (!std::filesystem::exists(file))
      return Fail("bench-sim",
                  vmap::NotFound(file.string() + ": no such world file (--worlds-dir)"));
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  auto progress = [&](const std::string& text) {
    if (!b.quiet) std::fprintf(stderr, "bench-sim: %s\n", text.c_str());
  };
  auto table = vmap::navsim::RunBenchSim(o, progress, &g_cancel);
  if (!table.ok()) {
    if (table.status().code() == vmap::StatusCode::kCancelled) {
      std::fputs("navd bench-sim: interrupted\n", stderr);
      return 130;
    }
    return Fail("bench-sim", table.status());
  }
  if (b.json) {
    std::printf("%s\n", table->dump(2).c_str());
  } else {
    std::fputs(table->value("text", std::string()).c_str(), stdout);
  }
  return 0;
}

}  // namespace

void AddNavigationCommands(CLI::App& app, DaemonCli& cli) {
  RunCli& r = cli.run_cli;
  CLI::App* run = app.add_subcommand(
      "run",
      "Repeat a taught route by visual servoing: in the simulator (--sim WORLD.yaml) or with a "
      "robot and a camera (--robot URL --camera URL)");
  cli.run = run;
  run->add_option("--config", cli.config_file, "navd.yaml with defaults for the options below");
  CLI::Option* sim = run->add_option(
      "--sim", r.world,
      "World file (YAML): drive the route in the simulator and score it against the teach run's "
      "ground truth");
  CLI::Option* at = run->add_option("--start-at", r.start_at,
                                    "--sim: start this far along the taught path, m (default: "
                                    "its start)");
  CLI::Option* pose = run->add_option("--start-pose", r.start_pose,
                                      "--sim: start at this world pose x,y,theta (m, m, rad)");
  at->excludes(pose);
  run->add_option("--start-offset", r.start_offset,
                  "--sim: start off the taught path by M metres to its left (negative: right) and turned by DEG "
                  "degrees, M[,DEG] (with --start-at or the teach start)")
      ->excludes(pose);
  run->add_option("--seed", r.seed, "--sim: seed of the odometry and image noise and the occluders")
      ->capture_default_str();
  run->add_option("--odometry-error", r.odometry_error,
                  "--sim: the odometry's scale and heading error as a multiple of the simulated Pioneer's "
                  "(about 1-3 % of the distance; 0 = exact)")
      ->capture_default_str();
  run->add_option("--wheel-slip", r.wheel_slip,
                  "--sim: the wheels' slip noise as a multiple of the simulated Pioneer's (0 = none)")
      ->capture_default_str();
  run->add_option("--light", r.light,
                  "--sim: light gain of the repeat run (1 = as taught), or a light spec like "
                  "gain=0.8,ramp=0.6@30,dead=lamp2@5");
  run->add_option("--occluders", r.occluders, "--sim: people walking across the route: on or off")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  run->add_option("--fps", r.fps,
                  "Camera rate, frames/s: with --sim the simulated camera's (default 15), with "
                  "--robot the replay rate of dir:/video: cameras (the camera-fps key)");
  run->add_option("--teach-truth", r.teach_truth,
                  "--sim: ground truth of the teach run, frame,timestamp,x,y,theta CSV (default: "
                  "groundtruth.csv beside the teach frames)");
  run->add_option("--report", r.report,
                  "--sim: write the run (summary and every frame) to this JSON file");
  run->add_flag("--json", r.json, "Print the summary as JSON on stdout");
  run->add_flag("-q,--quiet", r.quiet, "No progress or summary");
  AddConfigOptions(run, cli, vmap::NavdCommand::kRun, {"camera-fps"});  // --fps sets camera-fps
  for (const char* name : {"--robot", "--camera"}) {
    if (CLI::Option* o = run->get_option_no_throw(name)) o->excludes(sim);
  }
  run->footer(
      "With --sim: exit 0 when the robot reached the end of the route and stopped within 0.5 m "
      "of the last key image's place, 1 when the run failed (the reason is printed).\n"
      "With --robot: the robot is stopped (zero velocities, motors disabled) on every exit; the "
      "run is recorded in MAP.db.runs/ (mapctl inspect lists it). Without --route, or with "
      "--serve, navd stays up with the robot stopped and waits for `run ROUTE` on its operator "
      "socket (navd status / pause / resume / stop talk to it). Exit 0 after a successful run "
      "(serve mode: after SIGTERM), 1 when the run failed or was stopped, 130 on Ctrl-C.");

  ReplayCli& p = cli.replay_cli;
  CLI::App* replay = app.add_subcommand(
      "replay",
      "Replay a folder of recorded images through the Navigator of a route, open loop and "
      "without a robot: the localization timeline (I_P, I_N) and the omega it would command");
  cli.replay = replay;
  replay->add_option("--config", cli.config_file, "navd.yaml with defaults for the options below");
  replay->add_option("--images", p.images, "Folder of PNG/JPEG images, taken in natural order")
      ->required();
  replay->add_option("--odometry", p.odometry,
                     "Odometry CSV frame,timestamp,x,y,theta (for the end-of-route rule)");
  replay->add_option("--fps", p.fps, "Frame i is at i / fps seconds")->capture_default_str();
  replay->add_flag("--json", p.json, "Print {frames: [...], summary: {...}} as JSON on stdout");
  replay->add_flag("-q,--quiet", p.quiet, "No progress");
  AddConfigOptions(replay, cli, vmap::NavdCommand::kReplay);

  BenchCli& b = cli.bench_cli;
  CLI::App* bench = app.add_subcommand(
      "bench-sim",
      "Benchmark repeat runs in the simulator: teach runs of each world mapped with every feature "
      "family, then repeat runs per family and law, start place, light and occluders; prints the "
      "table");
  cli.bench_sim = bench;
  bench->add_option("--work", b.work, "Folder for the teach recordings and maps (created)")
      ->capture_default_str();
  bench
      ->add_option("--max-seconds", b.max_seconds,
                   "Cut each teach run to this many seconds (0 = the whole path)")
      ->capture_default_str();
  bench->add_option("--worlds-dir", b.worlds_dir,
                    "Folder of the world files (default: ./data/worlds, else the source tree's)");
  bench->add_option("--world", b.worlds,
                    "World to run (repeatable; default room, corridor, room_corridor)");
  CLI::Option* fps = bench->add_option("--fps", b.fps, "Camera rate of the repeat runs, frames/s")
      ->capture_default_str();
  CLI::Option* seeds =
      bench
          ->add_option("--seeds", b.seeds,
                       "Seeds of the repeat runs (noise, walkers), comma-separated: every row runs once per seed")
          ->delimiter(',')
          ->expected(1, 1000)
          ->capture_default_str();
  CLI::Option* occluders =
      bench
          ->add_option("--occluders", b.occluders,
                       "People walking across the route in the repeat runs: on (the goals' condition), off, or "
                       "both (every light twice, with and without them)")
          ->check(CLI::IsMember({"on", "off", "both"}))
          ->capture_default_str();
  CLI::Option* draws =
      bench
          ->add_option("--draws", b.draws,
                       "The held-out evaluation: this many runs per world and family/law, each under conditions "
                       "drawn at random from --set (start in the first 40 % of the route, up to 0.1 m and 5 degrees "
                       "off it; light 0.6-1.4 with ramps, flicker and dead lamps; walkers; 10, 15 or 30 frames/s; "
                       "odometry error and wheel slip at 0.5-4 times the simulated Pioneer's), instead of the "
                       "grid of starts, lights and --seeds")
          ->check(CLI::Range(0, 10000));
  draws->excludes(fps)->excludes(seeds)->excludes(occluders);
  bench->add_option("--set", b.set,
                    "Seed set of the draws: tune (to tune on) or held-out (only ever reported); the two share no "
                    "seed")
      ->check(CLI::IsMember({"tune", "held-out"}))
      ->capture_default_str();
  bench->add_option("--first-draw", b.first_draw, "First draw number (draws --first-draw .. + --draws - 1)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  bench->add_option("--jobs,-j", b.jobs, "Runs at once (one thread each)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  bench->add_flag("--plan", b.plan,
                  "Print each run's conditions and the navd run command that repeats it, without running (the "
                  "teach maps are made when missing)");
  bench->add_flag("--reuse-teach", b.reuse_teach,
                  "Reuse a world's teach recording and maps left in --work by an earlier bench with the same "
                  "world file and teach settings (teach.json says so)");
  bench->add_flag("--json", b.json, "Print {rows: [...], summary: [...], teach: [...], text} as JSON on stdout");
  bench->add_flag("-q,--quiet", b.quiet, "No progress lines");
  bench->add_option("--config", cli.config_file,
                    "navd.yaml with navigation defaults for the options below (its db, route, features and law "
                    "are not used: the bench sets them per row)");
  // The navigation settings and tuning of every run (not the map, route, family or law: the
  // bench sets them per row).
  AddConfigOptions(bench, cli, vmap::NavdCommand::kBenchSim);
}

bool NavigationCommandParsed(const DaemonCli& cli) {
  for (const CLI::App* sub : {cli.run, cli.replay, cli.bench_sim}) {
    if (sub && sub->parsed()) return true;
  }
  return false;
}

int RunNavigationCommand(DaemonCli& cli) {
  const char* name = cli.run && cli.run->parsed()         ? "run"
                     : cli.replay && cli.replay->parsed() ? "replay"
                                                          : "bench-sim";
  try {
    if (cli.run && cli.run->parsed()) return Run(cli);
    if (cli.replay && cli.replay->parsed()) return Replay(cli);
    return BenchSim(cli);
  } catch (const std::exception& e) {  // a bug or out of memory: report, never a bare abort
    std::fprintf(stderr, "navd %s: internal error: %s\n", name, e.what());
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

// ---- navd config ----

void AddConfigCommand(CLI::App& app, DaemonCli& cli) {
  CLI::App* config = app.add_subcommand(
      "config",
      "Print navd.yaml's keys: the reference (--reference, markdown, as in docs/configuration.md), "
      "the example file (--example, navd/navd.example.yaml), or else the configuration --config "
      "FILE and --tuning resolve to, as navd.yaml text");
  cli.config = config;
  CLI::Option* reference = config->add_flag("--reference", cli.config_reference,
                                            "Print the reference of every key (markdown)");
  CLI::Option* example = config->add_flag("--example", cli.config_example,
                                          "Print the example navd.yaml (the defaults)");
  reference->excludes(example);
  CLI::Option* file =
      config->add_option("--config", cli.config_file, "navd.yaml to check and print");
  file->excludes(reference)->excludes(example);
  AddTuningOption(config, cli);
}

bool ConfigCommandParsed(const DaemonCli& cli) { return cli.config && cli.config->parsed(); }

int RunConfigCommand(DaemonCli& cli) {
  if (cli.config_reference) {
    std::fputs(vmap::NavdConfigReference().c_str(), stdout);
    return 0;
  }
  if (cli.config_example) {
    std::fputs(vmap::NavdConfigExample().c_str(), stdout);
    return 0;
  }
  auto config = Resolve(cli);
  if (!config.ok()) return Fail("config", config.status());
  std::fputs(vmap::FormatNavdConfig(*config).c_str(), stdout);
  return 0;
}

}  // namespace navd
