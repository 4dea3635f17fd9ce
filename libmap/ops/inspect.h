// `mapctl inspect` and `mapctl check`: what a map holds, and whether it is sound.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libmap/core/status.h"
#include "libmap/store/map_store.h"

namespace vmap {

struct MapSummary {
  std::filesystem::path path;
  int schema_version = 0;
  int64_t size_on_disk = 0;  // bytes: database plus WAL
  std::vector<SequenceInfo> sequences;
};

StatusOr<MapSummary> RunInspect(const std::filesystem::path& map_path);

// The --json object: {"path", "schema_version", "size_on_disk", "sequences": [{"name", "frames",
// "camera": {fx, fy, cx, cy, width, height, distortion} | null, "odometry_frames", ...}]}.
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
