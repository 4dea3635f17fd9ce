// `mapctl link --auto` on simulated teach runs of data/worlds/floor.yaml, scored against the
// simulator's ground truth (every junction found is one place facing one way; every shared stretch
// of two runs is joined at both its ends; no look-alike corridor, no 90-degree crossing), its
// determinism and dry run, and the map-editing rules of `mapctl link A B` / `unlink A B`.
#include "libmap/graph/link.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"
#include "libmap/mapping/select_keys.h"
#include "libmap/ops/import.h"
#include "libmap/sim/record.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// The six teach paths of the floor, each recorded with its own seed.
const std::pair<const char*, uint64_t> kPaths[] = {{"loop", 11},     {"diverge", 12},  {"merge", 13},
                                                   {"cross_we", 14}, {"cross_sn", 15}, {"twin", 16}};

// Truth: one place (same_place), a loop within one run, a truth stretch.
constexpr double kSamePlaceM = 0.5;
constexpr double kSamePlaceDeg = 20.0;
constexpr double kLoopSeparationM = 3.0;
constexpr int kStretchStep = 3;
constexpr double kMinStretchM = 1.0;
// A junction found is right when its two key images are this close by ground truth: a metre less
// a quarter, and facing the same way as link --auto means it (views turned less than 0.5 rad, 28.6
// degrees, apart: more than half of the camera's 63-degree field of view is shared). Where two runs
// merge in a turn, their key images of one place differ by up to that in heading.
constexpr double kJunctionM = 0.75;
constexpr double kJunctionDeg = 28.6;
// A stretch end is found when a junction's key images are within one key image or this close.
// 0.75 m, the precision radius above: in a turn key images are centimetres apart, and one key image
// is no distance; where the runs part the views of one place grow apart fast. The test prints, for
// every end, how many key images and metres the junction found is from it.
constexpr double kEndM = 0.75;

double HeadingDiff(double a, double b) { return std::abs(std::remainder(a - b, 2 * kPi)); }

// One teach run of the map with the ground truth at its key images.
struct Run {
  std::string name;
  SequenceId sequence;
  std::vector<KeyImageRecord> keys;  // by key index (keys[i].key_index == i)
  std::vector<Pose2> truth;          // world frame, at each key image's frame
  std::vector<double> along;         // true path length from frame 0 to each key image, metres
};

struct KeyRef {
  int run = -1;
  int index = -1;
};

// A same_place pair group along two runs (A <= B by name; one run: i < j).
struct TruthStretch {
  int run_a = -1, run_b = -1;
  std::vector<std::pair<int, int>> pairs;  // (i in A, j in B), by (i, j)
  int chains = 1;                          // chains of the rule merged into it (see AddTruthStretches)
};

struct Floor {
  bool ok = false;
  std::string error;
  fs::path pristine;  // the map after select-keys of every run, nothing linked
  std::vector<Run> runs;
  std::map<int64_t, KeyRef> by_key;  // KeyId value -> run, key index
  std::vector<TruthStretch> stretches;
  double setup_seconds = 0.0;

  int RunOf(const std::string& name) const {
    for (size_t r = 0; r < runs.size(); ++r) {
      if (runs[r].name == name) return int(r);
    }
    return -1;
  }
  const Pose2& TruthOf(KeyRef k) const { return runs[size_t(k.run)].truth[size_t(k.index)]; }
  double AlongOf(KeyRef k) const { return runs[size_t(k.run)].along[size_t(k.index)]; }
  KeyRef Ref(KeyId id) const {
    auto it = by_key.find(id.value);
    return it == by_key.end() ? KeyRef{} : it->second;
  }
  std::string Name(KeyRef k) const {
    if (k.run < 0) return "?";
    return runs[size_t(k.run)].name + ":" + std::to_string(k.index);
  }
  double Distance(KeyRef a, KeyRef b) const {
    return std::hypot(TruthOf(a).x - TruthOf(b).x, TruthOf(a).y - TruthOf(b).y);
  }
  double HeadingDeg(KeyRef a, KeyRef b) const { return HeadingDiff(TruthOf(a).theta, TruthOf(b).theta) / kDeg; }
  bool SamePlace(KeyRef a, KeyRef b) const {
    return Distance(a, b) <= kSamePlaceM && HeadingDeg(a, b) <= kSamePlaceDeg;
  }
};

// Names the scratch folders of this build's test binary: other builds of the project (other build
// folders) may run the same tests at the same time.
std::string BuildTag() {
  std::error_code ec;
  return Sha256Hex(fs::read_symlink("/proc/self/exe", ec).string()).substr(0, 10);
}

