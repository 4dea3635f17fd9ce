// Key-image selection on simulator teach runs (the thesis's rooms and corridors) and on a real
// sequence: the rules of 5.2.2, 6.2.2 and 7.2.1, what is stored, and atomic re-runs.
#include "libmap/mapping/select_keys.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"
#include "libmap/io/calibration.h"
#include "libmap/mapping/contact_sheet.h"
#include "libmap/ops/import.h"
#include "libmap/sim/record.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

struct Recording {
  fs::path dir;
  fs::path map;
  std::vector<OdometryRow> truth;  // ground truth per frame
};

// Names the scratch folders of this build's test binary: other builds of the project (other build
// folders) may run the same tests at the same time.
std::string BuildTag() {
  std::error_code ec;
  return Sha256Hex(fs::read_symlink("/proc/self/exe", ec).string()).substr(0, 10);
}

// Records `path` of `world` in the simulator and imports it as sequence "teach". Recordings are
// cached on disk for the test processes of one build (ctest runs every test in its own process,
// several at a time), under a lock; each caller gets its own copy of the map.
Recording RecordAndImport(const std::string& world, const std::string& path, double fps, double speed,
                          double max_seconds) {
  char key[160];
  std::snprintf(key, sizeof key, "%s_%s_%.1f_%.2f_%.0f", world.c_str(), path.c_str(), fps, speed, max_seconds);
  const fs::path world_file = fs::path(VMAP_SOURCE_DIR) / "data" / "worlds" / (world + ".yaml");
  std::string stamp = std::string(__DATE__ "_" __TIME__ "_") + Sha256Hex(*ReadFileBytes(world_file)).substr(0, 12);
  for (char& c : stamp) {
    if (c == ' ' || c == ':') c = '_';
  }
  const fs::path cache = fs::path(::testing::TempDir()) / ("vmap_keys_cache_" + stamp) / key;
  fs::create_directories(cache.parent_path());
  const int lock = ::open((cache.string() + ".lock").c_str(), O_CREAT | O_RDWR, 0644);
  ::flock(lock, LOCK_EX);
  if (!fs::exists(cache / "done")) {
    fs::remove_all(cache);
    sim::RecordSimOptions o;
    o.world_file = world_file;
    o.path_name = path;
    o.out_dir = cache / "rec";
    o.fps = fps;
    o.speed = speed;
    o.seed = 7;
    o.max_seconds = max_seconds;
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
    std::ofstream(cache / "done") << "ok\n";
  }
  ::flock(lock, LOCK_UN);
  ::close(lock);
  Recording r;
  r.dir = fs::path(::testing::TempDir()) /
          ("vmap_keys_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" + key +
           "_" + BuildTag());
  fs::remove_all(r.dir);
  fs::create_directories(r.dir);
  r.map = r.dir / "map.db";
  fs::copy_file(cache / "map.db", r.map);
  auto truth = LoadOdometryCsv(cache / "rec" / "groundtruth.csv");
  EXPECT_TRUE(truth.ok());
  if (truth.ok()) r.truth = *truth;
  return r;
}

SelectKeysResult Select(const fs::path& map, KeyFamily family, const SelectionThresholds& t = {}) {
  SelectKeysOptions o;
  o.map_path = map;
  o.sequence = "teach";
  o.family = family;
  o.thresholds = t;
  auto r = RunSelectKeys(o);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : SelectKeysResult{};
}

// Mean distance between consecutive key images over intervals where the true heading turns fast
// (> 0.6 rad per metre) and where it hardly turns (< 0.1 rad/m).
std::pair<double, double> TurnAndStraightSpacing(const Recording& rec, const std::vector<int64_t>& keys) {
  double turn_sum = 0, straight_sum = 0;
  int turn_n = 0, straight_n = 0;
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    double dist = 0, turn = 0;
    for (int64_t f = keys[i]; f < keys[i + 1]; ++f) {
      const auto& p = rec.truth[size_t(f)].pose;
      const auto& q = rec.truth[size_t(f + 1)].pose;
      dist += std::hypot(q.x - p.x, q.y - p.y);
      turn += std::abs(std::remainder(q.theta - p.theta, 2 * M_PI));
    }
    if (dist < 1e-6) continue;
    if (turn / dist > 0.6) {
      turn_sum += dist;
      ++turn_n;
    } else if (turn / dist < 0.1) {
      straight_sum += dist;
      ++straight_n;
    }
  }
  return {turn_n ? turn_sum / turn_n : NAN, straight_n ? straight_sum / straight_n : NAN};
}

