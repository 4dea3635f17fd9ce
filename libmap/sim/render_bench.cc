// Render speed of the simulator at 640x480 on one core: frames/s is reported as items/s.
// Run: build/libmap/sim/vmap_sim_bench
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "libmap/sim/renderer.h"
#include "libmap/sim/world.h"

namespace vmap::sim {
namespace {

const World& RoomWorld() {
  static const World world = [] {  // loaded once, read-only afterwards
    auto w = LoadWorld(std::string(VMAP_SOURCE_DIR) + "/data/worlds/room.yaml");
    if (!w.ok()) std::abort();
    return std::move(w).value();
  }();
  return world;
}

// Walks the robot along the room's loop so that every view of the room is timed.
void RenderAlongPath(benchmark::State& state, bool color, bool effects) {
  const World& world = RoomWorld();
  Renderer renderer(world, DefaultSimCamera());
  const auto& wp = world.paths[0].waypoints;
  FrameEffects fx;
  fx.color = color;
  fx.noise_sigma = effects ? 2.0 : 0.0;
  fx.exposure = effects ? 0.01 : 0.0;
  fx.omega = 0.5;
  int64_t i = 0;
  for (auto _ : state) {
    const size_t seg = size_t(i / 20) % (wp.size() - 1);
    const double s = double(i % 20) / 20.0;
    const auto p = wp[seg] + (wp[seg + 1] - wp[seg]) * s;
    const auto d = wp[seg + 1] - wp[seg];
    Pose2 pose{p.x(), p.y(), std::atan2(d.y(), d.x()) + 0.3 * std::sin(double(i) * 0.1)};
    fx.frame = i;
    cv::Mat img = renderer.Render(pose, double(i) / 15.0, fx);
    benchmark::DoNotOptimize(img.data);
    ++i;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("items/s = frames/s");
}

void BM_RenderGrey(benchmark::State& state) { RenderAlongPath(state, false, true); }
void BM_RenderColour(benchmark::State& state) { RenderAlongPath(state, true, true); }
void BM_RenderGreyNoEffects(benchmark::State& state) { RenderAlongPath(state, false, false); }
BENCHMARK(BM_RenderGrey)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderColour)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderGreyNoEffects)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vmap::sim

BENCHMARK_MAIN();
