// `mapctl export --contact-sheet`: the key images of a sequence as one labelled grid image, to see
// at a glance what the robot will look for along the route.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "libmap/core/status.h"

namespace vmap {

struct ContactSheetOptions {
  std::filesystem::path map_path;
  std::string sequence;
  std::filesystem::path output;  // PNG, written atomically
  int columns = 6;
  int thumb_width = 200;  // pixels; height keeps the aspect ratio
  Status Validate() const;
};

struct ContactSheetResult {
  int key_images = 0;
  int width = 0, height = 0;  // of the sheet, pixels
  // Per key image, the distance its label shows: odometry path length from the first key image,
  // metres (CumulativeOdometryDistance); NaN for a key image without odometry.
  std::vector<double> distance_m;
};

// FailedPrecondition when the sequence has no key images yet.
StatusOr<ContactSheetResult> RunExportContactSheet(const ContactSheetOptions& options);

}  // namespace vmap
