// `mapctl select-keys`: turns an imported teach sequence into the visual memory a robot navigates
// with (thesis 4, 5.2.2, 6.2.2, 7.2.1): key images chosen by the similarity rule of one feature
// family, the features navigation needs stored with each, the directed sequence edges between
// consecutive key images, and a route listing them in order.
//
// Re-running on a sequence replaces its key images (and the edges and routes that used them) in
// one transaction: a failure or an interruption leaves the previous selection intact.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/mapping/trackers.h"

namespace vmap {

struct SelectKeysOptions {
  std::filesystem::path map_path;
  std::string sequence;
  KeyFamily family = KeyFamily::kLinesPoints;
  std::string route;  // name of the route to write; empty = the sequence's name
  SelectionThresholds thresholds;
  int max_orb_points = 1000;  // wide-baseline descriptors per key image (lines+points)
  // Threads decoding frames and detecting their features ahead of the tracking (which runs on the
  // calling thread). The selection does not depend on it. (--threads)
  int prepare_threads = 2;

  Status Validate() const;
};

struct SelectKeysResult {
  int64_t frames_read = 0;
  std::vector<int64_t> key_frames;     // frame index of each key image, in order
  std::vector<int64_t> shared;         // features shared with the next key image (size keys - 1)
  std::vector<int64_t> thresholds;     // the selection threshold each pair was held to (0 for MI)
  std::vector<bool> forced;            // the pair are consecutive frames sharing less than it
  std::vector<double> spacing_m;       // odometry distance to the next key image (empty without odometry)
  std::string route;
  bool replaced = false;               // an earlier selection was replaced
  bool camera_assumed = false;         // the sequence has no calibration: f = image width assumed
  double seconds = 0.0;
  double frames_per_second = 0.0;
};

using SelectKeysProgressFn = std::function<void(int64_t done, int64_t total)>;

StatusOr<SelectKeysResult> RunSelectKeys(const SelectKeysOptions& options, const SelectKeysProgressFn& progress = {},
                                         const std::atomic<bool>* cancel = nullptr);

}  // namespace vmap