void ExpectBasicSelection(const fs::path& map, const SelectKeysResult& r, int64_t frames, KeyFamily family) {
  ASSERT_GE(r.key_frames.size(), 2u);
  EXPECT_EQ(r.key_frames.front(), 0);
  EXPECT_EQ(r.key_frames.back(), frames - 1);
  for (size_t i = 1; i < r.key_frames.size(); ++i) EXPECT_LT(r.key_frames[i - 1], r.key_frames[i]);
  auto store = MapStore::Open(map);
  ASSERT_TRUE(store.ok());
  auto seq = (*store)->FindSequence("teach");
  auto keys = (*store)->ListKeyImages((*seq)->id);
  ASSERT_EQ(keys->size(), r.key_frames.size());
  int with_corners = 0, with_orb = 0;
  for (const auto& k : *keys) {
    EXPECT_EQ(k.family, KeyFamilyName(family));
    EXPECT_EQ(k.channels, 1);
    std::map<std::string, int64_t> counts(k.feature_counts.begin(), k.feature_counts.end());
    if (family == KeyFamily::kMi) {
      EXPECT_TRUE(counts.empty());
    } else {
      EXPECT_GT(counts["lines"], 0);
    }
    if (family == KeyFamily::kLinesPoints) {
      with_corners += counts["fast"] > 0;
      with_orb += counts["orb"] > 0;
    }
  }
  // A key image facing a plain wall may have no corner; most must have some.
  if (family == KeyFamily::kLinesPoints) {
    EXPECT_GE(with_corners, int(0.9 * double(keys->size())));
    EXPECT_GE(with_orb, int(0.9 * double(keys->size())));
  }
  auto edges = (*store)->ListEdges();
  EXPECT_EQ(edges->size(), r.key_frames.size() - 1);
  auto route = (*store)->FindRoute("teach");
  ASSERT_TRUE(route.ok() && route->has_value());
  EXPECT_EQ((*route)->keys.size(), r.key_frames.size());
  EXPECT_EQ((*route)->family, KeyFamilyName(family));
  auto problems = (*store)->Check();
  ASSERT_TRUE(problems.ok());
  EXPECT_TRUE(problems->empty()) << (*problems)[0];
}

// Every pair of consecutive key images shares at least the threshold it was selected with, which
// is the rule's (`rule`) except where the key image itself has fewer features (low texture); pairs
// of consecutive frames that could not share that much ("forced": the camera sweeping a plain wall
// in a turn) are few.
void ExpectSharedAtLeastThreshold(const SelectKeysResult& r, int rule, double max_forced_fraction = 0.1) {
  ASSERT_EQ(r.shared.size(), r.thresholds.size());
  int forced = 0;
  for (size_t i = 0; i < r.shared.size(); ++i) {
    EXPECT_LE(r.thresholds[i], rule);
    if (r.forced[i]) {
      ++forced;
      EXPECT_EQ(r.key_frames[i] + 1, r.key_frames[i + 1]);
      continue;
    }
    EXPECT_GE(r.shared[i], r.thresholds[i]) << "key images " << i << " and " << i + 1;
    EXPECT_GE(r.thresholds[i], 3);
  }
  EXPECT_LE(forced, int(max_forced_fraction * double(r.shared.size())) + 1);
}

// The room of the thesis's chapter 6 experiments: the whole 10 m loop at 7.5 frames/s.
Recording Room() { return RecordAndImport("room", "loop", 7.5, 0.3, 0); }
// The first 8 s of it, for the tests of the command's mechanics.
Recording ShortRoom() { return RecordAndImport("room", "loop", 7.5, 0.3, 8); }

double Mean(const std::vector<double>& v) {
  double m = 0;
  for (double d : v) m += d;
  return v.empty() ? NAN : m / double(v.size());
}

