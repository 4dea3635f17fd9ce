// Test support: simulator teach runs recorded, imported and key-selected once per build and
// shared by the test processes (ctest runs every test case in its own process, several at once).
// Not part of the library.
#pragma once

#include <string>

#include "libmap/navsim/navsim.h"

namespace vmap::navsim::testing {

// The teach maps of the first path of data/worlds/<world>.yaml, recorded at `fps` for at most
// `max_seconds` (0 = the whole path) at 0.3 m/s with seed 7, imported by reference into one map
// per family. Built under a file lock in a cache folder keyed by the world file's content and
// the test executable (a rebuild records again); callers must only read the maps. Fails the
// current test (and returns an empty TeachMaps) when recording fails. `map_frames` > 0 builds
// the maps from the recording's first `map_frames` frames only (TeachMapsOptions::map_frames).
TeachMaps CachedTeachMaps(const std::string& world, double fps, double max_seconds, int64_t map_frames = 0);

// data/worlds/<world>.yaml of the source tree.
std::filesystem::path WorldFile(const std::string& world);

}  // namespace vmap::navsim::testing