// What the recordings and the map depend on: the world and the libraries that record, import and
// select (their archives next to this binary's build folder; not the link code, so that a change
// of link.cc does not record again). Without them, this binary itself.
std::string BuildStamp(const fs::path& world_file) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::ostringstream s;
  auto world = ReadFileBytes(world_file);
  s << "world " << (world.ok() ? Sha256Hex(*world) : std::string("?")) << "\n";
  const fs::path libmap = exe.parent_path().parent_path();  // build/libmap (this is build/libmap/graph/...)
  int found = 0;
  for (const char* m : {"core", "io", "store", "robot", "sim", "ops", "camera", "features", "geometry", "matching",
                        "similarity", "mapping"}) {
    const fs::path lib = libmap / m / ("libvmap_" + std::string(m) + ".a");
    if (!fs::exists(lib, ec)) continue;
    ++found;
    s << lib.string() << " " << fs::file_size(lib, ec) << " " << fs::last_write_time(lib, ec).time_since_epoch().count()
      << "\n";
  }
  if (found < 6) {
    s << exe.string() << " " << fs::file_size(exe, ec) << " " << fs::last_write_time(exe, ec).time_since_epoch().count()
      << "\n";
  }
  return s.str();
}

std::string ReadText(const fs::path& p) {
  auto b = ReadFileBytes(p);
  return b.ok() ? *b : std::string();
}

// Copies a map file with its WAL (if any), replacing whatever `to` held.
Status CopyMap(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(to.string() + suffix, ec);
  fs::copy_file(from, to, ec);
  if (ec) return IoError("copy " + from.string() + " -> " + to.string() + ": " + ec.message());
  const fs::path wal = from.string() + "-wal";
  if (fs::exists(wal)) {
    fs::copy_file(wal, to.string() + "-wal", ec);
    if (ec) return IoError("copy " + wal.string() + ": " + ec.message());
  }
  return Status::Ok();
}

// groundtruth.csv: frame,timestamp,x,y,theta, one row per frame index.
StatusOr<std::vector<Pose2>> LoadTruth(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return NotFound(p.string());
  std::string line;
  std::getline(in, line);
  if (line.rfind("frame,timestamp,x,y,theta", 0) != 0) return InvalidArgument(p.string() + ": header " + line);
  std::vector<Pose2> out;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    long long frame = 0;
    double t = 0, x = 0, y = 0, th = 0;
    if (std::sscanf(line.c_str(), "%lld,%lf,%lf,%lf,%lf", &frame, &t, &x, &y, &th) != 5) {
      return InvalidArgument(p.string() + ": row " + line);
    }
    if (frame != (long long)out.size()) return InvalidArgument(p.string() + ": frame " + std::to_string(frame) + " out of order");
    out.push_back(Pose2{x, y, th});
  }
  return out;
}

