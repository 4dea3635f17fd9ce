// Open-loop replay: a teach run replayed against its own map localizes on every frame, passes the
// key images in order and ends; a real recording follows its key images; bad folders are refused
// with the file named.
#include "libmap/navigation/replay.h"

#include <algorithm>
#include <fstream>
#include <functional>
#include <string_view>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "libmap/core/files.h"
#include "libmap/io/calibration.h"
#include "libmap/mapping/select_keys.h"
#include "libmap/ops/import.h"
#include "libmap/navsim/teach_cache.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

// 12 s of the room's loop at 7.5 frames/s (90 frames): its first straight side and the start of
// the turn. The maps hold the first 80 frames, so a replay of the whole recording goes on 10
// frames past the route's last key image, as a robot does until it has seen the route end.
constexpr int64_t kMapFrames = 80;
navsim::TeachMaps Teach() { return navsim::testing::CachedTeachMaps("room", 7.5, 12, kMapFrames); }

fs::path TestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "_" + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const fs::path dir = fs::path(::testing::TempDir()) / ("vmap_replay_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<int64_t> KeyFrames(const fs::path& map) {
  auto store = MapStore::Open(map);
  EXPECT_TRUE(store.ok());
  auto seq = (*store)->FindSequence("teach");
  auto keys = (*store)->ListKeyImages((*seq)->id);
  std::vector<int64_t> out;
  for (const auto& k : *keys) out.push_back(k.frame_index);
  return out;
}

class ReplayTeach : public ::testing::TestWithParam<KeyFamily> {};

