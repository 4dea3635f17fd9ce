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

#include "libmap/graph/graph_export.h"
#include "libmap/graph/graph_ops.h"
#include "libmap/graph/link.h"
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
  auto* cmd = app.add_subcommand(
      "export", "Export from a map: the key images of a sequence as a contact sheet, or the graph as SVG / DOT");
  auto o = std::make_shared<vmap::ContactSheetOptions>();
  auto g = std::make_shared<vmap::GraphExportOptions>();
  auto graph_out = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", o->map_path, "Map database file")->required();
  cmd->add_option("--sequence", o->sequence, "Sequence whose key images to export (with --contact-sheet)");
  auto* sheet = cmd->add_option("--contact-sheet", o->output, "Write the key images as a labelled grid (PNG)");
  auto* graph = cmd->add_option("--graph", *graph_out,
                                "Write the graph: OUT.svg (laid out by Graphviz) or OUT.dot; runs in colour, junctions "
                                "bold red with their evidence, manual links blue, places as labelled boxes");
  sheet->excludes(graph);
  cmd->add_option("--route", g->route, "With --graph: draw this route (taught or planned) over the graph");
  cmd->add_option("--features", g->family, "With --graph: only the key images of this family")
      ->check(CLI::IsMember({"mi", "lines", "lines+points"}));
  cmd->add_option("--columns", o->columns, "Images per row")->capture_default_str();
  cmd->add_option("--thumb-width", o->thumb_width, "Width of each image, pixels")->capture_default_str();
  cmd->add_flag("--json", *json, "Print the result as one JSON object on stdout");
  cmd->footer("Examples:\n  mapctl export map.db --sequence hall --contact-sheet hall.png\n"
              "  mapctl export map.db --graph graph.svg --route to_kitchen");
  *run = [o, g, graph_out, json]() -> int {
    if (!graph_out->empty()) {
      g->map_path = o->map_path;
      g->output = *graph_out;
      auto r = vmap::RunExportGraph(*g);
      if (!r.ok()) return ReportError("export", r.status(), *json);
      if (*json) {
        std::cout << nlohmann::json{{"ok", true}, {"graph", *graph_out}, {"format", r->format}, {"nodes", r->nodes},
                                    {"edges", r->edges}, {"junctions", r->junctions}, {"route_keys", r->route_keys}}
                         .dump(2)
                  << "\n";
      } else {
        std::printf("wrote the graph (%lld key images, %lld edges, %lld junctions) to %s\n",
                    static_cast<long long>(r->nodes), static_cast<long long>(r->edges),
                    static_cast<long long>(r->junctions), graph_out->c_str());
      }
      return 0;
    }
    if (o->output.empty() || o->sequence.empty()) {
      return ReportError("export", vmap::InvalidArgument("give --sequence NAME --contact-sheet OUT.png, or --graph OUT.svg"),
                         *json);
    }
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

// ---- link / unlink ----
nlohmann::json LinkToJson(const vmap::FoundLink& l) {
  return {{"from", l.from_name}, {"to", l.to_name}, {"from_key", l.from.value}, {"to_key", l.to.value},
          {"cost", l.cost}, {"role", l.evidence.role}, {"method", l.evidence.method},
          {"verification", l.evidence.verification}, {"matches", l.evidence.matches},
          {"inliers", l.evidence.inliers}, {"consistent_pairs", l.evidence.consistent_pairs},
          {"slope", l.evidence.slope}, {"score", l.evidence.score}};
}

void PrintLink(const char* verb, const vmap::FoundLink& l) {
  std::printf("  %s %s -> %s  %s, %s %lld/%lld, %lld consistent pairs, score %.2f, cost %.2f m\n", verb,
              l.from_name.c_str(), l.to_name.c_str(), l.evidence.role.c_str(), l.evidence.verification.c_str(),
              static_cast<long long>(l.evidence.inliers), static_cast<long long>(l.evidence.matches),
              static_cast<long long>(l.evidence.consistent_pairs), l.evidence.score, l.cost);
}

void AddLink(CLI::App& app, const GlobalFlags& global, std::function<int()>* run) {
  auto* cmd = app.add_subcommand(
      "link", "Join teach runs: find junctions automatically (--auto), or link two key images by hand (A B)");
  auto o = std::make_shared<vmap::LinkOptions>();
  auto m = std::make_shared<vmap::ManualLinkOptions>();
  auto nodes = std::make_shared<std::vector<std::string>>();
  auto autom = std::make_shared<bool>(false);
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", o->map_path, "Map database file")->required();
  cmd->add_option("nodes", *nodes, "A B: link key image A to B by hand (a place, SEQUENCE:INDEX or a key id)")
      ->expected(0, 2);
  cmd->add_flag("--auto", *autom,
                "Find every junction between runs of the same family (and loops within a run), replacing the earlier "
                "automatic ones");
  cmd->add_flag("--dry-run", o->dry_run, "List what would be added; write nothing");
  cmd->add_flag("--both-ways", m->both_ways, "By hand: also link B to A");
  cmd->add_option("--cost", m->cost, "By hand: the edge's cost in metres (default: from the pair's overlap)");
  cmd->add_option("--features", o->family, "--auto: only this family's key images")
      ->check(CLI::IsMember({"mi", "lines", "lines+points"}));
  cmd->add_option("--shortlist", o->shortlist, "--auto: candidates per key image by global similarity")
      ->capture_default_str();
  cmd->add_option("--min-similarity", o->min_similarity, "--auto: thumbnail correlation a candidate needs")
      ->capture_default_str();
  cmd->add_option("--min-consistent-pairs", o->min_consistent_pairs,
                  "--auto: verified consecutive pairs a shared stretch needs")
      ->capture_default_str();
  cmd->add_option("--loop-separation", o->loop_min_separation_m,
                  "--auto: key images of one run at least this many metres apart along it may close a loop")
      ->capture_default_str();
  cmd->add_option("--loop-drift", o->loop_drift,
                  "--auto: within one run, a loop closes only where its odometry puts the two visits within "
                  "--place-radius plus this fraction of the distance driven between them")
      ->capture_default_str();
  cmd->add_option("--place-radius", o->place_radius_m,
                  "--auto: a pair is one place where it matches as well as each key image matches its own run's "
                  "key image this many metres away")
      ->capture_default_str();
  cmd->add_option("--min-point-inliers", o->min_point_inliers,
                  "--auto: essential-matrix RANSAC inliers of ORB points a pair needs (every family)")
      ->capture_default_str();
  cmd->add_option("--max-yaw", o->max_yaw_rad,
                  "--auto: views turned further apart than this (rad) are not one place")
      ->capture_default_str();
  cmd->add_option("--min-inlier-ratio", o->min_point_inlier_ratio, "--auto: inliers / ORB matches")
      ->capture_default_str();
  cmd->add_option("--min-line-matches", o->min_line_matches, "--auto, lines: verified LBD matches a pair needs")
      ->capture_default_str();
  cmd->add_option("--min-mi-ratio", o->min_mi_ratio, "--auto, mi: registered MI over the key image's own")
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "--auto: threads decoding and verifying")->capture_default_str();
  cmd->add_flag("--report-pairs", o->report_pairs, "--auto with --json: also list every pair verified (\"pairs\")");
  cmd->add_flag("--json", *json, "Print the result as one JSON object on stdout");
  cmd->footer(
      "--auto is one transaction: an error or Ctrl-C leaves the map as it was. Manual links are kept, and\n"
      "pairs removed with 'mapctl unlink' are never linked again by --auto.\n"
      "Examples:\n  mapctl link map.db --auto --dry-run\n  mapctl link map.db hall:12 corridor:3 --both-ways");
  *run = [o, m, nodes, autom, json, &global]() -> int {
    if (*autom == !nodes->empty() || (!*autom && nodes->size() != 2)) {
      return ReportError("link", vmap::InvalidArgument("give --auto, or two nodes A B"), *json);
    }
    if (!*autom) {
      m->map_path = o->map_path;
      m->from = (*nodes)[0];
      m->to = (*nodes)[1];
      m->dry_run = o->dry_run;
      auto r = vmap::RunLinkManual(*m);
      if (!r.ok()) return ReportError("link", r.status(), *json);
      if (*json) {
        nlohmann::json links = nlohmann::json::array();
        for (const auto& l : r->links) links.push_back(LinkToJson(l));
        std::cout << nlohmann::json{{"ok", true}, {"dry_run", o->dry_run}, {"links", links}}.dump(2) << "\n";
      } else {
        for (const auto& l : r->links) PrintLink(o->dry_run ? "would link" : "linked", l);
      }
      return 0;
    }
    InstallInterruptHandler();
    vmap::cli::Progress progress("link", "key images", ProgressMode(global.quiet || *json));
    auto r = vmap::RunLinkAuto(*o, [&](int64_t d, int64_t t) { progress.Update(d, t); }, &g_cancel);
    progress.Finish();
    if (!r.ok()) return ReportError("link", r.status(), *json);
    if (*json) {
      nlohmann::json links = nlohmann::json::array();
      for (const auto& l : r->junctions) links.push_back(LinkToJson(l));
      nlohmann::json pairs = nlohmann::json::array();
      for (const auto& p : r->pairs) {
        pairs.push_back({{"a", p.a_name}, {"b", p.b_name}, {"a_key", p.a.value}, {"b_key", p.b.value},
                         {"accepted", p.accepted}, {"rejected", p.rejected}, {"parallax", p.parallax},
                         {"matches", p.evidence.matches}, {"inliers", p.evidence.inliers},
                         {"score", p.evidence.score}});
      }
      std::cout << nlohmann::json{{"ok", true},
                                  {"dry_run", o->dry_run},
                                  {"pairs", pairs},
                                  {"key_images", r->key_images},
                                  {"pairs_shortlisted", r->pairs_shortlisted},
                                  {"pairs_verified", r->pairs_verified},
                                  {"pairs_accepted", r->pairs_accepted},
                                  {"stretches", r->stretches},
                                  {"junctions", links},
                                  {"removed", r->removed},
                                  {"skipped_rejected", r->skipped_rejected},
                                  {"skipped_manual", r->skipped_manual},
                                  {"seconds", r->seconds},
                                  {"key_images_per_second", r->key_images_per_second}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("%s %zu junction edges from %lld shared stretches (%lld key images, %lld pairs verified, %lld "
                  "accepted) in %.1f s%s\n",
                  o->dry_run ? "would add" : "added", r->junctions.size(), static_cast<long long>(r->stretches),
                  static_cast<long long>(r->key_images), static_cast<long long>(r->pairs_verified),
                  static_cast<long long>(r->pairs_accepted), r->seconds,
                  o->dry_run ? " (dry run: nothing written)" : "");
      for (const auto& l : r->junctions) PrintLink("", l);
      if (r->removed > 0) std::printf("  replaced %lld earlier automatic junction edges\n", static_cast<long long>(r->removed));
      if (r->skipped_rejected > 0) {
        std::printf("  %lld left out: unlinked by hand (mapctl unlink)\n", static_cast<long long>(r->skipped_rejected));
      }
      if (r->skipped_manual > 0) {
        std::printf("  %lld left out: a manual link joins the pair\n", static_cast<long long>(r->skipped_manual));
      }
    }
    return 0;
  };
}

void AddUnlink(CLI::App& app, std::function<int()>* run) {
  auto* cmd = app.add_subcommand(
      "unlink", "Remove the junction and manual edges A -> B, and keep link --auto from adding them again");
  auto m = std::make_shared<vmap::ManualLinkOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", m->map_path, "Map database file")->required();
  cmd->add_option("from", m->from, "A: a place, SEQUENCE:INDEX or a key id")->required();
  cmd->add_option("to", m->to, "B")->required();
  cmd->add_flag("--both-ways", m->both_ways, "Also remove B -> A");
  cmd->add_flag("--dry-run", m->dry_run, "List what would be removed; write nothing");
  cmd->add_flag("--json", *json, "Print the result as one JSON object on stdout");
  *run = [m, json]() -> int {
    auto r = vmap::RunUnlink(*m);
    if (!r.ok()) return ReportError("unlink", r.status(), *json);
    if (*json) {
      nlohmann::json links = nlohmann::json::array();
      for (const auto& l : r->links) links.push_back({{"from", l.from_name}, {"to", l.to_name}, {"cost", l.cost}});
      std::cout << nlohmann::json{{"ok", true}, {"dry_run", m->dry_run}, {"removed", links}, {"rejected", r->rejected}}
                       .dump(2)
                << "\n";
    } else {
      for (const auto& l : r->links) {
        std::printf("  %s %s -> %s\n", m->dry_run ? "would remove" : "removed", l.from_name.c_str(), l.to_name.c_str());
      }
    }
    return 0;
  };
}

// ---- plan ----
void AddPlan(CLI::App& app, std::function<int()>* run) {
  auto* cmd = app.add_subcommand("plan", "Plan the cheapest route through the graph, across junctions");
  auto o = std::make_shared<vmap::PlanOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", o->map_path, "Map database file")->required();
  cmd->add_option("--from", o->from, "Start: a place, SEQUENCE:INDEX or a key id")->required();
  cmd->add_option("--to", o->to, "Goal: a place, SEQUENCE:INDEX or a key id")->required();
  cmd->add_option("--via", o->via, "A stop on the way (repeat for several, in order)");
  cmd->add_option("--save", o->save, "Store the path as a route of this name (navd run --route NAME drives it)");
  cmd->add_flag("--replace", o->replace, "With --save: replace a route of the same name");
  cmd->add_flag("--json", *json,
                "Print {from, to, via, family, cost_m, keys: [{key, name, places}], junctions: [{index, from, to, "
                "kind, cost}], saved}");
  cmd->footer("Edges are directed: a run taught east to west is no path west to east.\n"
              "Costs are metres of odometry; a junction costs what its overlap implies (schema/FORMAT.md).\n"
              "Example: mapctl plan map.db --from west_south:0 --to east_end --save to_east");
  *run = [o, json]() -> int {
    auto r = vmap::RunPlan(*o);
    if (!r.ok()) return ReportError("plan", r.status(), *json);
    if (*json) std::cout << vmap::PlanToJson(*r).dump(2) << "\n";
    else std::cout << vmap::PlanToText(*r);
    return 0;
  };
}

// ---- place ----
void AddPlace(CLI::App& app, std::function<int()>* run) {
  auto* cmd = app.add_subcommand("place", "Name key images (places), list and delete the names");
  cmd->require_subcommand(0, 1);
  auto map = std::make_shared<std::string>();
  auto args = std::make_shared<std::vector<std::string>>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("map", *map, "Map database file")->required();
  cmd->add_option("name_node", *args, "NAME NODE: give key image NODE (SEQUENCE:INDEX or a key id) the name NAME")
      ->expected(0, 2);
  cmd->add_flag("--json", *json, "Print the result as JSON on stdout");
  auto* list = cmd->add_subcommand("list", "List the places");
  auto* del = cmd->add_subcommand("delete", "Delete a place");
  auto del_name = std::make_shared<std::string>();
  del->add_option("name", *del_name, "The place to delete")->required();
  for (auto* sub : {list, del}) sub->add_flag("--json", *json, "Print the result as JSON on stdout");
  cmd->footer("Examples:\n  mapctl place map.db kitchen hall:12\n  mapctl place map.db list\n"
              "  mapctl place map.db delete kitchen");
  *run = [=]() -> int {
    if (list->parsed() || (!del->parsed() && args->empty())) {
      auto r = vmap::RunPlaceList(*map);
      if (!r.ok()) return ReportError("place", r.status(), *json);
      if (*json) {
        nlohmann::json j = nlohmann::json::array();
        for (const auto& p : *r) j.push_back({{"name", p.name}, {"node", p.node}, {"key", p.key.value}, {"family", p.family}});
        std::cout << nlohmann::json{{"ok", true}, {"places", j}}.dump(2) << "\n";
      } else if (r->empty()) {
        std::printf("no places (name one with: mapctl place %s NAME SEQUENCE:INDEX)\n", map->c_str());
      } else {
        for (const auto& p : *r) std::printf("%-20s %s (%s)\n", p.name.c_str(), p.node.c_str(), p.family.c_str());
      }
      return 0;
    }
    if (del->parsed()) {
      auto st = vmap::RunPlaceDelete(*map, *del_name);
      if (!st.ok()) return ReportError("place", st, *json);
      if (*json) std::cout << nlohmann::json{{"ok", true}, {"deleted", *del_name}}.dump(2) << "\n";
      else std::printf("deleted place '%s'\n", del_name->c_str());
      return 0;
    }
    if (args->size() != 2) return ReportError("place", vmap::InvalidArgument("give NAME NODE, 'list' or 'delete NAME'"), *json);
    auto r = vmap::RunPlaceSet(*map, (*args)[0], (*args)[1]);
    if (!r.ok()) return ReportError("place", r.status(), *json);
    if (*json) {
      std::cout << nlohmann::json{{"ok", true}, {"name", r->name}, {"node", r->node}, {"key", r->key.value}}.dump(2) << "\n";
    } else {
      std::printf("place '%s' is %s\n", r->name.c_str(), r->node.c_str());
    }
    return 0;
  };
}

// ---- route ----
void PrintRoute(const vmap::RouteInfo& r, bool keys) {
  std::printf("%-20s %-13s %4zu key images  %7.2f m  %s", r.name.c_str(), r.family.c_str(), r.keys.size(), r.length_m,
              r.sequence.empty() ? "planned" : ("taught (" + r.sequence + ")").c_str());
  if (r.planned) std::printf(" %s -> %s", r.planned->from.c_str(), r.planned->to.c_str());
  if (!r.junctions.empty()) std::printf(", %zu junction%s", r.junctions.size(), r.junctions.size() == 1 ? "" : "s");
  if (r.graph_changed) std::printf(" [the graph changed since it was planned]");
  if (!r.joined) std::printf(" [BROKEN: consecutive key images without an edge]");
  std::printf("\n");
  if (!keys) return;
  for (size_t i = 0; i < r.keys.size(); ++i) {
    std::printf("  %4zu  %s", i, r.keys[i].name.c_str());
    for (const auto& p : r.keys[i].places) std::printf("  [%s]", p.c_str());
    for (const auto& c : r.junctions) {
      if (c.index == i) std::printf("  -> %s %s (%.2f m)", c.kind.c_str(), c.to.c_str(), c.cost);
    }
    std::printf("\n");
  }
}

void AddRoute(CLI::App& app, std::function<int()>* run) {
  auto* cmd = app.add_subcommand("route", "List, show, delete and rename the routes of a map");
  cmd->require_subcommand(1);
  auto map = std::make_shared<std::string>();
  auto name = std::make_shared<std::string>();
  auto new_name = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto* list = cmd->add_subcommand("list", "List the routes (taught and planned)");
  auto* show = cmd->add_subcommand("show", "Show a route's key images and the junctions it crosses");
  auto* del = cmd->add_subcommand("delete", "Delete a route (its key images stay)");
  auto* ren = cmd->add_subcommand("rename", "Rename a route");
  for (auto* sub : {list, show, del, ren}) {
    sub->add_option("map", *map, "Map database file")->required();
    sub->add_flag("--json", *json, "Print the result as JSON on stdout");
  }
  for (auto* sub : {show, del, ren}) sub->add_option("name", *name, "The route")->required();
  ren->add_option("new_name", *new_name, "Its new name")->required();
  cmd->footer("Examples:\n  mapctl route list map.db\n  mapctl route show map.db to_east --json\n"
              "  mapctl route rename map.db to_east west_to_east");
  *run = [=]() -> int {
    if (list->parsed()) {
      auto r = vmap::RunRouteList(*map);
      if (!r.ok()) return ReportError("route", r.status(), *json);
      if (*json) {
        nlohmann::json j = nlohmann::json::array();
        for (const auto& x : *r) j.push_back(vmap::RouteToJson(x, false));
        std::cout << nlohmann::json{{"ok", true}, {"routes", j}}.dump(2) << "\n";
      } else if (r->empty()) {
        std::printf("no routes\n");
      } else {
        for (const auto& x : *r) PrintRoute(x, false);
      }
      return 0;
    }
    if (show->parsed()) {
      auto r = vmap::RunRouteShow(*map, *name);
      if (!r.ok()) return ReportError("route", r.status(), *json);
      if (*json) std::cout << vmap::RouteToJson(*r, true).dump(2) << "\n";
      else PrintRoute(*r, true);
      return 0;
    }
    if (del->parsed()) {
      auto st = vmap::RunRouteDelete(*map, *name);
      if (!st.ok()) return ReportError("route", st, *json);
      if (*json) std::cout << nlohmann::json{{"ok", true}, {"deleted", *name}}.dump(2) << "\n";
      else std::printf("deleted route '%s'\n", name->c_str());
      return 0;
    }
    auto st = vmap::RunRouteRename(*map, *name, *new_name);
    if (!st.ok()) return ReportError("route", st, *json);
    if (*json) std::cout << nlohmann::json{{"ok", true}, {"renamed", *name}, {"to", *new_name}}.dump(2) << "\n";
    else std::printf("renamed route '%s' to '%s'\n", name->c_str(), new_name->c_str());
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
  std::function<int()> run_link, run_unlink, run_plan, run_place, run_route;
  AddImport(app, global, &run_import);
  AddInspect(app, &run_inspect);
  AddCheck(app, global, &run_check);
  AddMatch(app, &run_match);
  AddSelectKeys(app, global, &run_select_keys);
  AddExport(app, &run_export);
  AddLink(app, global, &run_link);
  AddUnlink(app, &run_unlink);
  AddPlan(app, &run_plan);
  AddPlace(app, &run_place);
  AddRoute(app, &run_route);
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
  if (app.got_subcommand("link")) return run_link();
  if (app.got_subcommand("unlink")) return run_unlink();
  if (app.got_subcommand("plan")) return run_plan();
  if (app.got_subcommand("place")) return run_place();
  if (app.got_subcommand("route")) return run_route();
  return kExitUsage;
}
