// Closed-loop repeat runs in the simulator: the Navigator drives the simulated Pioneer along a
// route taught in the same world, under changed light and with people crossing the path, from the
// teach start and from part-way along. Scored against the teach run's ground truth (thesis
// Tables 5.3, 6.3, 7.3: 3-7 cm lateral drift). Plus the pieces of the loop.
#include "libmap/navsim/navsim.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/navsim/teach_cache.h"
#include "libmap/sim/world.h"

namespace vmap::navsim {
namespace {

namespace fs = std::filesystem;
using testing::CachedTeachMaps;
using testing::WorldFile;

// The tests' teach runs: 20 s of each world's first path at 7.5 frames/s (about 6 m: the room's
// straight side, its first turn and the start of the second, the first 6 m of the corridor, the
// room_corridor's diagonal start and its turn into the corridor).
constexpr double kTeachFps = 7.5;
constexpr double kTeachSeconds = 20.0;

TeachMaps Teach(const std::string& world) { return CachedTeachMaps(world, kTeachFps, kTeachSeconds); }

fs::path TestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "_" + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const fs::path dir = fs::path(::testing::TempDir()) / ("vmap_navsim_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// ---------------------------------------------------------------------------------------------
// Pieces.

TEST(Polyline, DistanceToSegmentsAndEnds) {
  const std::vector<Pose2> path = {{0, 0, 0}, {2, 0, 0}, {2, 2, M_PI / 2}};
  EXPECT_NEAR(DistanceToPolyline(path, {1, 0.3}), 0.3, 1e-12);
  EXPECT_NEAR(DistanceToPolyline(path, {2.4, 1}), 0.4, 1e-12);
  EXPECT_NEAR(DistanceToPolyline(path, {-3, 4}), 5.0, 1e-12);  // beyond the first point
  EXPECT_NEAR(DistanceToPolyline(path, {3, 3}), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(DistanceToPolyline({{1, 1, 0}}, {1, 2}), 1.0, 1e-12);
  EXPECT_TRUE(std::isinf(DistanceToPolyline({}, {0, 0})));
}

// Beyond the ends of the taught path only the sideways part counts.
TEST(Polyline, LateralErrorIgnoresOvershootPastTheEnds) {
  const std::vector<Pose2> path = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {2, 1, M_PI / 2}, {2, 2, M_PI / 2}};
  EXPECT_NEAR(LateralError(path, {1.5, 0.04}), 0.04, 1e-12);
  EXPECT_NEAR(LateralError(path, {2.03, 2.5}), 0.03, 1e-12);   // 0.5 m past the end, 3 cm aside
  EXPECT_NEAR(LateralError(path, {-0.5, -0.02}), 0.02, 1e-12);  // before the start
  EXPECT_NEAR(DistanceToPolyline(path, {2.03, 2.5}), std::hypot(0.03, 0.5), 1e-12);
  EXPECT_NEAR(LateralError(path, {3, 1.5}), 1.0, 1e-12);
  EXPECT_NEAR(LateralError({{1, 1, 0}}, {1, 2}), 1.0, 1e-12);
}

TEST(Stats, MedianPercentileMax) {
  std::vector<double> v;
  for (int i = 100; i >= 0; --i) v.push_back(i);  // 0..100, unsorted
  const Stats s = ComputeStats(v);
  EXPECT_DOUBLE_EQ(s.median, 50);
  EXPECT_DOUBLE_EQ(s.p95, 95);
  EXPECT_DOUBLE_EQ(s.max, 100);
  const Stats two = ComputeStats({1.0, 3.0});
  EXPECT_DOUBLE_EQ(two.median, 2.0);
  EXPECT_DOUBLE_EQ(two.p95, 2.9);
  const Stats none = ComputeStats({});
  EXPECT_EQ(none.max, 0.0);
}

// The walkers cross the taught path at distinct places ahead of the start, from one side to the
// other, inside the walls, off the path when the run starts; the same seed places them the same way.
TEST(Occluders, PeopleCrossThePathAheadInsideTheWalls) {
  auto world = sim::LoadWorld(WorldFile("corridor"));
  ASSERT_TRUE(world.ok()) << world.status().ToString();
  std::vector<Pose2> path;
  for (int i = 0; i <= 100; ++i) path.push_back({0.2 * i, 0.0, 0.0});  // the corridor's first 20 m
  const auto people = CrossingPeople(*world, path, 0.0, 3);
  ASSERT_EQ(people.size(), 3u);
  const auto again = CrossingPeople(*world, path, 0.0, 3);
  const auto other = CrossingPeople(*world, path, 0.0, 4);
  double last_x = -1;
  for (size_t i = 0; i < people.size(); ++i) {
    const auto& p = people[i];
    EXPECT_EQ(p.from, again[i].from);
    EXPECT_EQ(p.phase, again[i].phase);
    EXPECT_NE(p.phase, other[i].phase);
    EXPECT_LT(p.from.y() * p.to.y(), 0) << "person " << i << " does not cross y = 0";
    // The corridor is 2 m wide (y in [-1, 1]): the walks stay clear of its walls.
    EXPECT_LE(std::abs(p.from.y()), 0.7);
    EXPECT_LE(std::abs(p.to.y()), 0.7);
    EXPECT_GE(std::abs(p.from.y()), 0.6);
    EXPECT_GE(std::abs(p.PositionAt(0).y()), 0.55) << "person " << i << " blocks the first view";
    EXPECT_NEAR(p.from.x(), p.to.x(), 1e-9);  // across the path
    EXPECT_GT(p.from.x(), last_x + 2.0);
    last_x = p.from.x();
    EXPECT_GE(p.speed, 0.4);
    EXPECT_LE(p.speed, 0.7);
    EXPECT_EQ(world->material_names[size_t(p.material)], "person");
  }
  EXPECT_GT(last_x, 13.0);
  EXPECT_GE(people.front().from.x(), 1.5);
  EXPECT_LT(people.front().from.x(), 7.0);
  // From 10 m on, they cross the rest of the path; with less than 2 m left, nobody.
  for (const auto& p : CrossingPeople(*world, path, 10.0, 7)) EXPECT_GE(p.from.x(), 11.5);
  EXPECT_TRUE(CrossingPeople(*world, path, 18.5, 7).empty());
}

TEST(RunNavSimOptions, BadOptionsAreRefused) {
  SimRunOptions o;
  EXPECT_EQ(RunNavSim(o).status().code(), StatusCode::kInvalidArgument);
  o.map_path = "/nonexistent/map.db";
  o.route = "teach";
  o.world_file = WorldFile("room");
  o.start_at = 1.0;
  o.start_pose = Pose2{1, 1, 0};
  auto r = RunNavSim(o);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("exclusive"), std::string::npos);
  o.start_pose.reset();
  o.fps = 0;
  EXPECT_EQ(RunNavSim(o).status().code(), StatusCode::kInvalidArgument);
  o.fps = 7.5;
  r = RunNavSim(o);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound) << r.status().ToString();
  EXPECT_NE(r.status().message().find("/nonexistent/map.db"), std::string::npos);
}

TEST(RunNavSimOptions, MapErrorsNameWhatIsWrong) {
  const TeachMaps maps = Teach("room");
  ASSERT_FALSE(maps.maps.empty());
  SimRunOptions o;
  o.map_path = maps.Find(KeyFamily::kLines)->map;
  o.world_file = WorldFile("room");
  o.route = "no-such-route";
  EXPECT_EQ(RunNavSim(o).status().code(), StatusCode::kNotFound);
  o.route = "teach";
  o.start_at = 100.0;  // the taught path is about 6 m
  auto r = RunNavSim(o);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("only"), std::string::npos) << r.status().message();
  o.start_at.reset();
  o.light = "gain=0.8,dead=no_such_lamp";
  r = RunNavSim(o);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("no_such_lamp"), std::string::npos);
  o.light = "brightness=2";
  EXPECT_EQ(RunNavSim(o).status().code(), StatusCode::kInvalidArgument);
  o.light.clear();
  o.world_file = "/nonexistent/world.yaml";
  EXPECT_FALSE(RunNavSim(o).ok());
}