TEST_P(ReplayTeach, LocalizesEveryFrameAndPassesTheKeysInOrder) {
  const auto maps = Teach();
  ASSERT_FALSE(maps.maps.empty());
  const auto* map = maps.Find(GetParam());
  ASSERT_NE(map, nullptr);
  const std::vector<int64_t> keys = KeyFrames(map->map);
  ASSERT_GE(keys.size(), 3u);
  ASSERT_EQ(keys.back(), kMapFrames - 1);  // select-keys keeps the sequence's last frame
  ASSERT_GT(maps.frames, kMapFrames);
  ReplayOptions o;
  o.map_path = map->map;
  o.route = "teach";
  o.images_dir = maps.recording / "frames";
  o.odometry_file = maps.recording / "odometry.csv";
  o.fps = 7.5;
  auto r = RunReplay(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->summary.frames, maps.frames);
  ASSERT_EQ(r->frames.size(), size_t(maps.frames));
  EXPECT_EQ(r->summary.lost_frames, 0);
  EXPECT_FALSE(r->summary.failed);
  EXPECT_EQ(r->summary.relocalizations, 0);
  EXPECT_TRUE(r->summary.reached_end);
  EXPECT_EQ(r->summary.final_state, "end");
  EXPECT_EQ(r->frames.back().step.state, NavState::kEnd);
  // Every key image is passed, one at a time, in order: (I_P, I_N) = (k, k + 1) for k = 0 ... K - 2.
  EXPECT_EQ(r->summary.key_switches, int(keys.size()) - 2);
  int last_prev = -1;
  bool ended = false;
  int64_t end_frame = -1;
  for (const auto& f : r->frames) {
    SCOPED_TRACE("frame " + std::to_string(f.frame));
    if (f.step.state == NavState::kEnd) {
      // The frame that switches onto the last edge may end the route too (its view is the last
      // key image's, or the edge is a frame long: select-keys' rotation cap makes them short at
      // the end of a turn). The end is seen at the last key image's place, or a few frames on.
      if (!ended) {
        last_prev = std::max(last_prev, f.step.prev);
        EXPECT_GE(f.frame, keys[keys.size() - 2]);
        EXPECT_LE(f.frame, keys.back() + 4) << "the route's end seen late";
        end_frame = f.frame;
      }
      ended = true;
      continue;
    }
    EXPECT_FALSE(ended) << "a frame after the end is not in state end";
    ASSERT_EQ(f.step.state, NavState::kLocalized);
    ASSERT_GE(f.step.prev, 0);
    EXPECT_EQ(f.step.next, f.step.prev + 1);
    EXPECT_TRUE(f.step.prev == last_prev || f.step.prev == last_prev + 1 || last_prev == -1)
        << "from " << last_prev << " to " << f.step.prev;
    if (last_prev == -1) {
      EXPECT_EQ(f.step.prev, 0);
    }
    last_prev = f.step.prev;
    EXPECT_EQ(f.prev_key_frame, keys[size_t(f.step.prev)]);
    EXPECT_EQ(f.next_key_frame, keys[size_t(f.step.next)]);
    // The frame lies on the segment (I_P, I_N), or has just passed I_N: never a segment off
    // (past the last key image: until the end is seen, checked above).
    EXPECT_GE(f.frame, f.prev_key_frame - 2);
    EXPECT_LE(f.frame, size_t(f.step.next) + 1 < keys.size() ? keys[size_t(f.step.next) + 1] : keys.back() + 4);
    EXPECT_GT(f.step.v, 0.0);
  }
  EXPECT_EQ(last_prev, int(keys.size()) - 2);
  // The JSON has the shape `navd replay --json` prints.
  const auto j = ToJson(*r);
  ASSERT_EQ(j["frames"].size(), r->frames.size());
  const auto& f0 = j["frames"][0];
  EXPECT_EQ(f0["frame"], 0);
  EXPECT_EQ(f0["name"], "000000.png");
  EXPECT_EQ(f0["state"], "localized");
  EXPECT_EQ(f0["prev_key_frame"], keys[0]);
  EXPECT_EQ(f0["next_key_frame"], keys[1]);
  EXPECT_EQ(f0["prev_key"], r->frames[0].prev_key.value);
  EXPECT_TRUE(f0.contains("omega") && f0.contains("v") && f0.contains("next_key"));
  // And the step's own fields, as RUN.json's frames have them (NavStepJson).
  EXPECT_EQ(f0["omega_law"].get<double>(), r->frames[0].step.omega_law);
  EXPECT_EQ(f0["place_m"].get<double>(), r->frames[0].step.place_m);
  EXPECT_EQ(f0["place_known"].get<bool>(), r->frames[0].step.place_known);
  for (const char* k : {"omega_lead", "omega_lines", "omega_points", "switch_rule", "edge_fraction_measured",
                        "edge_fraction_source", "mi_n", "ms"}) {
    EXPECT_TRUE(f0.contains(k)) << k;
  }
  EXPECT_EQ(f0["omega_lines"].is_null(), !r->frames[0].step.omega_lines.has_value());
  EXPECT_EQ(j["frames"].back()["state"], "end");
  EXPECT_EQ(j["summary"]["frames"], maps.frames);
  EXPECT_EQ(j["summary"]["reached_end"], true);
  EXPECT_EQ(j["summary"]["key_switches"], int(keys.size()) - 2);
  EXPECT_GT(j["summary"]["processing_ms"]["median"].get<double>(), 0.0);
  std::printf("[ result ] %s: %lld frames, %zu key images, %d switches, end seen at frame %lld (last key image %lld), "
              "processing %.1f ms median, %.1f ms p95\n",
              KeyFamilyName(GetParam()), static_cast<long long>(r->summary.frames), keys.size(),
              r->summary.key_switches, static_cast<long long>(end_frame), static_cast<long long>(keys.back()),
              r->summary.processing_ms_median, r->summary.processing_ms_p95);
}

std::string FamilyName(const ::testing::TestParamInfo<KeyFamily>& p) {
  return p.param == KeyFamily::kMi ? "Mi" : p.param == KeyFamily::kLines ? "Lines" : "LinesPoints";
}

INSTANTIATE_TEST_SUITE_P(Families, ReplayTeach,
                         ::testing::Values(KeyFamily::kLinesPoints, KeyFamily::kLines, KeyFamily::kMi), FamilyName);

// How a replay followed its views along the key images. `teach_frame(i)`: where in the teach
// sequence replayed frame i was taken (fractional between two teach frames); its segment is the
// k with keys[k] <= teach_frame(i) < keys[k + 1], and `lag` is that k less the navigator's I_P.
struct Follow {
  int lost = 0;       // frames neither localized nor at the end
  int behind = 0;     // localized frames 2 or more key images behind the view
  int worst = 0;      // the largest lag
  int least = 0;      // the smallest (-1: I_P one key image ahead of the view)
  int last_prev = 0;  // I_P of the last localized frame
  bool moved_back = false;
  bool ended = false;
  int64_t first_end = -1;  // the first frame in state end
};
Follow FollowOf(const ReplayResult& r, const std::vector<int64_t>& keys, const std::function<double(int64_t)>& teach_frame) {
  Follow out;
  for (const auto& f : r.frames) {
    if (f.step.state == NavState::kEnd) {
      if (!out.ended) out.first_end = f.frame;
      out.ended = true;
      continue;
    }
    if (f.step.state != NavState::kLocalized) {
      ++out.lost;
      continue;
    }
    out.moved_back = out.moved_back || f.step.prev < out.last_prev;
    out.last_prev = f.step.prev;
    const double at = teach_frame(f.frame);
    const int view = int(std::upper_bound(keys.begin(), keys.end(), at, [](double x, int64_t k) { return x < double(k); }) -
                         keys.begin()) - 1;
    const int lag = view - f.step.prev;
    out.worst = std::max(out.worst, lag);
    out.least = std::min(out.least, lag);
    out.behind += lag >= 2;
  }
  return out;
}