// Records, imports and selects the key images of the six paths into one map (once per build: the
// folder is shared by the test processes of this binary, under a lock, since ctest runs each test
// in its own process).
Status BuildPristineMap(const fs::path& cache, const fs::path& world_file, const std::string& stamp) {
  std::error_code ec;
  fs::remove_all(cache, ec);
  fs::create_directories(cache);
  const fs::path map = cache / "build.db";
  for (const auto& [path, seed] : kPaths) {
    const auto t0 = std::chrono::steady_clock::now();
    sim::RecordSimOptions ro;
    ro.world_file = world_file;
    ro.path_name = path;
    ro.out_dir = cache / (std::string("rec_") + path);
    ro.seed = seed;
    ro.overwrite = true;
    auto rec = sim::RunRecordSim(ro);
    if (!rec.ok()) return rec.status().WithContext(std::string("record ") + path);
    ImportOptions io;
    io.map_path = map;
    io.name = path;
    io.images_dir = ro.out_dir / "frames";
    io.camera_file = ro.out_dir / "camera.yaml";
    io.odometry_file = ro.out_dir / "odometry.csv";
    auto imp = RunImport(io);
    if (!imp.ok()) return imp.status().WithContext(std::string("import ") + path);
    SelectKeysOptions so;
    so.map_path = map;
    so.sequence = path;
    so.family = KeyFamily::kLinesPoints;
    auto sel = RunSelectKeys(so);
    if (!sel.ok()) return sel.status().WithContext(std::string("select-keys ") + path);
    // The frames are in the map now; the ground truth is all the test needs of the recording.
    fs::remove_all(ro.out_dir / "frames", ec);
    std::printf("[floor] %-8s %5lld frames, %6.2f m driven, %3zu key images (%.0f s)\n", path,
                (long long)rec->frames, rec->distance, sel->key_frames.size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::fflush(stdout);
  }
  // Opening and closing the map checkpoints its WAL into the file.
  {
    auto s = MapStore::Open(map);
    if (!s.ok()) return s.status();
  }
  VMAP_RETURN_IF_ERROR(CopyMap(map, cache / "pristine.db"));
  fs::remove(map, ec);
  fs::remove(map.string() + "-wal", ec);
  fs::remove(map.string() + "-shm", ec);
  std::ofstream(cache / "stamp") << stamp;
  return Status::Ok();
}

// Same-place pairs of two runs grouped into stretches along run A: sorted by i, a pair continues an
// open stretch when its i is at most 3 above the stretch's last i and its j at most 3 above (or
// equal to) the stretch's last j (of several such stretches, the one whose last j is nearest);
// otherwise it starts a stretch. In a turn a run's key images are centimetres apart, and one key
// image is the same place as several of the other run's: the rule then grows parallel chains
// beside each other (one stretch's last j runs ahead of the next i's first matches). Chains that
// run alongside (a pair of each within 3 in both i and j) are one stretch. A stretch counts when
// it spans >= 1 m of true path along run A.
void AddTruthStretches(Floor& f, int ra, int rb) {
  const Run& a = f.runs[size_t(ra)];
  const Run& b = f.runs[size_t(rb)];
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < int(a.keys.size()); ++i) {
    for (int j = (ra == rb ? i + 1 : 0); j < int(b.keys.size()); ++j) {
      if (ra == rb && std::abs(a.along[size_t(j)] - a.along[size_t(i)]) < kLoopSeparationM) continue;
      if (f.SamePlace({ra, i}, {rb, j})) pairs.push_back({i, j});
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<TruthStretch> open;
  for (const auto& [i, j] : pairs) {
    TruthStretch* best = nullptr;
    for (auto& s : open) {
      const auto [li, lj] = s.pairs.back();
      if (i - li < 0 || i - li > kStretchStep || j - lj < 0 || j - lj > kStretchStep) continue;
      if (!best || j - lj < j - best->pairs.back().second) best = &s;
    }
    if (best) {
      best->pairs.push_back({i, j});
    } else {
      open.push_back({ra, rb, {{i, j}}, 1});
    }
  }
  auto alongside = [](const TruthStretch& s, const TruthStretch& t) {
    for (const auto& p : s.pairs) {
      for (const auto& q : t.pairs) {
        if (std::abs(p.first - q.first) <= kStretchStep && std::abs(p.second - q.second) <= kStretchStep) return true;
      }
    }
    return false;
  };
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t x = 0; x < open.size() && !merged; ++x) {
      for (size_t y = x + 1; y < open.size() && !merged; ++y) {
        if (!alongside(open[x], open[y])) continue;
        open[x].pairs.insert(open[x].pairs.end(), open[y].pairs.begin(), open[y].pairs.end());
        std::sort(open[x].pairs.begin(), open[x].pairs.end());
        open[x].chains += open[y].chains;
        open.erase(open.begin() + long(y));
        merged = true;
      }
    }
  }
  for (auto& s : open) {
    const double span = a.along[size_t(s.pairs.back().first)] - a.along[size_t(s.pairs.front().first)];
    if (span >= kMinStretchM) f.stretches.push_back(std::move(s));
  }
}

std::string StretchText(const Floor& f, const TruthStretch& s) {
  char buf[256];
  const auto [i0, j0] = s.pairs.front();
  const auto [i1, j1] = s.pairs.back();
  std::snprintf(buf, sizeof buf, "%s x %s: (%s, %s) .. (%s, %s), %zu pairs (%d chains), %.2f m along %s",
                f.runs[size_t(s.run_a)].name.c_str(), f.runs[size_t(s.run_b)].name.c_str(), f.Name({s.run_a, i0}).c_str(),
                f.Name({s.run_b, j0}).c_str(), f.Name({s.run_a, i1}).c_str(), f.Name({s.run_b, j1}).c_str(),
                s.pairs.size(), s.chains,
                f.runs[size_t(s.run_a)].along[size_t(i1)] - f.runs[size_t(s.run_a)].along[size_t(i0)],
                f.runs[size_t(s.run_a)].name.c_str());
  return buf;
}