TEST(RoomSelection, LinesPoints) {
  const Recording room = Room();
  const SelectionThresholds t;
  const auto r = Select(room.map, KeyFamily::kLinesPoints, t);
  ExpectBasicSelection(room.map, r, int64_t(room.truth.size()), KeyFamily::kLinesPoints);
  // Consecutive key images share at least epsilon features (7.2.1).
  ExpectSharedAtLeastThreshold(r, t.min_features);
  // Thesis Table 7.1: roughly one key image per 0.2-0.5 m.
  EXPECT_GE(Mean(r.spacing_m), 0.15);
  EXPECT_LE(Mean(r.spacing_m), 0.6);
  const auto [turn, straight] = TurnAndStraightSpacing(room, r.key_frames);
  EXPECT_LT(turn, straight) << "key images should be denser in turns";
  // A stricter epsilon keeps more key images.
  SelectionThresholds strict;
  strict.min_features = 2 * t.min_features;
  const auto b = Select(room.map, KeyFamily::kLinesPoints, strict);
  EXPECT_GT(b.key_frames.size(), r.key_frames.size());
  EXPECT_TRUE(b.replaced);
}

TEST(RoomSelection, Lines) {
  const Recording room = Room();
  const SelectionThresholds t;
  const auto r = Select(room.map, KeyFamily::kLines, t);
  ExpectBasicSelection(room.map, r, int64_t(room.truth.size()), KeyFamily::kLines);
  ExpectSharedAtLeastThreshold(r, t.min_lines);  // 6.2.2: at least 20 lines survive
  const auto [turn, straight] = TurnAndStraightSpacing(room, r.key_frames);
  EXPECT_LT(turn, straight) << "key images should be denser in turns";
}

// The rotation cap (SelectionThresholds::max_rotation_rad): in the room's turns no two
// consecutive key images are more than the cap apart in odometry heading, which adds key images
// there and only there.
TEST(RoomSelection, RotationCapAddsKeyImagesInTurns) {
  const Recording room = Room();
  SelectionThresholds none;
  none.max_rotation_rad = 0;
  const auto uncapped = Select(room.map, KeyFamily::kLines, none);
  SelectionThresholds capped;
  capped.max_rotation_rad = 0.1;
  const auto r = Select(room.map, KeyFamily::kLines, capped);
  ExpectBasicSelection(room.map, r, int64_t(room.truth.size()), KeyFamily::kLines);
  auto store = MapStore::Open(room.map);
  ASSERT_TRUE(store.ok());
  auto seq = (*store)->FindSequence("teach");
  ASSERT_TRUE(seq.ok() && seq->has_value());
  auto frames = (*store)->ListFrames((*seq)->id);
  ASSERT_TRUE(frames.ok());
  auto heading = [&](int64_t f) { return (*frames)[size_t(f)].odometry->theta; };
  double widest = 0, widest_uncapped = 0;
  for (size_t i = 0; i + 1 < r.key_frames.size(); ++i) {
    widest = std::max(widest, std::abs(std::remainder(heading(r.key_frames[i + 1]) - heading(r.key_frames[i]), 2 * M_PI)));
  }
  for (size_t i = 0; i + 1 < uncapped.key_frames.size(); ++i) {
    widest_uncapped = std::max(widest_uncapped, std::abs(std::remainder(heading(uncapped.key_frames[i + 1]) -
                                                                        heading(uncapped.key_frames[i]), 2 * M_PI)));
  }
  EXPECT_LE(widest, 0.1 + 1e-9);
  EXPECT_GT(widest_uncapped, 0.15) << "the room's turns need the cap";
  EXPECT_GT(r.key_frames.size(), uncapped.key_frames.size());
  // The straights keep their spacing: the cap adds key images in turns only.
  EXPECT_LT(r.key_frames.size(), uncapped.key_frames.size() + 40);
  const auto [turn, straight] = TurnAndStraightSpacing(room, r.key_frames);
  const auto [turn0, straight0] = TurnAndStraightSpacing(room, uncapped.key_frames);
  EXPECT_LT(turn, turn0);
  EXPECT_NEAR(straight, straight0, 0.25 * straight0);
  SelectionThresholds bad;
  bad.max_rotation_rad = -1;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(RoomSelection, MutualInformation) {
  const Recording room = Room();
  const auto r = Select(room.map, KeyFamily::kMi);
  ExpectBasicSelection(room.map, r, int64_t(room.truth.size()), KeyFamily::kMi);
  const auto [turn, straight] = TurnAndStraightSpacing(room, r.key_frames);
  EXPECT_LT(turn, straight) << "key images should be denser in turns";
}

TEST(SelectKeysCommand, InterruptedRerunKeepsThePreviousSelection) {
  const Recording room = ShortRoom();
  const auto first = Select(room.map, KeyFamily::kLines);
  SelectKeysOptions o;
  o.map_path = room.map;
  o.sequence = "teach";
  o.family = KeyFamily::kLinesPoints;
  std::atomic<bool> cancel{false};
  auto r = RunSelectKeys(o, [&](int64_t done, int64_t) { if (done == 20) cancel = true; }, &cancel);
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
  auto store = MapStore::Open(room.map);
  auto seq = (*store)->FindSequence("teach");
  auto keys = (*store)->ListKeyImages((*seq)->id);
  ASSERT_EQ(keys->size(), first.key_frames.size());
  EXPECT_EQ(keys->front().family, "lines");
  EXPECT_EQ((*(*store)->FindRoute("teach"))->keys.size(), first.key_frames.size());
}

TEST(SelectKeysCommand, ContactSheetAndRouteName) {
  const Recording room = ShortRoom();
  SelectKeysOptions so;
  so.map_path = room.map;
  so.sequence = "teach";
  so.family = KeyFamily::kLines;
  so.route = "to-the-door";
  auto r = RunSelectKeys(so);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->route, "to-the-door");
  ContactSheetOptions o;
  o.map_path = room.map;
  o.sequence = "teach";
  o.output = room.dir / "sheet.png";
  o.columns = 5;
  o.thumb_width = 100;
  auto s = RunExportContactSheet(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->key_images, int(r->key_frames.size()));
  EXPECT_EQ(s->width, 100 * std::min(5, int(r->key_frames.size())));
  EXPECT_TRUE(fs::exists(o.output));
  // The labels give the odometry path length from the first key image, as select-keys measures
  // the spacing (not the straight chords between key images).
  ASSERT_EQ(s->distance_m.size(), r->key_frames.size());
  ASSERT_EQ(r->spacing_m.size() + 1, r->key_frames.size());
  double along = 0.0;
  for (size_t i = 0; i < s->distance_m.size(); ++i) {
    if (i > 0) along += r->spacing_m[i - 1];
    EXPECT_NEAR(s->distance_m[i], along, 1e-9) << i;
  }
}

