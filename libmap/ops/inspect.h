// `mapctl inspect` and `mapctl check`: what a map holds, and whether it is sound.
#pragma once

#include <filesystem>
#include <optional>
#include <utility>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libmap/core/status.h"
#include "libmap/store/map_store.h"

namespace vmap {

// The key-image selection of one sequence.
struct KeySummary {
  int64_t count = 0;
  std::string family;  // empty when the sequence has no key images
  std::vector<std::pair<std::string, double>> mean_features;  // (kind, mean count per key image)
  // Odometry distance between consecutive key images, metres; set when every key image has odometry.
  std::optional<double> spacing_mean_m, spacing_min_m, spacing_max_m;
};

struct RouteSummary {
  std::string name;
  std::string family;
  std::string sequence;  // the teach run it follows; empty for planned routes
  int64_t key_images = 0;
  std::optional<PlannedRouteInfo> planned;  // how a planned route was planned
};

// A junction or manual edge of the graph, named by SEQUENCE:INDEX.
struct LinkSummary {
  std::string from, to;
  std::string kind;   // "junction" or "manual"
  double cost = 0.0;  // metres
  std::optional<LinkEvidence> evidence;
};

struct PlaceSummary {
  std::string name;
  std::string node;  // SEQUENCE:INDEX
};

// Navigation runs recorded beside a map by navd: one JSON-lines file per run in MAP.db.runs/
// (the format and its writer are in libmap/daemon/run_log.h; the reader lives here so that
// inspect, below the daemon, lists them).
// MAP.db -> MAP.db.runs
std::filesystem::path RunsDirFor(const std::filesystem::path& map_path);

struct RunSummary {
  std::filesystem::path path;
  std::string route;
  std::string robot;
  std::string started_at;
  std::string ended_at;  // empty when interrupted
  std::string result;    // "success", "failed", "stopped" or "interrupted"
  std::string reason;
  int64_t frames = 0;  // frame lines in the file
  int64_t stops = 0;
  double distance_m = 0.0;
};

// The runs recorded beside `map_path`, oldest first; empty when there is no runs folder.
// Corruption naming the file and line for a damaged line (a torn last line of a crashed run is
// ignored). Thread safety: a pure reader.
StatusOr<std::vector<RunSummary>> ListRuns(const std::filesystem::path& map_path);

struct MapSummary {
  std::filesystem::path path;
  int schema_version = 0;
  int64_t size_on_disk = 0;  // bytes: database plus WAL
  std::vector<SequenceInfo> sequences;
  std::vector<KeySummary> keys;  // one per sequence, same order
  std::vector<RouteSummary> routes;
  std::vector<std::pair<std::string, int64_t>> edges_by_kind;  // ("sequence", n), ...
  std::vector<LinkSummary> links;  // junction and manual edges
  std::vector<PlaceSummary> places;
  int64_t graph_revision = 0;
  std::vector<RunSummary> runs;  // navigation runs beside the map (ListRuns)
  std::string runs_error;        // why the runs could not be listed; empty when they could
};

StatusOr<MapSummary> RunInspect(const std::filesystem::path& map_path);

// The --json object: {"path", "schema_version", "size_on_disk", "sequences": [{"name", "frames",
// "camera": {fx, fy, cx, cy, width, height, distortion} | null, "odometry_frames", "key_images",
// "key_family", "key_features": {kind: mean}, "key_spacing_m": {mean, min, max} | null, ...}],
// "routes": [{"name", "key_images", "family", "sequence", "planned": {from, to, via, cost_m,
// graph_revision} | null}], "edges": {kind: count}, "junctions": [{"from", "to", "kind", "cost",
// "role", "method", "verification", "matches", "inliers", "consistent_pairs", "score"}], "places":
// [{"name", "node"}], "graph_revision",
// "runs": [{"file", "route", "robot", "start", "end" | null, "result", "reason", "frames",
// "stops", "distance_m"}], "runs_error" (only when the runs could not be read)}.
nlohmann::json SummaryToJson(const MapSummary& summary);
// A readable multi-line summary.
std::string SummaryToText(const MapSummary& summary);

struct CheckReport {
  std::filesystem::path path;
  int schema_version = 0;
  int64_t frames_checked = 0;
  std::vector<std::string> problems;  // empty when clean
};

// Errors (the file cannot be opened at all) come back as a Status; problems found inside a map
// that opens come back in the report.
StatusOr<CheckReport> RunCheck(const std::filesystem::path& map_path, const ProgressFn& progress = {});

}  // namespace vmap