Floor MakeFloor() {
  const auto t0 = std::chrono::steady_clock::now();
  Floor f;
  const fs::path world_file = fs::path(VMAP_SOURCE_DIR) / "data" / "worlds" / "floor.yaml";
  const std::string stamp = BuildStamp(world_file);
  const fs::path cache = fs::path(::testing::TempDir()) / ("vmap_link_floor_" + BuildTag());
  {
    fs::create_directories(cache.parent_path());
    const int lock = ::open((cache.string() + ".lock").c_str(), O_CREAT | O_RDWR, 0644);
    ::flock(lock, LOCK_EX);
    Status st = Status::Ok();
    if (ReadText(cache / "stamp") != stamp || !fs::exists(cache / "pristine.db")) {
      std::printf("[floor] recording the six teach runs of %s into %s\n", world_file.c_str(), cache.c_str());
      std::fflush(stdout);
      st = BuildPristineMap(cache, world_file, stamp);
    } else {
      std::printf("[floor] the recordings of this binary are in %s\n", cache.c_str());
    }
    ::flock(lock, LOCK_UN);
    ::close(lock);
    if (!st.ok()) {
      f.error = st.ToString();
      return f;
    }
  }
  f.pristine = cache / "pristine.db";

  // Key images and their ground truth.
  {
    OpenOptions ro;
    ro.read_only = true;
    auto store = MapStore::Open(f.pristine, ro);
    if (!store.ok()) {
      f.error = store.status().ToString();
      return f;
    }
    for (const auto& [path, seed] : kPaths) {
      auto q = (*store)->FindSequence(path);
      if (!q.ok() || !*q) {
        f.error = std::string("no sequence ") + path;
        return f;
      }
      Run run;
      run.name = path;
      run.sequence = (**q).id;
      auto keys = (*store)->ListKeyImages(run.sequence);
      if (!keys.ok()) {
        f.error = keys.status().ToString();
        return f;
      }
      run.keys = *keys;
      std::sort(run.keys.begin(), run.keys.end(), [](const auto& x, const auto& y) { return x.key_index < y.key_index; });
      auto truth = LoadTruth(cache / (std::string("rec_") + path) / "groundtruth.csv");
      if (!truth.ok()) {
        f.error = truth.status().ToString();
        return f;
      }
      std::vector<double> cum(truth->size(), 0.0);
      for (size_t k = 1; k < truth->size(); ++k) {
        cum[k] = cum[k - 1] + std::hypot((*truth)[k].x - (*truth)[k - 1].x, (*truth)[k].y - (*truth)[k - 1].y);
      }
      for (size_t i = 0; i < run.keys.size(); ++i) {
        const auto& k = run.keys[i];
        if (k.key_index != int64_t(i) || k.frame_index < 0 || size_t(k.frame_index) >= truth->size()) {
          f.error = run.name + ": key image " + std::to_string(k.key_index) + " (frame " + std::to_string(k.frame_index) +
                    ") does not fit the ground truth";
          return f;
        }
        run.truth.push_back((*truth)[size_t(k.frame_index)]);
        run.along.push_back(cum[size_t(k.frame_index)]);
        f.by_key[k.id.value] = KeyRef{int(f.runs.size()), int(i)};
      }
      f.runs.push_back(std::move(run));
    }
  }
  // Truth stretches, for every pair of runs A <= B by name.
  std::vector<int> order(f.runs.size());
  for (size_t r = 0; r < order.size(); ++r) order[r] = int(r);
  std::sort(order.begin(), order.end(), [&](int x, int y) { return f.runs[size_t(x)].name < f.runs[size_t(y)].name; });
  for (size_t x = 0; x < order.size(); ++x) {
    for (size_t y = x; y < order.size(); ++y) AddTruthStretches(f, order[x], order[y]);
  }
  std::printf("[floor] key images:");
  for (const auto& r : f.runs) std::printf(" %s %zu", r.name.c_str(), r.keys.size());
  std::printf("\n[floor] %zu truth stretches (same place: <= %.2f m, <= %.0f deg; >= %.1f m along A):\n",
              f.stretches.size(), kSamePlaceM, kSamePlaceDeg, kMinStretchM);
  for (const auto& s : f.stretches) std::printf("[floor]   %s\n", StretchText(f, s).c_str());
  std::fflush(stdout);
  f.setup_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[floor] set-up %.0f s\n", f.setup_seconds);
  std::fflush(stdout);
  f.ok = true;
  return f;
}

const Floor& GetFloor() {
  static const Floor floor = MakeFloor();
  return floor;
}

using EdgeSet = std::set<std::pair<int64_t, int64_t>>;

EdgeSet JunctionSet(const std::vector<FoundLink>& links) {
  EdgeSet s;
  for (const auto& l : links) s.insert({l.from.value, l.to.value});
  return s;
}

EdgeSet StoredEdges(const std::vector<LinkRecord>& links, const std::string& kind) {
  EdgeSet s;
  for (const auto& l : links) {
    if (l.edge.kind == kind) s.insert({l.edge.from.value, l.edge.to.value});
  }
  return s;
}