// Frames far apart and no odometry (a recording replayed at a quarter of its teach rate; the
// lines map's key images are 4-11 frames apart, 6 at the median): the image rules switch one key
// image per switch_frames frames, slower than the views pass the key images, and only the
// view-ahead rule (ProgressTuning::view_ahead_window) keeps up. (The lines + points map of
// these 80 frames has 8 key images, 12 frames apart: replayed at every 4th frame the image rules
// keep up, at every 10th there are 8 frames to replay. The office test below replays it.)
TEST(ReplayTeachLines, FramesFarApartWithoutOdometryFollowTheKeyImages) {
  const auto maps = Teach();
  ASSERT_FALSE(maps.maps.empty());
  const auto* map = maps.Find(KeyFamily::kLines);
  ASSERT_NE(map, nullptr);
  const std::vector<int64_t> keys = KeyFrames(map->map);
  ASSERT_GE(keys.size(), 12u);
  const fs::path dir = TestDir();
  constexpr int every = 4;
  for (int64_t i = 0; i < kMapFrames; i += every) {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(i));
    fs::create_symlink(maps.recording / "frames" / name, dir / name);
  }
  auto replay = [&](int window) {
    ReplayOptions o;
    o.map_path = map->map;
    o.route = "teach";
    o.images_dir = dir;
    o.fps = 7.5 / every;
    o.navigator.tuning.progress.view_ahead_window = window;
    auto r = RunReplay(o);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? *r : ReplayResult{};
  };
  auto teach_frame = [&](int64_t i) { return double(i * every); };
  const ReplayResult on = replay(ProgressTuning{}.view_ahead_window);
  const ReplayResult off = replay(0);
  ASSERT_EQ(on.frames.size(), size_t((kMapFrames + every - 1) / every));
  const Follow a = FollowOf(on, keys, teach_frame), b = FollowOf(off, keys, teach_frame);
  int moved_on = 0;
  for (const auto& f : on.frames) moved_on += std::string_view(f.step.switch_rule) == "view-ahead";
  EXPECT_GE(moved_on, 1);
  EXPECT_FALSE(a.moved_back);
  EXPECT_EQ(a.lost, 0);
  EXPECT_GE(a.least, -1) << "I_P ahead of the view";
  EXPECT_LE(a.worst, 2);
  EXPECT_TRUE(a.ended || a.last_prev >= int(keys.size()) - 3) << "did not follow the views to the route's end";
  // Without the rule the navigator falls behind the views.
  EXPECT_GT(b.worst, a.worst);
  std::printf("[ result ] lines, every %d-th frame, no odometry: %zu key images, %d moved on by view-ahead; at most %d "
              "key images behind (%d without the rule), %d frames 2 or more behind (%d)\n",
              every, keys.size(), moved_on, a.worst, b.worst, a.behind, b.behind);
}