// A run that cannot navigate (started facing the wrong way, in a corner of the room) is a
// summary with success = false and a report, not an error; an interrupted one writes its report
// and returns Cancelled.
TEST(RunNavSimReport, FailedAndCancelledRunsWriteTheReport) {
  const TeachMaps maps = Teach("room");
  ASSERT_FALSE(maps.maps.empty());
  const fs::path dir = TestDir();
  SimRunOptions o;
  o.map_path = maps.Find(KeyFamily::kLines)->map;
  o.world_file = WorldFile("room");
  o.route = "teach";
  o.fps = kTeachFps;
  o.start_pose = Pose2{0.6, 5.4, 2.4};  // north-west corner, facing the walls
  o.max_seconds = 12;
  o.report_path = dir / "RUN.json";
  auto r = RunNavSim(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->success);
  EXPECT_FALSE(r->reached_end);
  EXPECT_FALSE(r->failure.empty());
  auto text = ReadFileBytes(dir / "RUN.json");
  ASSERT_TRUE(text.ok());
  const auto j = nlohmann::json::parse(*text);
  EXPECT_EQ(j["summary"]["success"], false);
  EXPECT_EQ(j["summary"]["failure"], r->failure);
  EXPECT_EQ(j["summary"]["world"], "room");
  EXPECT_EQ(j["summary"]["frames"].get<int64_t>(), int64_t(j["frames"].size()));
  // Nothing is left behind under a temporary name.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);

  std::atomic<bool> cancel{false};
  o.start_pose.reset();
  o.report_path = dir / "RUN2.json";
  int frames = 0;
  r = RunNavSim(o, [&](const SimRunFrame&) { if (++frames == 5) cancel = true; }, &cancel);
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
  text = ReadFileBytes(dir / "RUN2.json");
  ASSERT_TRUE(text.ok());
  const auto c = nlohmann::json::parse(*text);
  EXPECT_EQ(c["summary"]["failure"], "cancelled");
  EXPECT_EQ(c["summary"]["frames"], 5);
}

