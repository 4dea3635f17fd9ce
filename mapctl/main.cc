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
#include "libmap/mapping/contact_sheet.h"
#include "libmap/mapping/select_keys.h"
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
  *run = [o, json, &global]() -> int {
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
  auto* cmd = app.add_subcommand(
      "inspect", "Summarize a map: schema version, sequences, cameras, odometry, key images, routes, "
                 "and the navigation runs navd recorded beside it (MAP.db.runs/)");
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", *path, "Map database file")->required();
  cmd->add_flag("--json", *json,
                "Print one JSON object (schema_version, sequences: [...], routes: [...], runs: [...]) on stdout");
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

// ---- select-keys ----
void AddSelectKeys(CLI::App& app, const GlobalFlags& global, std::function<int()>* run) {
  auto* cmd = app.add_subcommand(
      "select-keys", "Choose the key images of a sequence (the visual memory) with one feature family");
  auto o = std::make_shared<vmap::SelectKeysOptions>();
  auto family = std::make_shared<std::string>("lines+points");
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", o->map_path, "Map database file")->required();
  cmd->add_option("--sequence", o->sequence, "Sequence to select key images from")->required();
  cmd->add_option("--features", *family,
                  "Feature family and its selection rule: mi (5.2.2), lines (6.2.2), lines+points (7.2.1)")
      ->check(CLI::IsMember({"mi", "lines", "lines+points"}))
      ->capture_default_str();
  cmd->add_option("--route", o->route, "Name of the route to write (default: the sequence's name)");
  auto& th = o->thresholds;
  cmd->add_option("--min-lines", th.min_lines, "lines: new key image when fewer lines survive three-view matching")
      ->capture_default_str();
  cmd->add_option("--min-inlier-ratio", th.min_inlier_ratio,
                  "lines: new key image when the trifocal RANSAC inlier ratio is lower")
      ->capture_default_str();
  cmd->add_option("--min-features", th.min_features,
                  "lines+points: new key image when lines + points tracked fall below this (epsilon)")
      ->capture_default_str();
  cmd->add_option("--min-mi-ratio", th.min_mi_ratio, "mi: new key image when MI(I_c, I_k) / MI(I_k, I_k) is lower")
      ->capture_default_str();
  cmd->add_option("--max-shift", th.max_shift_fraction,
                  "mi: new key image when the registration shift exceeds this fraction of the width")
      ->capture_default_str();
  cmd->add_option("--mi-downscale", th.mi_downscale, "mi: compute MI on images reduced by this factor")
      ->capture_default_str();
  cmd->add_option("--max-threshold-fraction", th.max_threshold_fraction,
                  "lines, lines+points: thresholds are at most this fraction of the key image's own features "
                  "(low-texture views)")
      ->capture_default_str();
  cmd->add_option("--max-spacing", th.max_spacing_m,
                  "all families: consecutive key images at most this many metres apart along the odometry (0 = no cap)")
      ->capture_default_str();
  cmd->add_option("--max-rotation", th.max_rotation_rad,
                  "all families: consecutive key images at most this many radians of odometry heading apart (0 = no cap)")
      ->capture_default_str();
  cmd->add_option("--max-orb-points", o->max_orb_points,
                  "lines+points: ORB descriptors kept per key image for initial localization")
      ->capture_default_str();
  cmd->add_option("--threads", o->prepare_threads,
                  "Threads decoding frames and detecting features ahead of the tracking (the selection "
                  "does not depend on it)")
      ->capture_default_str();
  cmd->add_flag("--json", *json, "Print the result as one JSON object on stdout");
  cmd->footer("Re-running replaces the sequence's key images, edges and route in one transaction;\n"
              "an error or Ctrl-C leaves the previous selection intact.");
  *run = [o, family, json, &global]() -> int {
    auto f = vmap::ParseKeyFamily(*family);
    if (!f.ok()) return ReportError("select-keys", f.status(), *json);
    o->family = *f;
    InstallInterruptHandler();
    vmap::cli::Progress progress("select-keys", "frames", ProgressMode(global.quiet || *json));
    auto r = vmap::RunSelectKeys(*o, [&](int64_t d, int64_t t) { progress.Update(d, t); }, &g_cancel);
    progress.Finish();
    if (!r.ok()) return ReportError("select-keys", r.status(), *json);
    double spacing = 0.0;
    for (double d : r->spacing_m) spacing += d;
    if (!r->spacing_m.empty()) spacing /= double(r->spacing_m.size());
    if (*json) {
      std::cout << nlohmann::json{{"ok", true},
                                  {"sequence", o->sequence},
                                  {"features", *family},
                                  {"route", r->route},
                                  {"frames", r->frames_read},
                                  {"key_images", r->key_frames.size()},
                                  {"key_frames", r->key_frames},
                                  {"shared_features", r->shared},
                                  {"thresholds", r->thresholds},
                                  {"forced", r->forced},
                                  {"spacing_m", r->spacing_m},
                                  {"replaced", r->replaced},
                                  {"camera_assumed", r->camera_assumed},
                                  {"seconds", r->seconds},
                                  {"frames_per_second", r->frames_per_second}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("selected %zu key images from %lld frames of '%s' (%s) in %.1f s, %.1f frames/s%s\n",
                  r->key_frames.size(), static_cast<long long>(r->frames_read), o->sequence.c_str(), family->c_str(),
                  r->seconds, r->frames_per_second, r->replaced ? " (replaced the previous selection)" : "");
      if (!r->spacing_m.empty()) std::printf("  key images %.2f m apart on average\n", spacing);
      std::printf("  route '%s' written\n", r->route.c_str());
      if (r->camera_assumed) std::printf("  note: the sequence has no calibration; a focal length of the image width was assumed\n");
    }
    return 0;
  };
}

// ---- export ----
void AddExport(CLI::App& app, std::function<int()>* run) {
  auto* cmd = app.add_subcommand("export", "Export from a map: the key images of a sequence as a contact sheet");
  auto o = std::make_shared<vmap::ContactSheetOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", o->map_path, "Map database file")->required();
  cmd->add_option("--sequence", o->sequence, "Sequence whose key images to export")->required();
  cmd->add_option("--contact-sheet", o->output, "Write the key images as a labelled grid (PNG)")->required();
  cmd->add_option("--columns", o->columns, "Images per row")->capture_default_str();
  cmd->add_option("--thumb-width", o->thumb_width, "Width of each image, pixels")->capture_default_str();
  cmd->add_flag("--json", *json, "Print the result as one JSON object on stdout");
  *run = [o, json]() -> int {
    auto r = vmap::RunExportContactSheet(*o);
    if (!r.ok()) return ReportError("export", r.status(), *json);
    if (*json) {
      std::cout << nlohmann::json{{"ok", true}, {"contact_sheet", o->output.string()}, {"key_images", r->key_images},
                                  {"width", r->width}, {"height", r->height}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("wrote %d key images of '%s' to %s (%dx%d)\n", r->key_images, o->sequence.c_str(),
                  o->output.c_str(), r->width, r->height);
    }
    return 0;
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
  std::function<int()> run_match, run_select_keys, run_export;
  AddImport(app, global, &run_import);
  AddInspect(app, &run_inspect);
  AddCheck(app, global, &run_check);
  AddMatch(app, &run_match);
  AddSelectKeys(app, global, &run_select_keys);
  AddExport(app, &run_export);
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
  if (app.got_subcommand("select-keys")) return run_select_keys();
  if (app.got_subcommand("export")) return run_export();
  return kExitUsage;
}