// The frames are prepared on several threads and handed to the tracking in order: the selection
// is the same with any number of them.
TEST(SelectKeysCommand, PreparationThreadsDoNotChangeTheSelection) {
  const Recording room = ShortRoom();
  SelectKeysOptions o;
  o.map_path = room.map;
  o.sequence = "teach";
  o.family = KeyFamily::kLinesPoints;
  auto two = RunSelectKeys(o);
  ASSERT_TRUE(two.ok()) << two.status().ToString();
  for (int threads : {1, 3}) {
    o.prepare_threads = threads;
    auto r = RunSelectKeys(o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(r->key_frames, two->key_frames) << threads;
    EXPECT_EQ(r->shared, two->shared) << threads;
    EXPECT_EQ(r->thresholds, two->thresholds) << threads;
  }
  o.prepare_threads = 0;
  EXPECT_EQ(RunSelectKeys(o).status().code(), StatusCode::kInvalidArgument);
}

// A frame that cannot be read in the middle of the sequence (a referenced image deleted since the
// import) stops the selection with an error that names it, while other threads were preparing the
// frames after it; the previous selection stays.
TEST(SelectKeysCommand, UnreadableFrameStopsTheSelection) {
  const Recording room = ShortRoom();
  const fs::path images = room.dir / "images";
  fs::create_directories(images);
  {
    auto store = MapStore::Open(room.map);
    ASSERT_TRUE(store.ok());
    auto seq = (*store)->FindSequence("teach");
    auto frames = (*store)->ListFrames((*seq)->id);
    ASSERT_TRUE(frames.ok());
    for (const auto& f : *frames) {
      char name[32];
      std::snprintf(name, sizeof name, "f%04lld.png", static_cast<long long>(f.index));
      auto bytes = (*store)->ReadFrameImage(f);
      ASSERT_TRUE(bytes.ok());
      std::ofstream(images / name, std::ios::binary) << *bytes;
    }
  }
  ImportOptions io;
  io.map_path = room.dir / "referenced.db";
  io.name = "teach";
  io.images_dir = images;
  io.reference = true;
  ASSERT_TRUE(RunImport(io).ok());
  const auto first = Select(io.map_path, KeyFamily::kLines);
  ASSERT_GE(first.key_frames.size(), 2u);
  fs::remove(images / "f0030.png");
  SelectKeysOptions o;
  o.map_path = io.map_path;
  o.sequence = "teach";
  o.family = KeyFamily::kLinesPoints;
  auto r = RunSelectKeys(o);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("frame 30"), std::string::npos) << r.status().ToString();
  auto store = MapStore::Open(io.map_path);
  auto seq = (*store)->FindSequence("teach");
  auto keys = (*store)->ListKeyImages((*seq)->id);
  ASSERT_EQ(keys->size(), first.key_frames.size());
  EXPECT_EQ(keys->front().family, "lines");
}

