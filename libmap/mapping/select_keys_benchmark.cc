// Frames per second of key-image selection for each family, whole `RunSelectKeys` runs (PNG decode,
// features, verification, the database transaction):
//  - BM_SelectKeys: a 12 s simulator teach run of `room` (640x480, 15 fps, 181 frames, the first
//    corner included);
//  - BM_SelectKeysOffice: the real 640x480 office sequence of ../shared/data/real (194 frames, no
//    odometry), registered only when that folder is present.
// Target: >= 60 frames/s for lines+points on this machine.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "libmap/mapping/select_keys.h"
#include "libmap/ops/import.h"
#include "libmap/sim/record.h"

namespace {

namespace fs = std::filesystem;

const fs::path& Map() {
  static const fs::path map = [] {
    const fs::path dir = fs::temp_directory_path() / "vmap_select_keys_bench";
    fs::remove_all(dir);
    vmap::sim::RecordSimOptions o;
    o.world_file = fs::path(VMAP_SOURCE_DIR) / "data" / "worlds" / "room.yaml";
    o.out_dir = dir / "rec";
    o.max_seconds = 12;
    (void)vmap::sim::RunRecordSim(o);
    vmap::ImportOptions io;
    io.map_path = dir / "map.db";
    io.name = "teach";
    io.images_dir = o.out_dir / "frames";
    io.odometry_file = o.out_dir / "odometry.csv";
    io.camera_file = o.out_dir / "camera.yaml";
    (void)vmap::RunImport(io);
    return io.map_path;
  }();
  return map;
}

// Selects the key images of `map`'s sequence "teach" with the family state.range(0), once per
// iteration, and reports frames/s.
void SelectKeysOf(benchmark::State& state, const fs::path& map) {
  vmap::SelectKeysOptions o;
  o.map_path = map;
  o.sequence = "teach";
  o.family = static_cast<vmap::KeyFamily>(state.range(0));
  int64_t frames = 0;
  size_t keys = 0;
  for (auto _ : state) {
    auto r = vmap::RunSelectKeys(o);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    frames += r->frames_read;
    keys = r->key_frames.size();
  }
  state.SetLabel(vmap::KeyFamilyName(o.family));
  state.counters["frames_per_s"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
  state.counters["key_images"] = double(keys);
}

void BM_SelectKeys(benchmark::State& state) { SelectKeysOf(state, Map()); }
BENCHMARK(BM_SelectKeys)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

const fs::path kOfficeFrames = fs::path(VMAP_SHARED_DATA_DIR) / "real" / "office_realsense" / "rgb";

const fs::path& OfficeMap() {
  static const fs::path map = [] {
    const fs::path dir = fs::temp_directory_path() / "vmap_select_keys_bench_office";
    fs::remove_all(dir);
    fs::create_directories(dir);
    vmap::ImportOptions io;
    io.map_path = dir / "map.db";
    io.name = "teach";
    io.images_dir = kOfficeFrames;
    (void)vmap::RunImport(io);
    return io.map_path;
  }();
  return map;
}

void BM_SelectKeysOffice(benchmark::State& state) { SelectKeysOf(state, OfficeMap()); }

}  // namespace

int main(int argc, char** argv) {
  if (fs::exists(kOfficeFrames)) {
    benchmark::RegisterBenchmark("BM_SelectKeysOffice", BM_SelectKeysOffice)
        ->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