// Every edge as plain values, to compare a map before and after.
std::vector<std::tuple<int64_t, int64_t, int64_t, std::string, double, std::string, std::string>> Snapshot(
    const std::vector<LinkRecord>& links) {
  std::vector<std::tuple<int64_t, int64_t, int64_t, std::string, double, std::string, std::string>> out;
  for (const auto& l : links) {
    out.emplace_back(l.edge.id.value, l.edge.from.value, l.edge.to.value, l.edge.kind, l.edge.cost,
                     l.evidence ? l.evidence->method : "", l.evidence ? l.evidence->role : "");
  }
  return out;
}

std::string PrintResult(const LinkResult& r, bool dry_run, int threads) {
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "[link] %s%lld key images, %lld shortlisted, %lld verified, %lld accepted, %lld stretches, "
                "%zu junctions, removed %lld, skipped %lld rejected %lld manual, %.1f s (threads %d)\n",
                dry_run ? "dry run: " : "", (long long)r.key_images, (long long)r.pairs_shortlisted,
                (long long)r.pairs_verified, (long long)r.pairs_accepted, (long long)r.stretches, r.junctions.size(),
                (long long)r.removed, (long long)r.skipped_rejected, (long long)r.skipped_manual, r.seconds, threads);
  return buf;
}

// The first `link --auto` of the pristine map (a minute of the binary's budget: shared by the
// tests that only read its result or need a map an earlier run wrote): its result and the map
// it wrote (kept read-only here; tests copy it).
struct Linked {
  bool ok = false;
  std::string error;
  fs::path dir, map;
  LinkResult result;
  ~Linked() {
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
};

void MakeLinked(Linked& l) {
  const Floor& f = GetFloor();
  if (!f.ok) {
    l.error = f.error;
    return;
  }
  l.dir = fs::path(::testing::TempDir()) / ("vmap_link_" + BuildTag() + "_linked_" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(l.dir, ec);
  fs::create_directories(l.dir);
  l.map = l.dir / "map.db";
  if (Status st = CopyMap(f.pristine, l.map); !st.ok()) {
    l.error = st.ToString();
    return;
  }
  LinkOptions o;
  o.map_path = l.map;
  auto r = RunLinkAuto(o);
  if (!r.ok()) {
    l.error = "link --auto of the pristine map: " + r.status().ToString();
    return;
  }
  l.result = *r;
  std::printf("%s", PrintResult(l.result, false, o.threads).c_str());
  std::fflush(stdout);
  l.ok = true;
}

const Linked& GetLinked() {
  static Linked linked;  // its folder goes at exit
  static std::once_flag once;
  std::call_once(once, [] { MakeLinked(linked); });
  return linked;
}

class LinkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const Floor& f = GetFloor();
    ASSERT_TRUE(f.ok) << f.error;
    dir_ = fs::path(::testing::TempDir()) /
           ("vmap_link_" + BuildTag() + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    map_ = dir_ / "map.db";
  }
  void TearDown() override {
    // A failed test keeps its map for a look.
    if (!HasFailure()) {
      std::error_code ec;
      fs::remove_all(dir_, ec);
    }
  }
  const Floor& floor() const { return GetFloor(); }
  // This test's map: a copy of the pristine map (nothing linked), or of the map the first
  // link --auto wrote.
  void CopyPristine() { ASSERT_TRUE(CopyMap(floor().pristine, map_).ok()); }
  void CopyLinked() {
    const Linked& l = GetLinked();
    ASSERT_TRUE(l.ok) << l.error;
    ASSERT_TRUE(CopyMap(l.map, map_).ok());
  }

  std::unique_ptr<MapStore> Open() {
    auto s = MapStore::Open(map_);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(s).value() : nullptr;
  }
  std::vector<LinkRecord> Links() {
    auto s = Open();
    if (!s) return {};
    auto l = s->ListLinks();
    EXPECT_TRUE(l.ok()) << l.status().ToString();
    return l.ok() ? *l : std::vector<LinkRecord>{};
  }
  int64_t Revision() {
    auto s = Open();
    if (!s) return -1;
    auto r = s->GraphRevision();
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? *r : -1;
  }
  LinkResult Auto(bool dry_run = false, int threads = 2) {
    LinkOptions o;
    o.map_path = map_;
    o.dry_run = dry_run;
    o.threads = threads;
    auto r = RunLinkAuto(o);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (!r.ok()) return {};
    std::printf("%s", PrintResult(*r, dry_run, threads).c_str());
    std::fflush(stdout);
    return *r;
  }
  ManualLinkOptions Manual(const std::string& from, const std::string& to) const {
    ManualLinkOptions o;
    o.map_path = map_;
    o.from = from;
    o.to = to;
    return o;
  }

  fs::path dir_, map_;
};

// Every junction found is one place facing one way; never the look-alike twin, never the
// 90-degree crossing.
TEST_F(LinkTest, NoFalseJunction) {
  const Floor& f = floor();
  const Linked& linked = GetLinked();
  ASSERT_TRUE(linked.ok) << linked.error;
  const LinkResult& r = linked.result;
  EXPECT_FALSE(r.junctions.empty());
  const int twin = f.RunOf("twin"), we = f.RunOf("cross_we"), sn = f.RunOf("cross_sn");
  std::printf("[link] %zu junctions (true distance, heading difference):\n", r.junctions.size());
  for (const auto& j : r.junctions) {
    const KeyRef a = f.Ref(j.from), b = f.Ref(j.to);
    ASSERT_GE(a.run, 0) << j.from_name << " is not a key image of the floor";
    ASSERT_GE(b.run, 0) << j.to_name << " is not a key image of the floor";
    const double d = f.Distance(a, b), th = f.HeadingDeg(a, b);
    const bool loop_ok = a.run != b.run || std::abs(f.AlongOf(a) - f.AlongOf(b)) >= kLoopSeparationM;
    std::printf("[link]   %-12s -> %-12s %-7s %-10s inliers %4lld/%4lld  pairs %2lld  %.2f m  %5.1f deg%s\n",
                j.from_name.c_str(), j.to_name.c_str(), j.evidence.role.c_str(), j.evidence.verification.c_str(),
                (long long)j.evidence.inliers, (long long)j.evidence.matches, (long long)j.evidence.consistent_pairs, d,
                th, (d <= kJunctionM && th <= kJunctionDeg && loop_ok) ? "" : "  <-- FALSE");
    EXPECT_EQ(j.from_name, f.Name(a));
    EXPECT_EQ(j.to_name, f.Name(b));
    EXPECT_LE(d, kJunctionM) << j.from_name << " -> " << j.to_name << " are not one place";
    EXPECT_LE(th, kJunctionDeg) << j.from_name << " -> " << j.to_name << " do not face the same way";
    EXPECT_TRUE(loop_ok) << j.from_name << " -> " << j.to_name << ": neighbours of one run, not a loop";
    EXPECT_TRUE(a.run != twin && b.run != twin) << j.from_name << " -> " << j.to_name << " joins the look-alike twin";
    EXPECT_FALSE((a.run == we && b.run == sn) || (a.run == sn && b.run == we))
        << j.from_name << " -> " << j.to_name << " joins the 90-degree crossing";
  }
  std::fflush(stdout);
}

// Every truth stretch is joined at both its ends (merge and diverge points).
TEST_F(LinkTest, FindsEveryTrueJunction) {
  const Floor& f = floor();
  const Linked& linked = GetLinked();
  ASSERT_TRUE(linked.ok) << linked.error;
  const LinkResult& r = linked.result;
  ASSERT_FALSE(f.stretches.empty()) << "the floor's truth has no shared stretch";
  // The end of a junction on run `run` is near key image `k` of that run.
  auto near = [&](KeyRef end, int run, int k) {
    return end.run == run && (std::abs(end.index - k) <= 1 || f.Distance(end, {run, k}) <= kEndM);
  };
  int misses = 0;
  for (const auto& s : f.stretches) {
    for (const auto& [which, ij] : {std::pair{"first", s.pairs.front()}, {"last", s.pairs.back()}}) {
      const KeyRef ta{s.run_a, ij.first}, tb{s.run_b, ij.second};
      bool found = false;
      const FoundLink* nearest = nullptr;
      double nearest_d = 1e9;
      for (const auto& j : r.junctions) {
        const KeyRef x = f.Ref(j.from), y = f.Ref(j.to);
        if ((near(x, s.run_a, ta.index) && near(y, s.run_b, tb.index)) ||
            (near(y, s.run_a, ta.index) && near(x, s.run_b, tb.index))) {
          found = true;
          const bool straight = near(x, s.run_a, ta.index) && near(y, s.run_b, tb.index);
          const KeyRef xa = straight ? x : y, yb = straight ? y : x;
          std::printf("[link] %s end (%s, %s): %s -> %s, %+d key images / %.2f m and %+d / %.2f m from it\n", which,
                      f.Name(ta).c_str(), f.Name(tb).c_str(), j.from_name.c_str(), j.to_name.c_str(),
                      xa.index - ta.index, f.Distance(xa, ta), yb.index - tb.index, f.Distance(yb, tb));
          break;
        }
        // The nearest junction between the two runs, for the message.
        if (x.run < 0 || y.run < 0) continue;
        double d = 1e9;
        if (x.run == s.run_a && y.run == s.run_b) d = std::min(d, f.Distance(x, ta) + f.Distance(y, tb));
        if (y.run == s.run_a && x.run == s.run_b) d = std::min(d, f.Distance(y, ta) + f.Distance(x, tb));
        if (d < nearest_d) nearest_d = d, nearest = &j;
      }
      if (found) continue;
      ++misses;
      std::string near_text = "none between these runs";
      if (nearest) {
        const KeyRef x = f.Ref(nearest->from), y = f.Ref(nearest->to);
        const bool straight = x.run == s.run_a && y.run == s.run_b;
        const KeyRef xa = straight ? x : y, yb = straight ? y : x;
        char buf[320];
        std::snprintf(buf, sizeof buf,
                      "%s -> %s (%s): %s is %+d key images / %.2f m from %s, %s is %+d key images / %.2f m from %s",
                      nearest->from_name.c_str(), nearest->to_name.c_str(), nearest->evidence.role.c_str(),
                      f.Name(xa).c_str(), xa.index - ta.index, f.Distance(xa, ta), f.Name(ta).c_str(),
                      f.Name(yb).c_str(), yb.index - tb.index, f.Distance(yb, tb), f.Name(tb).c_str());
        near_text = buf;
      }
      ADD_FAILURE() << "MISSED the " << which << " pair (" << f.Name(ta) << ", " << f.Name(tb) << ") of stretch "
                    << StretchText(f, s) << "; nearest junction found: " << near_text;
      std::printf("[link] MISS %s end (%s, %s) of %s; nearest: %s\n", which, f.Name(ta).c_str(), f.Name(tb).c_str(),
                  StretchText(f, s).c_str(), near_text.c_str());
    }
  }
  std::printf("[link] %zu truth stretches, %d of %zu ends missed\n", f.stretches.size(), misses,
              2 * f.stretches.size());
  std::fflush(stdout);
}

// A second run on the map the first wrote finds the same junctions and replaces the first's; so
// does a run on one thread.
TEST_F(LinkTest, Deterministic) {
  const Linked& linked = GetLinked();
  ASSERT_TRUE(linked.ok) << linked.error;
  const LinkResult& first = linked.result;
  ASSERT_FALSE(first.junctions.empty());
  const EdgeSet set1 = JunctionSet(first.junctions);
  EXPECT_EQ(set1.size(), first.junctions.size()) << "a (from, to) junction listed twice";
  CopyLinked();
  EXPECT_EQ(StoredEdges(Links(), "junction"), set1) << "the first run stored other junctions than it reported";

  const LinkResult second = Auto();
  EXPECT_EQ(JunctionSet(second.junctions), set1) << "a second run on the same map found other junctions";
  EXPECT_EQ(second.removed, int64_t(first.junctions.size()));
  EXPECT_EQ(StoredEdges(Links(), "junction"), set1);

  const LinkResult one_thread = Auto(false, 1);
  EXPECT_EQ(JunctionSet(one_thread.junctions), set1) << "the junctions depend on the thread count";
  EXPECT_EQ(one_thread.removed, int64_t(second.junctions.size()));
  EXPECT_EQ(StoredEdges(Links(), "junction"), set1);
}

// A dry run changes no edge and not the graph revision, and reports what a real run writes.
TEST_F(LinkTest, DryRunWritesNothing) {
  CopyPristine();
  const auto before = Snapshot(Links());
  const int64_t revision = Revision();
  const LinkResult dry = Auto(true);
  EXPECT_EQ(Snapshot(Links()), before) << "a dry run changed the map's edges";
  EXPECT_EQ(Revision(), revision) << "a dry run changed the graph revision";
  EXPECT_EQ(dry.removed, 0);
  EXPECT_FALSE(dry.junctions.empty());

  // The real run of the same map (the shared first run of the pristine map).
  const Linked& linked = GetLinked();
  ASSERT_TRUE(linked.ok) << linked.error;
  EXPECT_EQ(JunctionSet(dry.junctions), JunctionSet(linked.result.junctions));
  auto real = MapStore::Open(linked.map, OpenOptions{false, true});
  ASSERT_TRUE(real.ok()) << real.status().ToString();
  auto real_links = (*real)->ListLinks();
  ASSERT_TRUE(real_links.ok()) << real_links.status().ToString();
  EXPECT_EQ(StoredEdges(*real_links, "junction"), JunctionSet(dry.junctions))
      << "the dry run reported other junctions than the real run wrote";
  auto real_revision = (*real)->GraphRevision();
  ASSERT_TRUE(real_revision.ok());
  EXPECT_GT(*real_revision, revision) << "the real run did not move the graph revision";
}

// link A B adds a manual edge that link --auto keeps; unlink removes an automatic junction for
// good; refused edits change nothing.
TEST_F(LinkTest, ManualLinkAndUnlink) {
  const Floor& f = floor();
  const Linked& linked = GetLinked();
  ASSERT_TRUE(linked.ok) << linked.error;
  ASSERT_FALSE(linked.result.junctions.empty());
  CopyLinked();  // the map link --auto wrote: its junctions are "the found list"
  const KeyId twin3 = f.runs[size_t(f.RunOf("twin"))].keys.at(3).id;
  const KeyId loop5 = f.runs[size_t(f.RunOf("loop"))].keys.at(5).id;

  // A manual edge twin:3 -> loop:5 (the user decides, even where nothing verifies).
  auto m = RunLinkManual(Manual("twin:3", "loop:5"));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->links.size(), 1u);
  EXPECT_EQ(m->links[0].from, twin3);
  EXPECT_EQ(m->links[0].to, loop5);
  EXPECT_EQ(m->links[0].from_name, "twin:3");
  EXPECT_EQ(m->links[0].to_name, "loop:5");
  auto has_manual = [&](const std::vector<LinkRecord>& links) {
    for (const auto& l : links) {
      if (l.edge.kind == "manual" && l.edge.from == twin3 && l.edge.to == loop5) {
        EXPECT_TRUE(l.evidence.has_value());
        if (l.evidence) {
          EXPECT_EQ(l.evidence->method, "manual");
          EXPECT_EQ(l.evidence->role, "manual");
        }
        return true;
      }
    }
    return false;
  };
  EXPECT_TRUE(has_manual(Links())) << "no manual edge twin:3 -> loop:5 stored";

