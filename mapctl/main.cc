// mapctl: build, inspect and check vmap maps. Each subcommand parses its options and calls one
// typed function of libmap (RunImport, RunInspect, RunCheck); errors become a message naming the
// file and the problem, and a non-zero exit code.
//
// Exit codes: 0 success; 1 the command failed; 2 bad command line; 3 `check` found problems;
// 130 interrupted (Ctrl-C).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "libmap/matching/match.h"
#include "libmap/ops/import.h"
#include "libmap/ops/inspect.h"
#include "libmap/store/map_store.h"
#include "mapctl/progress.h"

namespace {

std::atomic<bool> g_cancel{false};

extern "C" void OnInterrupt(int) { g_cancel.store(true); }

// Ctrl-C / SIGTERM ask the running command to stop and roll back; a second one kills.
void InstallInterruptHandler() {
  struct sigaction sa {};
  sa.sa_handler = OnInterrupt;
  sa.sa_flags = SA_RESETHAND;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;
constexpr int kExitProblems = 3;
constexpr int kExitInterrupted = 130;

int ReportError(const std::string& command, const vmap::Status& st, bool json) {
  if (json) {
    std::cout << nlohmann::json{{"ok", false}, {"error", st.message()}, {"code", vmap::StatusCodeName(st.code())}}.dump(2)
              << "\n";
  }
  std::cerr << "mapctl " << command << ": error: " << st.message() << "\n";
  return st.code() == vmap::StatusCode::kCancelled ? kExitInterrupted : kExitFailed;
}

vmap::cli::Progress::Mode ProgressMode(bool quiet) {
  return quiet ? vmap::cli::Progress::Mode::kNone : vmap::cli::Progress::Mode::kAuto;
}

struct GlobalFlags {
  bool quiet = false;
};

// ---- import ----
void AddImport(CLI::App& app, const GlobalFlags& global, std::function<int()>* run) {
  auto* cmd = app.add_subcommand("import", "Import a teach sequence (image folder or video) into a map");
  auto o = std::make_shared<vmap::ImportOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", o->map_path, "Map database file (created when missing)")->required();
  cmd->add_option("--name", o->name, "Name of the new sequence (unique in the map)")->required();
  auto* images = cmd->add_option("--images", o->images_dir,
                                 "Folder of PNG/JPEG frames, imported in natural order (img2 before img10)");
  auto* video = cmd->add_option("--video", o->video_file, "Video file, decoded by OpenCV; frames stored as PNG");
  images->excludes(video);
  cmd->add_option("--camera", o->camera_file,
                  "Calibration YAML: OpenCV FileStorage or ROS camera_info (image_width, image_height, "
                  "camera_matrix, distortion_coefficients)");
  cmd->add_option("--odometry", o->odometry_file,
                  "Odometry CSV with header frame,timestamp,x,y,theta (frame = file name or index; "
                  "metres, radians, seconds); frames without a row have unknown odometry");
  cmd->add_option("--every", o->every, "Keep every N-th frame of the source")->check(CLI::PositiveNumber)
      ->default_val(1);
  cmd->add_option("--max-frames", o->max_frames, "Import at most N frames (0 = all)")
      ->check(CLI::NonNegativeNumber)->default_val(0);
  cmd->add_flag("--replace", o->replace, "Replace an existing sequence of the same name (atomically)");
  cmd->add_flag("--reference", o->reference,
                "Store each image's absolute path, size and SHA-256 instead of its bytes (long runs); "
                "reading a moved or changed file is then an error");
  cmd->add_flag("--json", *json, "Print the result as one JSON object on stdout");
  cmd->footer(
      "The import is one transaction: an error or an interruption leaves MAP unchanged.\n"
      "Example: mapctl import map.db --name hall --images run1/frames --odometry run1/odometry.csv "
      "--camera run1/camera.yaml");
  *run = [o, json, &global, cmd]() -> int {
    (void)cmd;
    InstallInterruptHandler();
    vmap::cli::Progress progress("import", "frames", ProgressMode(global.quiet || *json));
    auto result = vmap::RunImport(*o, [&](int64_t done, int64_t total) { progress.Update(done, total); },
                                  &g_cancel);
    progress.Finish();
    if (!result.ok()) return ReportError("import", result.status(), *json);
    const auto& r = *result;
    if (*json) {
      std::cout << nlohmann::json{{"ok", true},
                                  {"map", o->map_path.string()},
                                  {"sequence", o->name},
                                  {"frames", r.frames},
                                  {"odometry_frames", r.odometry_frames},
                                  {"width", r.width},
                                  {"height", r.height},
                                  {"image_bytes", r.image_bytes},
                                  {"replaced", r.replaced},
                                  {"created_map", r.created_map},
                                  {"seconds", r.seconds}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("imported %lld frames (%dx%d, %lld with odometry) into sequence '%s' of %s in %.1f s%s\n",
                  static_cast<long long>(r.frames), r.width, r.height, static_cast<long long>(r.odometry_frames),
                  o->name.c_str(), o->map_path.c_str(), r.seconds, r.replaced ? " (replaced)" : "");
    }
    return 0;
  };
}

// ---- inspect ----
void AddInspect(CLI::App& app, std::function<int()>* run) {
  auto* cmd = app.add_subcommand("inspect", "Summarize a map: schema version, sequences, cameras, odometry");
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", *path, "Map database file")->required();
  cmd->add_flag("--json", *json, "Print one JSON object (schema_version, sequences: [...]) on stdout");
  *run = [path, json]() -> int {
    auto s = vmap::RunInspect(*path);
    if (!s.ok()) return ReportError("inspect", s.status(), *json);
    if (*json) std::cout << vmap::SummaryToJson(*s).dump(2) << "\n";
    else std::cout << vmap::SummaryToText(*s);
    return 0;
  };
}

// ---- check ----
void AddCheck(CLI::App& app, const GlobalFlags& global, std::function<int()>* run) {
  auto* cmd = app.add_subcommand(
      "check", "Check a map: SQLite integrity, foreign keys, and vmap's own consistency rules "
               "(frame order and sizes, stored and referenced images against their SHA-256)");
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", *path, "Map database file")->required();
  cmd->add_flag("--json", *json, "Print {ok, problems: [...]} on stdout");
  cmd->footer("Exit code 0 when the map is clean, 3 when problems were found, 1 when it cannot be read.");
  *run = [path, json, &global]() -> int {
    vmap::cli::Progress progress("check", "frames", ProgressMode(global.quiet || *json));
    auto r = vmap::RunCheck(*path, [&](int64_t d, int64_t t) { progress.Update(d, t); });
    progress.Finish();
    if (!r.ok()) return ReportError("check", r.status(), *json);
    if (*json) {
      std::cout << nlohmann::json{{"ok", r->problems.empty()},
                                  {"path", *path},
                                  {"schema_version", r->schema_version},
                                  {"frames_checked", r->frames_checked},
                                  {"problems", r->problems}}
                       .dump(2)
                << "\n";
    } else if (r->problems.empty()) {
      std::printf("%s: ok (schema version %d, %lld frames checked)\n", path->c_str(), r->schema_version,
                  static_cast<long long>(r->frames_checked));
    } else {
      std::printf("%s: %zu problem%s found\n", path->c_str(), r->problems.size(), r->problems.size() == 1 ? "" : "s");
      for (const auto& p : r->problems) std::printf("  - %s\n", p.c_str());
    }
    return r->problems.empty() ? 0 : kExitProblems;
  };
}

// ---- match ----
void AddMatch(CLI::App& app, std::function<int()>* run) {
  auto* cmd = app.add_subcommand(
      "match", "Match two or three images with one feature family and print the counts at each stage");
  auto images = std::make_shared<std::vector<std::string>>();
  auto features = std::make_shared<std::string>();
  auto points_mode = std::make_shared<std::string>("match");
  auto camera = std::make_shared<std::string>();
  auto draw = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("images", *images, "A.png B.png [C.png] (PNG or JPEG)")->required()->expected(2, 3);
  cmd->add_option("--features", *features, "mi | lines | points | lines+points")
      ->required()
      ->check(CLI::IsMember({"mi", "lines", "points", "lines+points"}));
  cmd->add_option("--points-mode", *points_mode,
                  "match: ORB ratio test + cross-check (wide baseline); track: FAST + KLT from A into B")
      ->check(CLI::IsMember({"match", "track"}))
      ->default_val("match");
  cmd->add_option("--camera", *camera,
                  "Calibration YAML (OpenCV or ROS); without it f = image width, centred principal point");
  cmd->add_option("--draw", *draw, "Write a PNG with the images side by side and the matches drawn");
  cmd->add_flag("--json", *json, "Print one JSON object: {features, lines, points, mi} (the fields that apply)");
  cmd->footer(
      "lines: matched = A-B matches; with C, three_view = A-B-C chains and inliers = trifocal RANSAC inliers.\n"
      "points: matched = A-B matches (or KLT tracks), inliers = 5-point essential RANSAC inliers.\n"
      "mi: mutual information after 3-level registration of B to A, and the shift (B(x + shift) ~ A(x)).");
  *run = [=]() -> int {
    vmap::MatchOptions o;
    for (const auto& i : *images) o.images.emplace_back(i);
    auto f = vmap::ParseMatchFeatures(*features);
    if (!f.ok()) return ReportError("match", f.status(), *json);
    o.features = *f;
    o.points_mode = *points_mode == "track" ? vmap::PointsMode::kTrack : vmap::PointsMode::kMatch;
    if (!camera->empty()) o.camera_file = *camera;
    if (!draw->empty()) o.draw_file = *draw;
    auto r = vmap::RunMatch(o);
    if (!r.ok()) return ReportError("match", r.status(), *json);
    if (*json) std::cout << vmap::ToJson(*r).dump(2) << "\n";
    else std::cout << vmap::ToText(*r);
    return 0;
  };
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"mapctl: build, inspect and check vmap visual-memory maps"};
  app.set_version_flag("--version", std::string("mapctl (vmap) ") + VMAP_VERSION + ", map schema version " +
                                        std::to_string(vmap::LatestSchemaVersion()));
  app.require_subcommand(1);
  GlobalFlags global;
  app.add_flag("-q,--quiet", global.quiet, "No progress output");
  app.footer("Run 'mapctl COMMAND --help' for the options of a command.\n"
             "Exit codes: 0 ok, 1 failed, 2 bad usage, 3 check found problems, 130 interrupted.");
  std::function<int()> run_import, run_inspect, run_check;
  std::function<int()> run_match;
  AddImport(app, global, &run_import);
  AddInspect(app, &run_inspect);
  AddCheck(app, global, &run_check);
  AddMatch(app, &run_match);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitUsage;
  }
  if (app.got_subcommand("import")) return run_import();
  if (app.got_subcommand("inspect")) return run_inspect();
  if (app.got_subcommand("check")) return run_check();
  if (app.got_subcommand("match")) return run_match();
  return kExitUsage;
}