// A low box on the path, below the camera's view once the robot is near (15 cm high, the camera
// at 45 cm): the robot drives into it and the wheels stall while the odometry runs on. The run
// fails on the stall (stall_seconds) instead of pushing until max_seconds.
TEST(RunNavSimReport, AStallEndsTheRun) {
  const TeachMaps maps = Teach("room");
  ASSERT_FALSE(maps.maps.empty());
  const fs::path dir = TestDir();
  auto text = ReadFileBytes(WorldFile("room"));
  ASSERT_TRUE(text.ok());
  std::string world(text->begin(), text->end());
  const std::string boxes = "boxes:\n";
  const size_t at = world.find(boxes);
  ASSERT_NE(at, std::string::npos);
  world.insert(at + boxes.size(), "  - {center: [2.9, 1.2], size: [0.3, 0.8, 0.15], material: wood}\n");
  {
    std::ofstream out(dir / "room_box.yaml");
    out << world;
  }
  SimRunOptions o;
  o.map_path = maps.Find(KeyFamily::kLines)->map;
  o.world_file = dir / "room_box.yaml";
  o.route = "teach";
  o.fps = kTeachFps;
  o.max_seconds = 40;
  auto r = RunNavSim(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->success);
  EXPECT_NE(r->failure.find("the wheels stalled for 3."), std::string::npos) << r->failure;
  EXPECT_LT(r->sim_seconds, 20.0);
  // It stands against the box (its 0.25 m radius from the box's face at x = 2.75).
  ASSERT_FALSE(r->log.empty());
  EXPECT_NEAR(r->log.back().truth.x, 2.5, 0.05);
  // Never: it pushes on until the time limit.
  o.stall_seconds = 0;
  o.max_seconds = 14;
  r = RunNavSim(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->success);
  EXPECT_NE(r->failure.find("did not reach the end within 14 s"), std::string::npos) << r->failure;
  o.stall_seconds = -1;
  EXPECT_FALSE(RunNavSim(o).ok());
}