// A real recording, its even frames imported with `camera` and mapped with `family`, its odd
// frames replayed (no odometry), so that every view lies between two teach frames and none is a
// key image. Empty `keys` (and a GoogleTest failure) where a step failed.
struct RealReplay {
  std::vector<int64_t> keys;
  ReplayResult result;
};
RealReplay ReplayOddFrames(const fs::path& images, const Camera& camera, KeyFamily family, const fs::path& dir) {
  RealReplay out;
  // In the order the import and the replay take them.
  auto frames = ListFilesNatural(images, {".png", ".jpg", ".jpeg"});
  EXPECT_TRUE(frames.ok()) << frames.status().ToString();
  if (!frames.ok()) return out;
  fs::create_directories(dir / "odd");
  for (size_t i = 1; i < frames->size(); i += 2) fs::create_symlink((*frames)[i], dir / "odd" / (*frames)[i].filename());
  const Status saved = SaveCameraYaml(camera, dir / "camera.yaml");
  EXPECT_TRUE(saved.ok()) << saved.ToString();
  if (!saved.ok()) return out;
  ImportOptions io;
  io.map_path = dir / "map.db";
  io.name = "teach";
  io.images_dir = images;
  io.camera_file = dir / "camera.yaml";
  io.every = 2;
  io.reference = true;
  auto imported = RunImport(io);
  EXPECT_TRUE(imported.ok()) << imported.status().ToString();
  if (!imported.ok()) return out;
  SelectKeysOptions so;
  so.map_path = io.map_path;
  so.sequence = "teach";
  so.family = family;
  auto sel = RunSelectKeys(so);
  EXPECT_TRUE(sel.ok()) << sel.status().ToString();
  if (!sel.ok()) return out;
  ReplayOptions o;
  o.map_path = io.map_path;
  o.route = "teach";
  o.images_dir = dir / "odd";
  auto r = RunReplay(o);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return out;
  out.keys = KeyFrames(io.map_path);
  EXPECT_EQ(out.keys, sel->key_frames);
  out.result = *r;
  return out;
}

// Odd frame i (the folder's i-th) was taken between teach frames i and i + 1. The navigator's I_P
// is the key image before it, or one or two behind where the switch rules have not confirmed the
// view's passing I_N yet.
void ExpectFollowed(const RealReplay& r, const char* what, int max_behind_frames) {
  ASSERT_GE(r.keys.size(), 9u);
  EXPECT_FALSE(r.result.summary.failed);
  EXPECT_EQ(r.result.summary.relocalizations, 0);
  const Follow f = FollowOf(r.result, r.keys, [](int64_t i) { return double(i) + 0.5; });
  EXPECT_FALSE(f.moved_back);
  EXPECT_GE(f.least, -1) << "I_P ahead of the view";
  EXPECT_LE(f.lost, 3);
  EXPECT_LE(f.worst, 4) << "fell behind the view by " << f.worst << " key images";
  EXPECT_LE(f.behind, max_behind_frames) << "frames 2 or more key images behind";
  EXPECT_TRUE(f.ended || f.last_prev >= int(r.keys.size()) - 5) << "did not follow the views to the route's end";
  // Without odometry the end is the view's to see: at the last key image's place, not on the
  // switch onto the last edge (the desk's lines + points map: its last edge is 200 frames long).
  if (f.ended) {
    EXPECT_GE(f.first_end, r.keys.back() - 4) << "ended before the last key image's place";
  }
  std::printf("[ result ] %s: %zu key images, %d switches, %lld of %zu localized, %d frames 2 or more key images "
              "behind (at most %d), end %s, processing %.1f ms median\n",
              what, r.keys.size(), r.result.summary.key_switches, static_cast<long long>(r.result.summary.localized_frames),
              r.result.frames.size(), f.behind, f.worst, r.result.summary.reached_end ? "seen" : "not seen",
              r.result.summary.processing_ms_median);
}

// The 640x480 handheld office sequence (../shared/data/real/office_realsense, 194 frames). The
// walk-through pans, tilts and blurs where the line families put key images on consecutive teach
// frames; without the view-ahead rule they stayed on one edge for 73-97 of the 97 frames, up to
// 37 key images behind.
class ReplayOffice : public ::testing::TestWithParam<KeyFamily> {};

TEST_P(ReplayOffice, OddFramesFollowTheKeyImagesOfTheEvenOnes) {
  const fs::path rgb = fs::path(VMAP_SHARED_DATA_DIR) / "real" / "office_realsense" / "rgb";
  if (!fs::exists(rgb)) GTEST_SKIP() << rgb << " is not here";
  // The sequence has no calibration; its README's guess for a RealSense D435 colour stream.
  Camera camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = camera.fy = 615;
  camera.cx = 320;
  camera.cy = 240;
  const RealReplay r = ReplayOddFrames(rgb, camera, GetParam(), TestDir());
  ASSERT_EQ(r.result.frames.size(), 97u);
  ExpectFollowed(r, (std::string("office, ") + KeyFamilyName(GetParam())).c_str(), 15);
}

INSTANTIATE_TEST_SUITE_P(Families, ReplayOffice,
                         ::testing::Values(KeyFamily::kLinesPoints, KeyFamily::kLines, KeyFamily::kMi), FamilyName);

