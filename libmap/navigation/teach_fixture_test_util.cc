#include "libmap/navigation/teach_fixture_test_util.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"
#include "libmap/navsim/navsim.h"

namespace vmap::testing {

namespace fs = std::filesystem;

TeachMap MakeTeachMap(const TeachSpec& spec, KeyFamily family) {
  TeachMap out;
  out.world_file = fs::path(VMAP_SOURCE_DIR) / "data" / "worlds" / (spec.world + ".yaml");
  char key[200];
  std::snprintf(key, sizeof key, "%s_%s_%.1f_%.2f_%.0f_%llu", spec.world.c_str(), spec.path.c_str(), spec.fps, spec.speed,
                spec.max_seconds, static_cast<unsigned long long>(spec.seed));
  auto world_bytes = ReadFileBytes(out.world_file);
  EXPECT_TRUE(world_bytes.ok()) << world_bytes.status().ToString();
  if (!world_bytes.ok()) return out;
  std::string stamp = std::string(__DATE__ "_" __TIME__ "_") + Sha256Hex(*world_bytes).substr(0, 12);
  for (char& c : stamp) {
    if (c == ' ' || c == ':') c = '_';
  }
  const fs::path cache = fs::path(::testing::TempDir()) / ("vmap_teach_cache_" + stamp) / key;
  fs::create_directories(cache.parent_path());
  std::string fam = KeyFamilyName(family);
  for (char& c : fam) {
    if (c == '+') c = '_';
  }
  const fs::path mapped = cache / (fam + ".db");  // RecordTeachMaps: out_dir/<family>.db
  const int lock = ::open((cache.string() + ".lock").c_str(), O_CREAT | O_RDWR, 0644);
  ::flock(lock, LOCK_EX);
  if (!fs::exists(cache / "done")) {
    fs::remove_all(cache);
    navsim::TeachMapsOptions o;
    o.world_file = out.world_file;
    o.path_name = spec.path;
    o.out_dir = cache;
    o.fps = spec.fps;
    o.speed = spec.speed;
    o.seed = spec.seed;
    o.max_seconds = spec.max_seconds;
    auto made = navsim::RecordTeachMaps(o);
    EXPECT_TRUE(made.ok()) << made.status().ToString();
    if (made.ok()) std::ofstream(cache / "done") << "ok\n";
  }
  ::flock(lock, LOCK_UN);
  ::close(lock);
  out.recording = cache / "rec";
  if (!fs::exists(mapped)) return out;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info ? info->test_suite_name() : "x") + "_" + (info ? info->name() : "y");
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const fs::path dir = fs::path(::testing::TempDir()) / ("vmap_teach_" + name + "_" + key + "_" + fam);
  fs::remove_all(dir);
  fs::create_directories(dir);
  out.map = dir / "map.db";
  fs::copy_file(mapped, out.map);
  // The map may still hold pages in its write-ahead log: copied beside it, SQLite replays them.
  if (fs::exists(mapped.string() + "-wal")) fs::copy_file(mapped.string() + "-wal", out.map.string() + "-wal");
  auto truth = LoadOdometryCsv(out.recording / "groundtruth.csv");
  EXPECT_TRUE(truth.ok()) << truth.status().ToString();
  if (truth.ok()) out.truth = *truth;
  return out;
}

}  // namespace vmap::testing