// The bench table on a small scale: one world, a 5 s teach run, one start and one condition: a
// row per family and law, the columns `navd bench-sim` prints, the teach runs summarized.
TEST(BenchSim, OneRowPerFamilyAndLaw) {
  const fs::path dir = TestDir();
  BenchSimOptions o;
  o.work_dir = dir / "work";
  o.worlds_dir = WorldFile("room").parent_path();
  o.worlds = {"room"};
  o.teach_fps = kTeachFps;
  o.teach_max_seconds = 5;
  o.fps = kTeachFps;
  o.start_fractions = {0.0};
  o.conditions = {{1.0, false}};
  std::vector<std::string> lines;
  auto r = RunBenchSim(o, [&](const std::string& line) { lines.push_back(line); });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const auto& rows = (*r)["rows"];
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(lines.size(), 5u);  // the teach run, then one line per run
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"lines", "-"}, {"lines+points", "weighted"}, {"lines+points", "least-squares"}, {"mi", "-"}};
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& row = rows[i];
    EXPECT_EQ(row["world"], "room");
    EXPECT_EQ(row["family"], expected[i].first);
    EXPECT_EQ(row["law"], expected[i].second);
    EXPECT_EQ(row["start"], "start");
    EXPECT_EQ(row["light"], 1.0);
    EXPECT_EQ(row["occluders"], false);
    EXPECT_GT(row["frames"].get<int64_t>(), 0);
    for (const char* key : {"success", "reached_end", "failure", "lateral_p95_m", "lateral_max_m", "place_p95_m",
                            "end_error_m", "key_switches", "relocalizations", "processing_ms_median", "start_m"}) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
    EXPECT_EQ(row["success"].get<bool>(), row["failure"].get<std::string>().empty());
  }
  const auto& teach = (*r)["teach"];
  ASSERT_EQ(teach.size(), 1u);
  EXPECT_GT(teach[0]["frames"].get<int64_t>(), 30);
  EXPECT_GE(teach[0]["key_images"]["lines+points"].get<int64_t>(), 2);
  const std::string text = (*r)["text"];
  EXPECT_NE(text.find("lat_p95"), std::string::npos);
  EXPECT_NE(text.find("place_p95"), std::string::npos);
  EXPECT_NE(text.find("of 4 runs succeeded"), std::string::npos) << text;
  std::printf("%s", text.c_str());
  // The maps are in the work folder, one per family, with the recording beside them, and the
  // stamp that says what they were made from.
  EXPECT_TRUE(fs::exists(dir / "work" / "room" / "lines_points.db"));
  EXPECT_TRUE(fs::exists(dir / "work" / "room" / "rec" / "groundtruth.csv"));
  EXPECT_TRUE(fs::exists(dir / "work" / "room" / "teach.json"));
  EXPECT_FALSE(teach[0]["reused"].get<bool>());
  const auto& summary = (*r)["summary"];
  ASSERT_EQ(summary.size(), 4u);
  for (size_t i = 0; i < summary.size(); ++i) {
    EXPECT_EQ(summary[i]["runs"], 1);
    EXPECT_EQ(summary[i]["lateral_p95_max_m"], rows[i]["lateral_p95_m"]);
    EXPECT_EQ(rows[i]["seed"], 1);
    EXPECT_EQ(rows[i]["within_goal"].get<bool>(),
              rows[i]["success"].get<bool>() &&
                  rows[i]["lateral_p95_m"].get<double>() <= rows[i]["lateral_goal_m"].get<double>());
  }
  EXPECT_EQ(rows[3]["lateral_goal_m"], 0.10);  // MI
  EXPECT_EQ(rows[0]["lateral_goal_m"], 0.05);

  // Two seeds on the same maps, reused: each row runs once per seed, seed 1's rows are the first
  // bench's (the runs are deterministic), and the summary spans both seeds.
  o.reuse_teach = true;
  o.seeds = {1, 2};
  auto two = RunBenchSim(o);
  ASSERT_TRUE(two.ok()) << two.status().ToString();
  EXPECT_TRUE((*two)["teach"][0]["reused"].get<bool>());
  const auto& rows2 = (*two)["rows"];
  ASSERT_EQ(rows2.size(), 8u);
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows2[2 * i]["seed"], 1);
    EXPECT_EQ(rows2[2 * i + 1]["seed"], 2);
    EXPECT_EQ(rows2[2 * i]["family"], rows[i]["family"]);
    EXPECT_EQ(rows2[2 * i]["lateral_p95_m"], rows[i]["lateral_p95_m"]) << i;
    EXPECT_EQ(rows2[2 * i]["frames"], rows[i]["frames"]) << i;
    EXPECT_EQ((*two)["summary"][i]["runs"], 2);
  }
  EXPECT_NE((*two)["text"].get<std::string>().find("p95_worst"), std::string::npos);

  // A damaged stamp is not reused (here its settings match but a field has the wrong type; one
  // that does not parse, or of other teach settings, is not either): the maps are made again, the
  // same, and the stamp rewritten.
  {
    const fs::path stamp_file = dir / "work" / "room" / "teach.json";
    std::ifstream in(stamp_file);
    nlohmann::json stamp = nlohmann::json::parse(in, nullptr, false);
    ASSERT_TRUE(stamp.is_object());
    stamp["frames"] = "many";
    in.close();
    std::ofstream(stamp_file) << stamp.dump();
  }
  o.seeds = {1};
  auto again = RunBenchSim(o);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_FALSE((*again)["teach"][0]["reused"].get<bool>());
  EXPECT_EQ((*again)["rows"][0]["lateral_p95_m"], rows[0]["lateral_p95_m"]);
  o.seeds = {};
  EXPECT_FALSE(RunBenchSim(o).ok());
}

