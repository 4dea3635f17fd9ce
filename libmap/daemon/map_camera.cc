#include "libmap/daemon/map_camera.h"

#include "libmap/camera/frame_source.h"
#include "libmap/io/calibration.h"

namespace vmap {

StatusOr<Camera> RouteCamera(MapStore& store, const std::string& route_name) {
  const std::string map = store.path().string();
  VMAP_ASSIGN_OR_RETURN(std::optional<RouteRecord> route, store.FindRoute(route_name));
  if (!route) return NotFound("map " + map + " has no route '" + route_name + "'");
  if (!route->sequence)
    return FailedPrecondition("route '" + route_name + "' of map " + map +
                              " has no teach sequence");
  VMAP_ASSIGN_OR_RETURN(std::vector<SequenceInfo> sequences, store.ListSequences());
  for (const SequenceInfo& s : sequences) {
    if (s.id != *route->sequence) continue;
    if (!s.camera) {
      return FailedPrecondition(
          "sequence '" + s.name + "' of route '" + route_name + "' in map " + map +
          " was imported without a calibration (re-import it with --camera CAM.yaml)");
    }
    return *s.camera;
  }
  return Corruption("route '" + route_name + "' of map " + map + " names a missing sequence");
}

StatusOr<Camera> LoadCalibrationForRoute(const std::filesystem::path& calibration_file,
                                         MapStore& store, const std::string& route) {
  VMAP_ASSIGN_OR_RETURN(Camera given, LoadCameraYaml(calibration_file));
  VMAP_ASSIGN_OR_RETURN(Camera taught, RouteCamera(store, route));
  VMAP_RETURN_IF_ERROR(CheckCameraMatches(given, calibration_file.string(), taught,
                                          "route '" + route + "' in map " + store.path().string()));
  return given;
}

}  // namespace vmap
