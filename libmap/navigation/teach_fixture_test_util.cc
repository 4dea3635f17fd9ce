#include "libmap/navigation/teach_fixture_test_util.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"
#include "libmap/mapping/select_keys.h"
#include "libmap/ops/import.h"
#include "libmap/sim/record.h"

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
  const std::string family_name = KeyFamilyName(family);
  std::string fam = family_name;
  for (char& c : fam) {
    if (c == '+') c = '_';
  }
  const fs::path mapped = cache / ("map_" + fam + ".db");
  const int lock = ::open((cache.string() + ".lock").c_str(), O_CREAT | O_RDWR, 0644);
  ::flock(lock, LOCK_EX);
  if (!fs::exists(cache / "done")) {
    fs::remove_all(cache);
    sim::RecordSimOptions o;
    o.world_file = out.world_file;
    o.path_name = spec.path;
    o.out_dir = cache / "rec";
    o.fps = spec.fps;
    o.speed = spec.speed;
    o.seed = spec.seed;
    o.max_seconds = spec.max_seconds;
    auto rec = sim::RunRecordSim(o);
    EXPECT_TRUE(rec.ok()) << rec.status().ToString();
    ImportOptions io;
    io.map_path = cache / "map.db";
    io.name = "teach";
    io.images_dir = o.out_dir / "frames";
    io.odometry_file = o.out_dir / "odometry.csv";
    io.camera_file = o.out_dir / "camera.yaml";
    auto imp = RunImport(io);
    EXPECT_TRUE(imp.ok()) << imp.status().ToString();
    if (rec.ok() && imp.ok()) std::ofstream(cache / "done") << "ok\n";
  }
  if (fs::exists(cache / "done") && !fs::exists(mapped)) {
    const fs::path tmp = cache / ("tmp_" + fam + ".db");
    fs::remove(tmp);
    fs::copy_file(cache / "map.db", tmp);
    SelectKeysOptions so;
    so.map_path = tmp;
    so.sequence = "teach";
    so.route = "teach";
    so.family = family;
    auto r = RunSelectKeys(so);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (r.ok()) {
      for (const char* suffix : {"-wal", "-shm"}) fs::remove(tmp.string() + suffix);
      fs::rename(tmp, mapped);
    }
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
  auto truth = LoadOdometryCsv(out.recording / "groundtruth.csv");
  EXPECT_TRUE(truth.ok()) << truth.status().ToString();
  if (truth.ok()) out.truth = *truth;
  return out;
}

}  // namespace vmap::testing