// ---------------------------------------------------------------------------------------------
// Closed loop. Every (world, family, law) runs once in CI, each under another condition: the
// full cross product is `navd bench-sim`.

struct LoopCase {
  const char* world;
  KeyFamily family;
  CombineLaw law;
  double start_fraction;  // 0 = the teach start
  double light_gain;
  uint64_t seed;
};

void PrintTo(const LoopCase& c, std::ostream* os) {
  *os << c.world << " " << KeyFamilyName(c.family) << " " << CombineLawName(c.law) << " start " << c.start_fraction
      << " light " << c.light_gain << " seed " << c.seed;
}

std::string CaseName(const ::testing::TestParamInfo<LoopCase>& info) {
  const LoopCase& c = info.param;
  std::string family = c.family == KeyFamily::kMi ? "Mi" : c.family == KeyFamily::kLines ? "Lines" : "LinesPoints";
  if (c.family == KeyFamily::kLinesPoints) family += c.law == CombineLaw::kWeighted ? "Weighted" : "LeastSquares";
  std::string world = c.world;
  for (char& ch : world) {
    if (ch == '_') ch = 'X';
  }
  return world + "_" + family + (c.start_fraction > 0 ? "_PartWay" : "_FromStart") +
         (c.light_gain < 1 ? "_Dark" : "_Bright") + "_Seed" + std::to_string(c.seed);
}

class ClosedLoop : public ::testing::TestWithParam<LoopCase> {};

