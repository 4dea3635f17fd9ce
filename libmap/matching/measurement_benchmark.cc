// Speed of the measurement layer on 640x480 frames, real (../shared/data/real/office_realsense) or
// rendered by the simulator (VMAP_BENCH_FRAMES=rendered),
// one core (cv::setNumThreads(1)). Run: vmap_measurement_benchmark [--benchmark_filter=...].
// BM_FrameMeasurement is the per-frame cost of navigation with lines + points: one new frame
// against two key images whose lines, key-key line matches and corners are precomputed (they are
// stored with the map).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <filesystem>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "libmap/core/types.h"
#include "libmap/features/lines.h"
#include "libmap/features/points.h"
#include "libmap/geometry/essential.h"
#include "libmap/geometry/trifocal.h"
#include "libmap/similarity/mutual_information.h"
#include "libmap/sim/record.h"

namespace vmap {
namespace {

cv::Mat Frame(int n) {
  char name[32];
  std::snprintf(name, sizeof(name), "rgb%05d.png", n);
  return cv::imread((std::filesystem::path(VMAP_SHARED_DATA_DIR) / "real" / "office_realsense" / "rgb" / name).string(),
                    cv::IMREAD_GRAYSCALE);
}

// Rendered frames: a 2 s teach run of the simulator's `room` (15 frames/s), frame n of it.
cv::Mat RenderedFrame(int n) {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() / "vmap_measurement_bench_room";
    std::filesystem::remove_all(d);
    sim::RecordSimOptions o;
    o.world_file = std::filesystem::path(VMAP_SOURCE_DIR) / "data" / "worlds" / "room.yaml";
    o.out_dir = d;
    o.max_seconds = 2.0;
    (void)sim::RunRecordSim(o);
    return d;
  }();
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", n);
  return cv::imread((dir / "frames" / name).string(), cv::IMREAD_GRAYSCALE);
}

// VMAP_BENCH_FRAMES=rendered measures on simulator frames; the default is the real office
// sequence (and rendered frames when ../shared is absent).
bool UseRendered() {
  const char* v = std::getenv("VMAP_BENCH_FRAMES");
  if (v && std::string(v) == "rendered") return true;
  if (v && std::string(v) == "real") return false;
  return Frame(60).empty();
}

Camera GuessCamera() {  // the README's RealSense guess; only the 5-point threshold depends on it
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 615;
  c.cx = 320;
  c.cy = 240;
  return c;
}

struct Fixture {
  // Key images two frames either side of the current one (about 4 cm apart when rendered).
  bool rendered = UseRendered();
  cv::Mat k1 = rendered ? RenderedFrame(0) : Frame(60);
  cv::Mat k2 = rendered ? RenderedFrame(6) : Frame(64);
  cv::Mat cur = rendered ? RenderedFrame(3) : Frame(62);
  bool ok() const { return !k1.empty() && !k2.empty() && !cur.empty(); }
};

const Fixture& Data() {
  static const Fixture* f = new Fixture();  // immutable after construction
  return *f;
}

std::vector<LineTriplet> Segments(const std::vector<LineTripletMatch>& t, const DetectedLines& a,
                                  const DetectedLines& b, const DetectedLines& c) {
  std::vector<LineTriplet> out;
  for (const auto& m : t) out.push_back({{a.segments[m.i0], b.segments[m.i1], c.segments[m.i2]}});
  return out;
}

#define REQUIRE_DATA(state)                                        \
  if (!Data().ok()) {                                              \
    state.SkipWithError("no frames (office_realsense or rendered)"); \
    return;                                                        \
  }

void BM_DetectDescribeLines(benchmark::State& state) {
  REQUIRE_DATA(state);
  LineDetector det;
  int n = 0;
  for (auto _ : state) {
    auto l = det.Detect(Data().cur);
    n = l->size();
    benchmark::DoNotOptimize(l);
  }
  state.counters["lines"] = n;
}
BENCHMARK(BM_DetectDescribeLines)->Unit(benchmark::kMillisecond);

void BM_MatchLinesTwoViews(benchmark::State& state) {
  REQUIRE_DATA(state);
  LineDetector det;
  const DetectedLines a = *det.Detect(Data().k1), b = *det.Detect(Data().cur);
  size_t n = 0;
  for (auto _ : state) {
    auto m = MatchLines(a, b);
    n = m.size();
    benchmark::DoNotOptimize(m);
  }
  state.counters["matched"] = static_cast<double>(n);
}
BENCHMARK(BM_MatchLinesTwoViews)->Unit(benchmark::kMillisecond);

void BM_ThreeViewTrifocalRansac(benchmark::State& state) {
  REQUIRE_DATA(state);
  LineDetector det;
  const DetectedLines a = *det.Detect(Data().k1), b = *det.Detect(Data().k2), c = *det.Detect(Data().cur);
  const auto m01 = MatchLines(a, b);
  size_t triplets = 0, inliers = 0;
  for (auto _ : state) {
    const auto t = MatchThreeViews(a, b, c, {}, &m01);
    auto r = EstimateTrifocalRansac(Segments(t, a, b, c));
    triplets = t.size();
    inliers = r.ok() ? r->inliers.size() : 0;
  }
  state.counters["three_view"] = static_cast<double>(triplets);
  state.counters["inliers"] = static_cast<double>(inliers);
}
BENCHMARK(BM_ThreeViewTrifocalRansac)->Unit(benchmark::kMillisecond);

void BM_FastKlt500(benchmark::State& state) {
  REQUIRE_DATA(state);
  TrackOptions o;
  o.scale_contrast_model = state.range(0) != 0;
  size_t n = 0;
  for (auto _ : state) {
    const auto corners = DetectCorners(Data().k1);
    auto t = TrackCorners(Data().k1, Data().cur, corners, o);
    n = t.size();
  }
  state.counters["tracked"] = static_cast<double>(n);
}
BENCHMARK(BM_FastKlt500)->Arg(1)->Arg(0)->ArgName("scale_contrast")->Unit(benchmark::kMillisecond);

void BM_PrepareTracking(benchmark::State& state) {
  REQUIRE_DATA(state);
  for (auto _ : state) benchmark::DoNotOptimize(PrepareTracking(Data().cur));
}
BENCHMARK(BM_PrepareTracking)->Unit(benchmark::kMillisecond);

void BM_KltPrepared500(benchmark::State& state) {
  REQUIRE_DATA(state);
  TrackOptions o;
  o.scale_contrast_model = state.range(0) != 0;
  const auto corners = DetectCorners(Data().k1);
  const TrackingImage key = PrepareTracking(Data().k1), cur = PrepareTracking(Data().cur);
  size_t n = 0;
  for (auto _ : state) n = TrackCorners(key, cur, corners, o).size();
  state.counters["tracked"] = static_cast<double>(n);
}
BENCHMARK(BM_KltPrepared500)->Arg(1)->Arg(0)->ArgName("scale_contrast")->Unit(benchmark::kMillisecond);

void BM_FivePointRansac(benchmark::State& state) {
  REQUIRE_DATA(state);
  const auto corners = DetectCorners(Data().k1);
  std::vector<cv::Point2f> a, b;
  for (const auto& t : TrackCorners(Data().k1, Data().cur, corners)) {
    a.push_back(corners[t.index]);
    b.push_back(t.position);
  }
  int inliers = 0;
  for (auto _ : state) {
    auto e = EstimateEssentialRansac(a, b, GuessCamera());
    inliers = e.ok() ? e->num_inliers : 0;
  }
  state.counters["points"] = static_cast<double>(a.size());
  state.counters["inliers"] = inliers;
}
BENCHMARK(BM_FivePointRansac)->Unit(benchmark::kMillisecond);

void BM_MiRegistration(benchmark::State& state) {
  REQUIRE_DATA(state);
  MiRegistrationOptions o;
  o.levels = static_cast<int>(state.range(0));
  double mi = 0;
  for (auto _ : state) {
    auto r = RegisterMi(Data().cur, Data().k1, o);
    mi = r->mi;
  }
  state.counters["mi"] = mi;
}
BENCHMARK(BM_MiRegistration)->Arg(3)->ArgName("levels")->Unit(benchmark::kMillisecond);

void BM_MiRotationDerivatives(benchmark::State& state) {
  REQUIRE_DATA(state);
  for (auto _ : state) benchmark::DoNotOptimize(MiRotationDerivatives(Data().cur, Data().k1, GuessCamera()));
}
BENCHMARK(BM_MiRotationDerivatives)->Unit(benchmark::kMillisecond);

// The whole lines + points measurement of one new frame against two key images (I_N, I_NN).
void BM_FrameMeasurement(benchmark::State& state) {
  REQUIRE_DATA(state);
  LineDetector det;
  const DetectedLines l1 = *det.Detect(Data().k1), l2 = *det.Detect(Data().k2);
  const auto m12 = MatchLines(l1, l2);
  const auto c1 = DetectCorners(Data().k1), c2 = DetectCorners(Data().k2);
  const TrackingImage t1 = PrepareTracking(Data().k1), t2 = PrepareTracking(Data().k2);
  const Camera cam = GuessCamera();
  int lines = 0, points = 0;
  // Where the time goes, ms per frame: detect+describe, 3-view matching, trifocal RANSAC,
  // tracking (both keys), 5-point RANSAC (both keys).
  double t_detect = 0, t_match = 0, t_trifocal = 0, t_track = 0, t_essential = 0;
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  for (auto _ : state) {
    const auto c0 = Clock::now();
    const DetectedLines lc = *det.Detect(Data().cur);
    const auto c1t = Clock::now();
    const auto t = MatchThreeViews(l1, l2, lc, {}, &m12);
    const auto c2t = Clock::now();
    auto r = EstimateTrifocalRansac(Segments(t, l1, l2, lc));
    const auto c3t = Clock::now();
    t_detect += ms(c0, c1t);
    t_match += ms(c1t, c2t);
    t_trifocal += ms(c2t, c3t);
    lines = r.ok() ? static_cast<int>(r->inliers.size()) : 0;
    points = 0;
    const TrackingImage tc = PrepareTracking(Data().cur);
    for (const auto& [key, corners] : {std::pair(&t1, &c1), std::pair(&t2, &c2)}) {
      const auto c4t = Clock::now();
      std::vector<cv::Point2f> a, b;
      for (const auto& tr : TrackCorners(*key, tc, *corners)) {
        a.push_back((*corners)[tr.index]);
        b.push_back(tr.position);
      }
      const auto c5t = Clock::now();
      auto e = EstimateEssentialRansac(a, b, cam);
      points += e.ok() ? e->num_inliers : 0;
      t_track += ms(c4t, c5t);
      t_essential += ms(c5t, Clock::now());
    }
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["ms_detect"] = t_detect / n;
  state.counters["ms_match3"] = t_match / n;
  state.counters["ms_trifocal"] = t_trifocal / n;
  state.counters["ms_track2"] = t_track / n;
  state.counters["ms_5pt2"] = t_essential / n;
  state.counters["line_inliers"] = lines;
  state.counters["point_inliers"] = points;
}
BENCHMARK(BM_FrameMeasurement)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vmap

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core, as the 33 ms budget is stated
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
