// Frames per second of key-image selection for each family on a simulator teach run of `room`
// (640x480, 15 fps, the full 10 m loop). Target: >= 60 frames/s for lines+points on this machine.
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

void BM_SelectKeys(benchmark::State& state) {
  vmap::SelectKeysOptions o;
  o.map_path = Map();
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
BENCHMARK(BM_SelectKeys)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
