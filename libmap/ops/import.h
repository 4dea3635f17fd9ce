// `mapctl import`: turns a folder of images or a video, with optional calibration and odometry,
// into a teach sequence of the map. The whole import is one transaction: on any error or
// interruption the map is exactly as it was (and a map file created by this import is removed).
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "libmap/core/status.h"
#include "libmap/core/types.h"

namespace vmap {

struct ImportOptions {
  std::filesystem::path map_path;     // created when missing
  std::string name;                   // the sequence name
  std::filesystem::path images_dir;   // exactly one of images_dir ...
  std::filesystem::path video_file;   // ... and video_file
  std::filesystem::path camera_file;  // optional OpenCV or ROS calibration YAML
  std::filesystem::path odometry_file;  // optional CSV frame,timestamp,x,y,theta
  int every = 1;           // keep every N-th source frame
  int64_t max_frames = 0;  // stop after this many imported frames; 0 = all
  bool replace = false;    // replace a sequence of the same name
  bool reference = false;  // store image paths, sizes and hashes instead of bytes (images only)

  // InvalidArgument naming the first bad option.
  Status Validate() const;
};

struct ImportResult {
  SequenceId sequence;
  int64_t frames = 0;
  int64_t odometry_frames = 0;
  int64_t image_bytes = 0;
  int width = 0, height = 0;
  bool replaced = false;
  bool created_map = false;
  double seconds = 0.0;
};

// done = frames imported so far; total = frames expected, or -1 when unknown (some videos).
using ImportProgressFn = std::function<void(int64_t done, int64_t total)>;

// `cancel` (may be null) is polled between frames; when set the import rolls back and returns
// Cancelled.
StatusOr<ImportResult> RunImport(const ImportOptions& options, const ImportProgressFn& progress = {},
                                 const std::atomic<bool>* cancel = nullptr);

}  // namespace vmap
