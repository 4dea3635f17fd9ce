// Processing time per frame of Navigator::Step (measurement + localization + control) for each
// feature family, at 640x480 on one core: a route taught in `room` (15 frames/s, the first 20 s)
// and a second drive along it (another seed, light gain 0.9) rendered by the simulator and fed
// frame by frame with its odometry. Target: median < 33 ms (a 30 Hz camera; the thesis ran at 5-6 Hz).
//   ms_median, ms_p95: NavStep::ms; wall_ms_per_frame: Step's wall time; cpu_ms_per_frame: its
//   CPU time (the same when the core is not shared); switches: key switches.
#include <sched.h>
#include <time.h>

#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>

#include <opencv2/core.hpp>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/navigation/replay.h"
#include "libmap/navsim/navsim.h"
#include "libmap/sim/record.h"
#include "libmap/store/map_store.h"

namespace {

namespace fs = std::filesystem;
using namespace vmap;

struct Fixture {
  navsim::TeachMaps maps;
  std::vector<cv::Mat> frames;  // the second drive, decoded
  std::vector<std::optional<Pose2>> odometry;
  std::string error;
};

const Fixture& Data() {
  static const Fixture fixture = [] {
    Fixture f;
    const fs::path dir = fs::temp_directory_path() / "vmap_navigation_benchmark";
    fs::remove_all(dir);
    navsim::TeachMapsOptions o;
    o.world_file = fs::path(VMAP_SOURCE_DIR) / "data" / "worlds" / "room.yaml";
    o.out_dir = dir / "teach";
    o.fps = 15;
    o.max_seconds = 20;
    o.reference_frames = true;
    auto maps = navsim::RecordTeachMaps(o);
    if (!maps.ok()) {
      f.error = maps.status().ToString();
      return f;
    }
    f.maps = *maps;
    sim::RecordSimOptions rec;
    rec.world_file = o.world_file;
    rec.out_dir = dir / "repeat";
    rec.fps = 15;
    rec.speed = 0.3;
    rec.seed = 11;
    rec.light = "gain=0.9";
    rec.max_seconds = 20;
    auto repeat = sim::RunRecordSim(rec);
    if (!repeat.ok()) {
      f.error = repeat.status().ToString();
      return f;
    }
    auto files = ListFilesNatural(rec.out_dir / "frames", {".png"});
    if (!files.ok()) {
      f.error = files.status().ToString();
      return f;
    }
    for (const auto& file : *files) {
      auto bytes = ReadFileBytes(file);
      auto image = bytes.ok() ? DecodeImage(*bytes) : StatusOr<DecodedImage>(bytes.status());
      if (!image.ok()) {
        f.error = image.status().ToString();
        return f;
      }
      f.frames.push_back(image->pixels);
    }
    // Its odometry, as a repeat run steps with it (without, the navigator runs the rules of a
    // replay without odometry: view-ahead, the end seen by the view).
    auto odometry = LoadReplayOdometry(rec.out_dir / "odometry.csv", *files);
    if (!odometry.ok()) {
      f.error = odometry.status().ToString();
      return f;
    }
    f.odometry = *odometry;
    return f;
  }();
  return fixture;
}

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

void PinToOneCore() {
  cv::setNumThreads(0);  // OpenCV runs every function sequentially
  cpu_set_t set;
  CPU_ZERO(&set);
  const int cpu = sched_getcpu();
  CPU_SET(cpu >= 0 ? cpu : 0, &set);
  sched_setaffinity(0, sizeof set, &set);
}

void BM_NavigatorStep(benchmark::State& state) {
  PinToOneCore();
  const Fixture& f = Data();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  const auto family = static_cast<KeyFamily>(state.range(0));
  const auto law = static_cast<CombineLaw>(state.range(1));
  const navsim::TeachMap* map = f.maps.Find(family);
  OpenOptions open;
  open.read_only = true;
  auto store = MapStore::Open(map->map, open);
  if (!store.ok()) {
    state.SkipWithError(store.status().ToString().c_str());
    return;
  }
  auto route = LoadNavRoute(**store, "teach");
  if (!route.ok()) {
    state.SkipWithError(route.status().ToString().c_str());
    return;
  }
  NavigatorOptions options;
  options.settings.law = law;
  std::vector<double> ms;
  double wall = 0, cpu = 0;
  int switches = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    auto navigator = Navigator::Create(*route, options);
    if (!navigator.ok()) {
      state.SkipWithError(navigator.status().ToString().c_str());
      return;
    }
    for (size_t i = 0; i < f.frames.size(); ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = ThreadCpuMs();
      auto step = (*navigator)->Step(f.frames[i], double(i) / 15.0, f.odometry[i]);
      cpu += ThreadCpuMs() - c0;
      wall += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (!step.ok()) {
        state.SkipWithError(step.status().ToString().c_str());
        return;
      }
      ms.push_back(step->ms);
      ++steps;
      if (step->state == NavState::kEnd || step->state == NavState::kFailed) break;
    }
    switches = (*navigator)->key_switches();
  }
  const navsim::Stats s = navsim::ComputeStats(ms);
  state.SetLabel(std::string(KeyFamilyName(family)) + (family == KeyFamily::kLinesPoints ? std::string(" ") + CombineLawName(law) : ""));
  state.counters["ms_median"] = s.median;
  state.counters["ms_p95"] = s.p95;
  state.counters["wall_ms_per_frame"] = steps ? wall / double(steps) : 0.0;
  state.counters["cpu_ms_per_frame"] = steps ? cpu / double(steps) : 0.0;
  state.counters["frames"] = double(steps) / double(state.iterations());
  state.counters["switches"] = switches;
  state.counters["key_images"] = double(map->key_images);
}
BENCHMARK(BM_NavigatorStep)
    ->Args({int(KeyFamily::kMi), int(CombineLaw::kWeighted)})
    ->Args({int(KeyFamily::kLines), int(CombineLaw::kWeighted)})
    ->Args({int(KeyFamily::kLinesPoints), int(CombineLaw::kWeighted)})
    ->Args({int(KeyFamily::kLinesPoints), int(CombineLaw::kLeastSquares)})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