// The 752x480 desk sequence (../shared/data/real/desk_checkerboard, 736 frames, handheld over a
// checkerboard, a barrel-distorted lens: k1 -0.297, k2 0.081), with its calibration. The line
// families only: MI, its key images 2 frames apart where the camera nears the board, falls behind
// and is lost there (see docs/navigation-journal.md, "Since 23 December 15:00").
class ReplayDesk : public ::testing::TestWithParam<KeyFamily> {};

TEST_P(ReplayDesk, OddFramesFollowTheKeyImagesOfTheEvenOnes) {
  const fs::path images = fs::path(VMAP_SHARED_DATA_DIR) / "real" / "desk_checkerboard" / "images";
  if (!fs::exists(images)) GTEST_SKIP() << images << " is not here";
  // Its K.txt and D.txt.
  Camera camera;
  camera.width = 752;
  camera.height = 480;
  camera.fx = 420.506712;
  camera.fy = 420.610940;
  camera.cx = 355.208298;
  camera.cy = 250.336787;
  camera.distortion = {-0.296609, 0.080818, 0, 0, 0};
  const RealReplay r = ReplayOddFrames(images, camera, GetParam(), TestDir());
  ASSERT_EQ(r.result.frames.size(), 368u);
  ExpectFollowed(r, (std::string("desk, ") + KeyFamilyName(GetParam())).c_str(), 20);
}

INSTANTIATE_TEST_SUITE_P(Families, ReplayDesk, ::testing::Values(KeyFamily::kLinesPoints, KeyFamily::kLines),
                         FamilyName);

TEST(ReplayInput, AnImageOfAnotherSizeIsRefusedByName) {
  const auto maps = Teach();
  ASSERT_FALSE(maps.maps.empty());
  const fs::path dir = TestDir();
  for (int i = 0; i < 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    fs::copy_file(maps.recording / "frames" / name, dir / name);
  }
  cv::Mat frame = cv::imread((dir / "000002.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(frame.empty());
  cv::Mat small;
  cv::resize(frame, small, cv::Size(320, 240));
  ASSERT_TRUE(cv::imwrite((dir / "000003.png").string(), small));
  ReplayOptions o;
  o.map_path = maps.Find(KeyFamily::kLinesPoints)->map;
  o.route = "teach";
  o.images_dir = dir;
  int progressed = 0;
  auto r = RunReplay(o, [&](const ReplayFrame&, int64_t total) {
    EXPECT_EQ(total, 4);
    ++progressed;
  });
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("000003.png"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("320x240"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("640x480"), std::string::npos) << r.status().message();
  EXPECT_EQ(progressed, 3);
}

TEST(ReplayInput, MissingEmptyOrDamagedInputIsAnError) {
  const auto maps = Teach();
  ASSERT_FALSE(maps.maps.empty());
  const fs::path dir = TestDir();
  ReplayOptions o;
  o.map_path = maps.Find(KeyFamily::kLines)->map;
  o.route = "teach";
  o.images_dir = dir / "absent";
  auto r = RunReplay(o);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("absent"), std::string::npos);

  fs::create_directories(dir / "empty");
  std::ofstream(dir / "empty" / "notes.txt") << "not an image\n";
  o.images_dir = dir / "empty";
  r = RunReplay(o);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("empty"), std::string::npos);

  fs::create_directories(dir / "damaged");
  fs::copy_file(maps.recording / "frames" / "000000.png", dir / "damaged" / "000000.png");
  auto bytes = ReadFileBytes(maps.recording / "frames" / "000001.png");
  ASSERT_TRUE(bytes.ok());
  std::ofstream(dir / "damaged" / "000001.png", std::ios::binary) << bytes->substr(0, bytes->size() / 2);
  o.images_dir = dir / "damaged";
  r = RunReplay(o);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("000001.png"), std::string::npos) << r.status().message();

  // An odometry file naming a frame the folder does not have.
  std::ofstream(dir / "odometry.csv") << "frame,timestamp,x,y,theta\n0,0,0,0,0\n7,0.9,0.1,0,0\n";
  o.odometry_file = dir / "odometry.csv";
  fs::create_directories(dir / "two");
  for (const char* name : {"000000.png", "000001.png"}) fs::copy_file(maps.recording / "frames" / name, dir / "two" / name);
  o.images_dir = dir / "two";
  r = RunReplay(o);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("odometry.csv:3"), std::string::npos) << r.status().message();

  o.odometry_file.clear();
  o.route = "no-such-route";
  EXPECT_EQ(RunReplay(o).status().code(), StatusCode::kNotFound);
  o.route.clear();
  EXPECT_EQ(RunReplay(o).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vmap