TEST_P(ClosedLoop, RepeatsTheTaughtPath) {
  const LoopCase& c = GetParam();
  const TeachMaps maps = Teach(c.world);
  ASSERT_FALSE(maps.maps.empty());
  const TeachMap* map = maps.Find(c.family);
  ASSERT_NE(map, nullptr);
  const fs::path dir = TestDir();
  SimRunOptions o;
  o.map_path = map->map;
  o.route = "teach";
  o.world_file = WorldFile(c.world);
  o.navigator.settings.law = c.law;
  if (c.start_fraction > 0) o.start_at = c.start_fraction * maps.path_length_m;
  o.seed = c.seed;
  o.light_gain = c.light_gain;
  o.occluders = true;
  o.fps = kTeachFps;
  // Time enough to drive the rest of the path at the turning speed; a run going astray ends
  // there instead of at RunNavSim's default (3 times that).
  o.max_seconds = (1.0 - c.start_fraction) * maps.path_length_m / o.navigator.settings.turn_speed + 20.0;
  o.report_path = dir / "RUN.json";
  auto r = RunNavSim(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const double limit = c.family == KeyFamily::kMi ? 0.10 : 0.05;
  std::printf("[ result ] %s: success %d, lateral median %.3f p95 %.3f max %.3f m, end error %.3f m, %d key "
              "switches of %lld key images, %d relocalizations, %lld frames (%lld with people in view, closest %.2f m), "
              "%.1f ms median per frame, place error p95 %.3f m over %lld frames\n",
              CaseName({c, 0}).c_str(), int(r->success), r->lateral_error_m.median, r->lateral_error_m.p95,
              r->lateral_error_m.max, r->end_error_m, r->key_switches, static_cast<long long>(map->key_images),
              r->relocalizations, static_cast<long long>(r->frames), static_cast<long long>(r->occluded_frames),
              r->closest_walker_m, r->processing_ms.median, r->place_error_m.p95, static_cast<long long>(r->place_known_frames));
  EXPECT_TRUE(r->success) << r->failure;
  EXPECT_TRUE(r->reached_end);
  // People were seen, and let the robot by (robot radius 0.25 m, a walker's half depth 0.15 m).
  EXPECT_GT(r->occluded_frames, 5);
  EXPECT_EQ(std::count_if(r->log.begin(), r->log.end(), [](const SimRunFrame& f) { return f.occluded; }),
            r->occluded_frames);
  EXPECT_GT(r->closest_walker_m, 0.45);
  EXPECT_LE(r->lateral_error_m.p95, limit);
  // The navigator knows where along the edge it is (its place against the true one, on the
  // frames where it holds it as known; the CI cases 0.9-6.5 cm for the line families on
  // 21 December 17:30; MI's zoom is coarser, 2.1-52 cm, and is not bounded here).
  EXPECT_GT(r->place_known_frames, 0);
  if (c.family != KeyFamily::kMi) {
    EXPECT_LE(r->place_error_m.p95, 0.10);
  }
  EXPECT_LE(r->end_error_m, 0.5);
  // From the start every key image is passed; from part-way, those after the start.
  EXPECT_GE(r->key_switches, c.start_fraction > 0 ? 1 : int(map->key_images) - 3);
  EXPECT_LE(r->key_switches, int(map->key_images) - 2);
  // It drove the route, not a short cut: the distance is the remaining taught length.
  EXPECT_GT(r->distance_m, 0.8 * (1.0 - c.start_fraction) * maps.path_length_m);
  EXPECT_LT(r->distance_m, 1.2 * (1.0 - c.start_fraction) * maps.path_length_m + 0.3);
  auto text = ReadFileBytes(o.report_path.value());
  ASSERT_TRUE(text.ok());
  const auto j = nlohmann::json::parse(*text);
  EXPECT_EQ(j["summary"]["success"], r->success);
  EXPECT_EQ(j["frames"].size(), size_t(r->frames));
  EXPECT_EQ(j["frames"].back()["state"], "end");
  EXPECT_EQ(j["summary"]["place_known_frames"].get<int64_t>(), r->place_known_frames);
  EXPECT_TRUE(j["frames"].back().contains("place_m"));
}

// Each world gets both start places and both light gains over its four laws; people cross the
// path in every run. Every (world, family, law) that meets the target runs under two seeds or more
// (the seed moves the walkers and the image and odometry noise; the closed loop is sensitive to
// them).
INSTANTIATE_TEST_SUITE_P(
    Worlds, ClosedLoop,
    ::testing::Values(LoopCase{"room", KeyFamily::kLines, CombineLaw::kWeighted, 0.0, 0.7, 1},
                      LoopCase{"room", KeyFamily::kLines, CombineLaw::kWeighted, 0.0, 0.7, 22},
                      LoopCase{"room", KeyFamily::kLines, CombineLaw::kWeighted, 0.0, 1.3, 33},
                      LoopCase{"room", KeyFamily::kLines, CombineLaw::kWeighted, 0.3, 0.7, 32},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.3, 1.3, 2},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.3, 0.7, 32},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.0, 0.7, 31},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.0, 1.3, 33},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.3, 0.7, 34},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.0, 1.3, 3},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.0, 0.7, 31},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.3, 0.7, 32},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.0, 1.3, 33},
                      LoopCase{"room", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.3, 0.7, 34},
                      LoopCase{"room", KeyFamily::kMi, CombineLaw::kWeighted, 0.0, 0.7, 31},
                      LoopCase{"room", KeyFamily::kMi, CombineLaw::kWeighted, 0.3, 0.7, 34},
                      LoopCase{"room", KeyFamily::kMi, CombineLaw::kWeighted, 0.3, 0.7, 4},
                      LoopCase{"corridor", KeyFamily::kLines, CombineLaw::kWeighted, 0.3, 1.3, 5},
                      LoopCase{"corridor", KeyFamily::kLines, CombineLaw::kWeighted, 0.3, 1.3, 23},
                      LoopCase{"corridor", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.0, 0.7, 6},
                      LoopCase{"corridor", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.0, 0.7, 24},
                      LoopCase{"corridor", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.3, 0.7, 7},
                      LoopCase{"corridor", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.3, 0.7, 21},
                      LoopCase{"corridor", KeyFamily::kMi, CombineLaw::kWeighted, 0.0, 1.3, 8},
                      LoopCase{"corridor", KeyFamily::kMi, CombineLaw::kWeighted, 0.0, 1.3, 22},
                      LoopCase{"room_corridor", KeyFamily::kLines, CombineLaw::kWeighted, 0.0, 1.3, 9},
                      LoopCase{"room_corridor", KeyFamily::kLines, CombineLaw::kWeighted, 0.0, 1.3, 23},
                      LoopCase{"room_corridor", KeyFamily::kLines, CombineLaw::kWeighted, 0.3, 0.7, 32},
                      LoopCase{"room_corridor", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.3, 0.7, 10},
                      LoopCase{"room_corridor", KeyFamily::kLinesPoints, CombineLaw::kWeighted, 0.3, 0.7, 22},
                      LoopCase{"room_corridor", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.0, 0.7, 11},
                      LoopCase{"room_corridor", KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, 0.0, 0.7, 24},
                      LoopCase{"room_corridor", KeyFamily::kMi, CombineLaw::kWeighted, 0.3, 1.3, 12},
                      LoopCase{"room_corridor", KeyFamily::kMi, CombineLaw::kWeighted, 0.3, 0.7, 32},
                      LoopCase{"room_corridor", KeyFamily::kMi, CombineLaw::kWeighted, 0.3, 1.3, 21},
                      LoopCase{"room_corridor", KeyFamily::kMi, CombineLaw::kWeighted, 0.3, 1.3, 22}),
    CaseName);

