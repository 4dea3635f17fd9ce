// The camera a route was taught with, and the check that navd's --calibration is that camera
// (issue 7: a calibration that does not match the map's camera is refused with a clear message).
#pragma once

#include <filesystem>
#include <string>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/store/map_store.h"

namespace vmap {

// The calibration stored with the teach sequence of `route`. NotFound for an unknown route;
// FailedPrecondition when the route has no sequence or the sequence was imported without one.
StatusOr<Camera> RouteCamera(MapStore& store, const std::string& route);

// Loads `calibration_file` (OpenCV or ROS YAML) and checks it against the route's camera:
// FailedPrecondition "calibration CAM.yaml does not match the camera of route R in map M.db:
// fx 600 vs 520, ..." when they differ.
StatusOr<Camera> LoadCalibrationForRoute(const std::filesystem::path& calibration_file,
                                         MapStore& store, const std::string& route);

}  // namespace vmap
