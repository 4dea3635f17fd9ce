// Open-loop replay (`navd replay`): the Navigator of a route run over a folder of recorded
// images, as if they came from the camera, without a robot. Shows frame by frame where the robot
// would have thought it was (I_P, I_N) and what it would have commanded, e.g. to check a map
// against a later recording of the same path, or a teach run against its own map.
//
// Time: frame i is at t = i / fps. Odometry (optional) feeds the end-of-route rule.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/navigation/navigator.h"

namespace vmap {

struct ReplayOptions {
  std::filesystem::path map_path;
  std::string route;
  std::filesystem::path images_dir;     // PNG / JPEG files, taken in natural order
  std::filesystem::path odometry_file;  // optional CSV frame,timestamp,x,y,theta (frame: index or file name)
  double fps = 15.0;                    // frame i is at i / fps s
  NavRouteOptions route_options;
  NavigatorOptions navigator;
  Status Validate() const;
};

struct ReplayFrame {
  int64_t frame = 0;   // index in the folder's natural order
  std::string name;    // file name
  NavStep step;
  KeyId prev_key{-1}, next_key{-1};            // ids of I_P, I_N (-1 when not localized)
  int64_t prev_key_frame = -1, next_key_frame = -1;  // their NavKey::frame_index
};

struct ReplaySummary {
  int64_t frames = 0;
  int64_t localized_frames = 0;
  int64_t lost_frames = 0;
  int key_switches = 0;
  int relocalizations = 0;
  bool reached_end = false;   // a frame was in state end
  bool failed = false;        // the navigator entered state failed
  std::string final_state;    // of the last frame
  double processing_ms_median = 0.0;
  double processing_ms_p95 = 0.0;
};

struct ReplayResult {
  std::vector<ReplayFrame> frames;
  ReplaySummary summary;
};

using ReplayProgressFn = std::function<void(const ReplayFrame& frame, int64_t total)>;

// The odometry of each image of a folder (`images` in the replay's order) from a CSV whose rows
// name a file or give its index in that order; nullopt where no row does. Errors: the file's
// (LoadOdometryCsv), and a row naming no image of the folder (file and line named).
StatusOr<std::vector<std::optional<Pose2>>> LoadReplayOdometry(const std::filesystem::path& file,
                                                               const std::vector<std::filesystem::path>& images);

// Errors: bad options; a missing or empty folder; an unreadable or undecodable image, or one of
// another size than the route's camera (naming the file); a malformed odometry file; the map or
// route as LoadNavRoute reports them. Every frame is replayed, also after the navigator ended or
// failed (those frames keep the final state). `cancel` is polled between frames (Cancelled).
StatusOr<ReplayResult> RunReplay(const ReplayOptions& options, const ReplayProgressFn& progress = {},
                                 const std::atomic<bool>* cancel = nullptr);

// The value, or null where there is none (the optional fields of the files below).
nlohmann::json OptionalJson(const std::optional<double>& v);

// A step's own fields as `navd replay --json` and the simulator's RUN.json write them per frame:
// {"state", "v", "omega", "omega_law", "omega_feedforward", "omega_lead", "omega_lines",
//  "omega_points", "switch_rule", "shared_n", "shared_nn", "lines", "points", "mi_n", "mi_nn",
//  "edge_fraction", "edge_fraction_measured", "edge_fraction_source", "place_m", "place_known",
//  "ms"}; an optional field without a value is null. The key images are the caller's (route
//  positions in the step, key ids in the files).
nlohmann::json NavStepJson(const NavStep& step);

// {"frames": [{"frame", "name", "prev_key", "next_key", "prev_key_frame", "next_key_frame", and
//   NavStepJson's fields}, ...],
//  "summary": {"frames", "localized_frames", "lost_frames", "key_switches", "relocalizations",
//   "reached_end", "failed", "final_state", "processing_ms": {"median", "p95"}}}
nlohmann::json ToJson(const ReplayResult& result);

}  // namespace vmap