// Known failures: none. A case that misses the target is kept here, not loosened, with its
// figures (run with --gtest_also_run_disabled_tests), in an
// INSTANTIATE_TEST_SUITE_P(DISABLED_KnownFailures, ClosedLoop, ...). The cases' figures are in
// docs/results.md, their history in docs/navigation-journal.md.

// More seeds for evaluating a change of the navigation core (not run in CI; about 6 minutes on two
// cores with GTEST_TOTAL_SHARDS=2): the two worlds with turns, every family and law, seeds 31-34,
// odd seeds from the start, even ones from 30 %, light 0.7 except seed 33 (1.3).
std::vector<LoopCase> MoreSeedCases() {
  std::vector<LoopCase> v;
  for (const char* w : {"room", "room_corridor"}) {
    for (uint64_t seed : {31, 32, 33, 34}) {
      const double start = seed % 2 ? 0.0 : 0.3;
      const double light = seed % 3 ? 0.7 : 1.3;
      v.push_back({w, KeyFamily::kLines, CombineLaw::kWeighted, start, light, seed});
      v.push_back({w, KeyFamily::kLinesPoints, CombineLaw::kWeighted, start, light, seed});
      v.push_back({w, KeyFamily::kLinesPoints, CombineLaw::kLeastSquares, start, light, seed});
      v.push_back({w, KeyFamily::kMi, CombineLaw::kWeighted, start, light, seed});
    }
  }
  return v;
}
INSTANTIATE_TEST_SUITE_P(DISABLED_MoreSeeds, ClosedLoop, ::testing::ValuesIn(MoreSeedCases()), CaseName);

}  // namespace
}  // namespace vmap::navsim
