// navd: the daemon on the robot. It records teach runs (`navd record --sim WORLD.yaml` in the
// simulator, `navd record --robot URL` with the Pioneer) and repeats a route by visual servoing
// (`navd run`, in the simulator or with the robot; `navd replay` open loop over recorded images).
// This file only parses options and reports; the work is done by typed library functions.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "libmap/io/calibration.h"
#include "libmap/sim/record.h"
#include "navd/daemon_cli.h"
#include "navd/plot_cli.h"

namespace {

// Set by SIGINT/SIGTERM; the recorder polls it between frames.
std::atomic<bool> g_interrupted{false};  // NOLINT: the one process-wide signal flag
void OnSignal(int) { g_interrupted.store(true); }

int RunRecord(const vmap::sim::RecordSimOptions& options, bool json, bool quiet) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // A live counter on a terminal only; logs and pipes get the summary alone.
  const bool live = !quiet && !json && ::isatty(STDERR_FILENO);
  auto progress = [&](int64_t frames, double seconds) {
    if (live && frames % 15 == 0)
      std::fprintf(stderr, "\rrecording: %lld frames, %.1f s", (long long)frames, seconds);
  };
  auto result = vmap::sim::RunRecordSim(options, progress, &g_interrupted);
  if (live) std::fputs("\r\033[K", stderr);
  if (!result.ok()) {
    // The simulated robot is stopped by the recorder before it returns: report only.
    std::fprintf(stderr, "navd record: %s\n", result.status().ToString().c_str());
    return result.status().code() == vmap::StatusCode::kCancelled ? 130 : 1;
  }
  const auto& r = *result;
  if (json) {
    nlohmann::json j = {{"world", r.world},
                        {"path", r.path},
                        {"out", options.out_dir.string()},
                        {"frames", r.frames},
                        {"sim_seconds", r.sim_seconds},
                        {"path_length_m", r.path_length},
                        {"distance_m", r.distance},
                        {"reached_end", r.reached_end},
                        {"odometry_drift_m", r.odometry_drift},
                        {"max_path_error_m", r.max_path_error},
                        {"wall_seconds", r.wall_seconds}};
    std::printf("%s\n", j.dump(2).c_str());
  } else if (!quiet) {
    std::printf("recorded %lld frames of path '%s' in world '%s' to %s\n", (long long)r.frames,
                r.path.c_str(), r.world.c_str(), options.out_dir.string().c_str());
    std::printf("  %.1f s simulated in %.1f s; drove %.2f m of %.2f m%s; odometry drift %.3f m\n",
                r.sim_seconds, r.wall_seconds, r.distance, r.path_length,
                r.reached_end ? "" : " (stopped early)", r.odometry_drift);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "navd: vmap navigation daemon (records teach runs and repeats routes by visual servoing)"};
  app.set_version_flag("--version", std::string("navd (vmap) ") + VMAP_VERSION);

  vmap::sim::RecordSimOptions rec;
  bool json = false, quiet = false;
  std::string world, out, camera_file;
  CLI::App* record = app.add_subcommand(
      "record", "Record a teach run: images, odometry, ground truth, calibration");
  // Not ->required(): `record --robot` (daemon_cli.h) records without a world; RunRecordSim
  // names a missing --sim.
  record->add_option("--sim", world, "World file (YAML) of the simulator to drive in");
  record->add_option("--path", rec.path_name, "Teach path of the world (default: its first)");
  record
      ->add_option("--out", out,
                   "Output folder: frames/, odometry.csv, groundtruth.csv, camera.yaml")
      ->required();
  record->add_option("--fps", rec.fps, "Frames per second")->capture_default_str();
  record->add_option("--speed", rec.speed, "Cruise speed, m/s")->capture_default_str();
  record->add_option("--seed", rec.seed, "Seed of the odometry, sonar and image noise")
      ->capture_default_str();
  record->add_option("--light", rec.light,
                     "Light changes: gain=G,offset=O,flicker=F,ramp=G@T,dead=LAMP[@T]");
  record->add_flag("--color", rec.color, "Colour (BGR) frames instead of grey");
  record->add_option("--noise", rec.noise_sigma, "Sensor noise, grey levels")
      ->capture_default_str();
  record->add_option("--exposure", rec.exposure, "Exposure (s) for motion blur; 0 = none")
      ->capture_default_str();
  record->add_option("--max-seconds", rec.max_seconds,
                     "Stop after this much simulated time (0 = whole path)");
  record->add_option("--camera", camera_file,
                     "Calibration YAML (OpenCV or ROS) of the simulated camera");
  record->add_option("--camera-height", rec.camera.mount.height, "Camera height above the floor, m")
      ->capture_default_str();
  record
      ->add_option("--camera-delta", rec.camera.mount.delta,
                   "Camera offset ahead of the rotation centre, m")
      ->capture_default_str();
  record->add_flag("--force", rec.overwrite, "Replace an earlier recording in the output folder");
  record->add_flag("--json", json, "Print a JSON summary on stdout");
  record->add_flag("-q,--quiet", quiet, "No progress or summary");
  navd::DaemonCli daemon_cli;  // record --robot and the operator-socket clients (daemon_cli.h)
  navd::AddRecordRobotOptions(record, daemon_cli);
  navd::AddDaemonCommands(app, daemon_cli);
  navd::AddNavigationCommands(app, daemon_cli);
  navd::AddConfigCommand(app, daemon_cli);
  navd::PlotCli plot_cli;  // navd plot RUN.json OUT.svg|png (plot_cli.h)
  navd::AddPlotCommand(app, &plot_cli);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every bad command line exits 2 (CLI11 has a code per error).
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (record->parsed()) {
    if (navd::RecordWantsRobot(daemon_cli)) return navd::RunRecordRobotCommand(daemon_cli);
    rec.world_file = world;
    rec.out_dir = out;
    if (!camera_file.empty()) {
      auto camera = vmap::LoadCameraYaml(camera_file);
      if (!camera.ok()) {
        std::fprintf(stderr, "navd record: %s\n", camera.status().ToString().c_str());
        return 1;
      }
      rec.camera.intrinsics = *camera;
    }
    try {
      return RunRecord(rec, json, quiet);
    } catch (const std::exception& e) {  // a bug or out of memory: report, never a bare abort
      std::fprintf(stderr, "navd record: internal error: %s\n", e.what());
      return 1;
    }
  }
  if (navd::DaemonCommandParsed(daemon_cli)) return navd::RunDaemonCommand(daemon_cli);
  if (navd::NavigationCommandParsed(daemon_cli)) return navd::RunNavigationCommand(daemon_cli);
  if (navd::ConfigCommandParsed(daemon_cli)) return navd::RunConfigCommand(daemon_cli);
  if (plot_cli.command->parsed()) return navd::RunPlotCommand(plot_cli);
  std::fputs(app.help().c_str(), stdout);
  return 0;
}