  // Unlink one automatic junction: gone, and recorded as rejected.
  const FoundLink victim = linked.result.junctions.front();
  auto u = RunUnlink(Manual(victim.from_name, victim.to_name));
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->links.size(), 1u);
  EXPECT_EQ(u->rejected, 1);
  EXPECT_EQ(StoredEdges(Links(), "junction").count({victim.from.value, victim.to.value}), 0u);
  {
    auto s = Open();
    ASSERT_TRUE(s);
    auto rejected = s->ListRejectedLinks();
    ASSERT_TRUE(rejected.ok()) << rejected.status().ToString();
    EXPECT_NE(std::find(rejected->begin(), rejected->end(), std::pair{victim.from, victim.to}), rejected->end())
        << victim.from_name << " -> " << victim.to_name << " not recorded as rejected";
  }

  // link --auto keeps the manual edge and never joins the unlinked pair again.
  const LinkResult again = Auto();
  EXPECT_TRUE(has_manual(Links())) << "link --auto removed the manual edge";
  EXPECT_GE(again.skipped_rejected, 1);
  EXPECT_EQ(JunctionSet(again.junctions).count({victim.from.value, victim.to.value}), 0u);
  EXPECT_EQ(StoredEdges(Links(), "junction").count({victim.from.value, victim.to.value}), 0u)
      << "link --auto joined an unlinked pair again";
  EXPECT_EQ(again.junctions.size() + 1, linked.result.junctions.size())
      << "other junctions than the unlinked one changed";

  // Refusals leave the map as it is.
  const auto before = Snapshot(Links());
  const int64_t revision = Revision();
  auto self = RunLinkManual(Manual("loop:5", "loop:5"));
  EXPECT_EQ(self.status().code(), StatusCode::kInvalidArgument) << self.status().ToString();
  auto unknown = RunLinkManual(Manual("nowhere:0", "loop:5"));
  EXPECT_EQ(unknown.status().code(), StatusCode::kNotFound) << unknown.status().ToString();
  auto unknown_to = RunLinkManual(Manual("loop:5", "nowhere:0"));
  EXPECT_EQ(unknown_to.status().code(), StatusCode::kNotFound) << unknown_to.status().ToString();
  auto twice = RunLinkManual(Manual("twin:3", "loop:5"));
  EXPECT_EQ(twice.status().code(), StatusCode::kInvalidArgument) << twice.status().ToString();
  EXPECT_EQ(Snapshot(Links()), before) << "a refused link changed the map";
  EXPECT_EQ(Revision(), revision) << "a refused link changed the graph revision";
}

// A cancelled run writes nothing: the junctions an earlier run wrote stay.
TEST_F(LinkTest, CancelLeavesMapUnchanged) {
  CopyLinked();
  const auto links = Links();
  ASSERT_FALSE(StoredEdges(links, "junction").empty());
  const auto before = Snapshot(links);
  const int64_t revision = Revision();
  LinkOptions o;
  o.map_path = map_;
  std::atomic<bool> cancel{true};
  auto r = RunLinkAuto(o, {}, &cancel);
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled) << (r.ok() ? "finished" : r.status().ToString());
  EXPECT_EQ(Snapshot(Links()), before) << "a cancelled run changed the map's edges";
  EXPECT_EQ(Revision(), revision);
}

}  // namespace
}  // namespace vmap
