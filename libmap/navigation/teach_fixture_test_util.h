// Test fixture shared by the navigation tests (navigation, daemon, navd): a simulator teach run
// recorded, imported as sequence "teach" and mapped with each key-image family
// (navsim::RecordTeachMaps), cached on disk
// for the test processes of one build (ctest runs each test in its own process, several at a
// time) under a file lock. Each caller gets its own copy of the map.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "libmap/io/calibration.h"
#include "libmap/mapping/trackers.h"

namespace vmap::testing {

struct TeachSpec {
  std::string world = "room";  // data/worlds/<world>.yaml
  std::string path;            // empty: the world's first path
  double fps = 15;
  double speed = 0.3;
  double max_seconds = 0;      // 0 = the whole path
  uint64_t seed = 7;
};

struct TeachMap {
  std::filesystem::path map;          // the caller's copy of the map (route "teach")
  std::filesystem::path recording;    // the cached recording: frames/, odometry.csv, groundtruth.csv
  std::filesystem::path world_file;
  std::vector<OdometryRow> truth;     // ground truth per teach frame
};

// The map of `family` (route "teach"); the three families are mapped once per build. Failures are reported
// as GoogleTest failures; the returned map is then missing.
TeachMap MakeTeachMap(const TeachSpec& spec, KeyFamily family);

}  // namespace vmap::testing
