#include "libmap/sim/record.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "libmap/core/files.h"
#include "libmap/io/calibration.h"
#include "libmap/ops/import.h"

namespace vmap::sim {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path dir =
      fs::path(testing::TempDir()) / ("vmap_sim_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

RecordSimOptions ShortRoomRun(const fs::path& out) {
  RecordSimOptions o;
  o.world_file = std::string(VMAP_SOURCE_DIR) + "/data/worlds/room.yaml";
  o.out_dir = out;
  o.fps = 5;
  o.max_seconds = 3.0;
  o.seed = 5;
  o.light = "gain=0.9,flicker=0.02,dead=lamp2@1.5";
  return o;
}

int CountLines(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) ++n;
  return n;
}

TEST(SimRecord, ShortTeachRunInRoomImportsAsIs) {
  const fs::path dir = FreshDir("record");
  auto r = RunRecordSim(ShortRoomRun(dir / "run"));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->path, "loop");
  EXPECT_EQ(r->frames, 16);  // t = 0, 0.2, ..., 3.0 s
  EXPECT_FALSE(r->reached_end);
  EXPECT_GT(r->distance, 0.3);  // it started moving (ramping up to 0.3 m/s)
  EXPECT_LT(r->max_path_error, 0.05);
  auto frames = ListFilesNatural(dir / "run" / "frames", {".png"});
  ASSERT_TRUE(frames.ok());
  EXPECT_EQ(frames->size(), 16u);
  EXPECT_EQ(frames->front().filename(), "000000.png");
  EXPECT_EQ(CountLines(dir / "run" / "odometry.csv"), 17);
  EXPECT_EQ(CountLines(dir / "run" / "groundtruth.csv"), 17);
  auto cam = LoadCameraYaml(dir / "run" / "camera.yaml");
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  EXPECT_EQ(cam->width, 640);
  EXPECT_DOUBLE_EQ(cam->fx, 520.0);
  // Ground truth starts at the path's first waypoint; odometry at the origin.
  auto truth = LoadOdometryCsv(dir / "run" / "groundtruth.csv");
  ASSERT_TRUE(truth.ok()) << truth.status().ToString();
  EXPECT_NEAR(truth->front().pose.x, 1.5, 1e-9);
  EXPECT_NEAR(truth->front().pose.y, 1.2, 1e-9);
  EXPECT_GT(truth->back().pose.x, 1.8);

  ImportOptions imp;
  imp.map_path = dir / "map.db";
  imp.name = "teach";
  imp.images_dir = dir / "run" / "frames";
  imp.odometry_file = dir / "run" / "odometry.csv";
  imp.camera_file = dir / "run" / "camera.yaml";
  auto res = RunImport(imp);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_EQ(res->frames, 16);
  EXPECT_EQ(res->odometry_frames, 16);
  EXPECT_EQ(res->width, 640);
  EXPECT_EQ(res->height, 480);
  fs::remove_all(dir);
}

TEST(SimRecord, RefusesToMixWithAnEarlierRecordingUnlessForced) {
  const fs::path dir = FreshDir("twice");
  RecordSimOptions o = ShortRoomRun(dir);
  o.max_seconds = 0.4;
  o.fps = 5;
  ASSERT_TRUE(RunRecordSim(o).ok());
  auto again = RunRecordSim(o);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists);
  o.overwrite = true;
  o.max_seconds = 0.2;
  auto forced = RunRecordSim(o);
  ASSERT_TRUE(forced.ok()) << forced.status().ToString();
  auto frames = ListFilesNatural(dir / "frames", {".png"});
  ASSERT_TRUE(frames.ok());
  EXPECT_EQ(frames->size(), 2u);  // the earlier third frame is gone
  fs::remove_all(dir);
}

TEST(SimRecord, BadOptionsAreErrorsNamingTheProblem) {
  const fs::path dir = FreshDir("bad");
  RecordSimOptions o = ShortRoomRun(dir);
  o.path_name = "nowhere";
  auto r = RunRecordSim(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("nowhere"), std::string::npos);
  o = ShortRoomRun(dir);
  o.light = "dead=lamp9";
  r = RunRecordSim(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("lamp9"), std::string::npos);
  o.light = "brightness=2";
  EXPECT_FALSE(RunRecordSim(o).ok());
  o = ShortRoomRun(dir);
  o.speed = 3.0;
  EXPECT_EQ(RunRecordSim(o).status().code(), StatusCode::kInvalidArgument);
  // Nothing was written by the failed runs.
  EXPECT_FALSE(fs::exists(dir / "odometry.csv"));
  fs::remove_all(dir);
}

TEST(SimRecord, EveryShippedPathCanBeDriven) {
  // One frame every 20 s keeps this fast; the robot must reach the end of every path of every
  // world without leaving its polyline by more than the pure-pursuit corner cut.
  const fs::path dir = FreshDir("paths");
  const std::pair<const char*, const char*> paths[] = {
      {"room", "loop"},          {"corridor", "L"},          {"room_corridor", "through"},
      {"junction", "west_east"}, {"junction", "west_south"}, {"junction", "south_east"},
      {"junction", "east_west"}};
  for (const auto& [world, path] : paths) {
    SCOPED_TRACE(std::string(world) + " " + path);
    RecordSimOptions o;
    o.world_file = std::string(VMAP_SOURCE_DIR) + "/data/worlds/" + world + ".yaml";
    o.path_name = path;
    o.out_dir = dir / (std::string(world) + "_" + path);
    o.fps = 0.05;
    o.speed = 0.5;
    auto r = RunRecordSim(o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_TRUE(r->reached_end);
    EXPECT_LT(r->max_path_error, 0.2);
    EXPECT_NEAR(r->distance, r->path_length, 0.05 * r->path_length);
    EXPECT_LT(r->odometry_drift, 0.05 * r->path_length);
  }
  fs::remove_all(dir);
}

TEST(SimRecord, LightSpecParses) {
  auto l = ParseLightSpec("gain=0.8,offset=-10,flicker=0.05,dead=lamp1,dead=lamp2@5");
  ASSERT_TRUE(l.ok()) << l.status().ToString();
  EXPECT_DOUBLE_EQ(l->gain, 0.8);
  EXPECT_DOUBLE_EQ(l->offset, -10);
  EXPECT_DOUBLE_EQ(l->flicker, 0.05);
  ASSERT_EQ(l->dead.size(), 2u);
  EXPECT_EQ(l->dead[1].first, "lamp2");
  EXPECT_DOUBLE_EQ(l->dead[1].second, 5.0);
  auto ramp = ParseLightSpec("gain=0.8,ramp=0.5@10");
  ASSERT_TRUE(ramp.ok()) << ramp.status().ToString();
  EXPECT_DOUBLE_EQ(LightGainAt(*ramp, 0.0), 0.8);
  EXPECT_DOUBLE_EQ(LightGainAt(*ramp, 5.0), 0.8 * 0.75);
  EXPECT_DOUBLE_EQ(LightGainAt(*ramp, 20.0), 0.8 * 0.5);
  EXPECT_FALSE(ParseLightSpec("ramp=0.5").ok());
  EXPECT_FALSE(ParseLightSpec("gain=abc").ok());
  EXPECT_FALSE(ParseLightSpec("gain").ok());
  EXPECT_TRUE(ParseLightSpec("").ok());
}

}  // namespace
}  // namespace vmap::sim