TEST(SelectKeys, ErrorsNameTheProblem) {
  SelectKeysOptions o;
  o.map_path = fs::path(::testing::TempDir()) / "vmap_no_such_map.db";
  o.sequence = "x";
  EXPECT_EQ(RunSelectKeys(o).status().code(), StatusCode::kNotFound);
  o.thresholds.min_lines = 5;
  EXPECT_NE(RunSelectKeys(o).status().message().find("--min-lines"), std::string::npos);
  EXPECT_EQ(ParseKeyFamily("surf").status().code(), StatusCode::kInvalidArgument);
}

// The thesis's corridors: one key image per 0.2-0.5 m with lines + points (Table 7.1), more in the
// turn than on the straight. The first 75 s of the L: 20 m of corridor, the turn, and a little.
TEST(CorridorSelection, LinesPointsDensity) {
  const Recording rec = RecordAndImport("corridor", "L", 7.5, 0.3, 75);
  const SelectionThresholds t;
  const auto r = Select(rec.map, KeyFamily::kLinesPoints, t);
  ExpectBasicSelection(rec.map, r, int64_t(rec.truth.size()), KeyFamily::kLinesPoints);
  // In the turn the camera sweeps the plain walls of the corner for a second or two.
  ExpectSharedAtLeastThreshold(r, t.min_features, 0.25);
  EXPECT_GE(Mean(r.spacing_m), 0.2);
  EXPECT_LE(Mean(r.spacing_m), 0.5);
  const auto [turn, straight] = TurnAndStraightSpacing(rec, r.key_frames);
  EXPECT_LT(turn, straight) << "key images should be denser in the turn";
}

// The other worlds, shortened: the rules hold and consecutive key images share what they must.
class WorldSelection : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(WorldSelection, LinesPointsRuleHolds) {
  const Recording rec = RecordAndImport(GetParam().first, GetParam().second, 7.5, 0.3, 25);
  const SelectionThresholds t;
  const auto r = Select(rec.map, KeyFamily::kLinesPoints, t);
  ExpectBasicSelection(rec.map, r, int64_t(rec.truth.size()), KeyFamily::kLinesPoints);
  ExpectSharedAtLeastThreshold(r, t.min_features);
  EXPECT_GE(Mean(r.spacing_m), 0.1);
  EXPECT_LE(Mean(r.spacing_m), 0.8);
}

INSTANTIATE_TEST_SUITE_P(Worlds, WorldSelection,
                         ::testing::Values(std::make_pair("room_corridor", "through"),
                                           std::make_pair("junction", "west_south")),
                         [](const auto& param_info) { return std::string(param_info.param.first); });

// A map of each family from the real 640x480 office sequence (no intrinsics: assumed).
TEST(RealSelection, OfficeSequenceEachFamily) {
  const fs::path frames = fs::path(VMAP_SHARED_DATA_DIR) / "real" / "office_realsense" / "rgb";
  if (!fs::exists(frames)) GTEST_SKIP() << frames << " is not here";
  const fs::path dir = fs::path(::testing::TempDir()) / ("vmap_keys_office_" + BuildTag());
  fs::remove_all(dir);
  fs::create_directories(dir);
  ImportOptions io;
  io.map_path = dir / "map.db";
  io.name = "teach";
  io.images_dir = frames;
  io.every = 2;
  ASSERT_TRUE(RunImport(io).ok());
  for (KeyFamily f : {KeyFamily::kMi, KeyFamily::kLines, KeyFamily::kLinesPoints}) {
    const auto r = Select(io.map_path, f);
    ExpectBasicSelection(io.map_path, r, 97, f);
    EXPECT_TRUE(r.camera_assumed);
    // A handheld office walk-through changes view a lot: more than the two end images.
    EXPECT_GT(r.key_frames.size(), 2u) << KeyFamilyName(f);
  }
}

}  // namespace
}  // namespace vmap
