// Route planning and graph loading at scale: generated graphs of 10k, 100k and 1M key images
// (teach runs of 100 key images, a junction pair every ~50 key images), random queries between
// any two key images, Release build, one thread. Median and p99 per query are reported as
// counters (ms), with the share of queries that found a path.
//
//   build/libmap/graph/vmap_graph_benchmark --benchmark_filter=Plan
//   build/libmap/graph/vmap_graph_benchmark --benchmark_filter=Load   (writes a 100k-key map in /tmp)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <random>

#include <opencv2/core.hpp>

#include "libmap/core/image_io.h"
#include "libmap/graph/graph.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

constexpr int kRunKeys = 100;

struct Generated {
  std::vector<GraphNode> nodes;
  std::vector<GraphEdge> edges;
};

// `keys` key images in runs of kRunKeys; every ~50 key images a junction to a random key image of
// another run, both ways, as link --auto makes them.
Generated Generate(int keys, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> len(0.25, 0.5);
  const int runs = keys / kRunKeys;
  Generated g;
  g.nodes.reserve(size_t(keys));
  int64_t next_edge = 1;
  for (int r = 0; r < runs; ++r) {
    for (int k = 0; k < kRunKeys; ++k) {
      const int64_t id = int64_t(r) * kRunKeys + k + 1;
      g.nodes.push_back({KeyId{id}, SequenceId{r + 1}, k, "lines+points"});
      if (k > 0) g.edges.push_back({EdgeId{next_edge++}, KeyId{id - 1}, KeyId{id}, EdgeKind::kSequence, len(rng)});
    }
  }
  std::uniform_int_distribution<int> run(0, runs - 1), key(0, kRunKeys - 1);
  for (int j = 0; j < keys / 50; ++j) {
    const int64_t a = int64_t(run(rng)) * kRunKeys + key(rng) + 1;
    const int64_t b = int64_t(run(rng)) * kRunKeys + key(rng) + 1;
    if (a == b) continue;
    g.edges.push_back({EdgeId{next_edge++}, KeyId{a}, KeyId{b}, EdgeKind::kJunction, 0.3});
    g.edges.push_back({EdgeId{next_edge++}, KeyId{b}, KeyId{a}, EdgeKind::kJunction, 0.3});
  }
  return g;
}

void BM_Plan(benchmark::State& state) {
  const int keys = int(state.range(0));
  const Generated g = Generate(keys, 1);
  auto graph = MapGraph::Build(g.nodes, g.edges);
  if (!graph.ok()) {
    state.SkipWithError(graph.status().ToString().c_str());
    return;
  }
  std::mt19937 rng(2);
  std::uniform_int_distribution<int64_t> pick(1, keys);
  std::vector<double> ms;
  int found = 0;
  for (auto _ : state) {
    const KeyId from{pick(rng)}, to{pick(rng)};
    const auto t0 = std::chrono::steady_clock::now();
    auto p = graph->ShortestPath(from, to);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (p.ok()) ++found;
    benchmark::DoNotOptimize(p);
  }
  std::sort(ms.begin(), ms.end());
  state.counters["median_ms"] = ms[ms.size() / 2];
  state.counters["p99_ms"] = ms[std::min(ms.size() - 1, ms.size() * 99 / 100)];
  state.counters["found"] = double(found) / double(ms.size());
  state.counters["edges"] = double(g.edges.size());
}
BENCHMARK(BM_Plan)->Arg(10'000)->Iterations(500)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan)->Arg(100'000)->Iterations(200)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan)->Arg(1'000'000)->Iterations(100)->Unit(benchmark::kMillisecond);

// A map file of `keys` key images (8 x 6 images) with the generated edges, made once.
std::filesystem::path MakeMap(int keys) {
  const auto path = std::filesystem::temp_directory_path() / ("vmap_graph_bench_" + std::to_string(keys) + ".db");
  if (std::filesystem::exists(path)) {
    auto s = MapStore::Open(path);
    if (s.ok() && (*s)->ListKeyNodes().ok() && int((*s)->ListKeyNodes()->size()) == keys) return path;
  }
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path.string() + suffix);
  OpenOptions oo;
  oo.create_if_missing = true;
  auto store = std::move(MapStore::Open(path, oo)).value();
  const std::string png = *EncodePng(cv::Mat(6, 8, CV_8UC1, cv::Scalar(90)));
  const Generated g = Generate(keys, 1);
  auto txn = std::move(store->BeginWrite()).value();
  std::vector<KeyId> ids;
  ids.reserve(size_t(keys));
  const int runs = keys / kRunKeys;
  for (int r = 0; r < runs; ++r) {
    const SequenceId seq = *store->AddSequence({"run" + std::to_string(r), "sim", "generated", std::nullopt, 8, 6});
    for (int k = 0; k < kRunKeys; ++k) {
      FrameRecord f;
      f.sequence = seq;
      f.index = k;
      f.source_index = k;
      f.width = 8;
      f.height = 6;
      f.channels = 1;
      f.byte_size = int64_t(png.size());
      f.sha256 = std::string(64, '0');
      const FrameId fid = *store->AddFrame(f, png);
      KeyImageRecord key;
      key.sequence = seq;
      key.frame = fid;
      key.key_index = k;
      key.family = "lines+points";
      key.width = 8;
      key.height = 6;
      key.channels = 1;
      ids.push_back(*store->AddKeyImage(key, png));
    }
  }
  for (const auto& e : g.edges) {
    (void)store->AddEdge({{}, ids[size_t(e.from.value - 1)], ids[size_t(e.to.value - 1)], EdgeKindName(e.kind), e.cost, 0});
  }
  (void)txn->Commit();
  return path;
}

void BM_LoadGraph(benchmark::State& state) {
  const auto path = MakeMap(int(state.range(0)));
  for (auto _ : state) {
    auto store = MapStore::Open(path);
    auto graph = MapGraph::Load(**store);
    if (!graph.ok()) state.SkipWithError(graph.status().ToString().c_str());
    benchmark::DoNotOptimize(graph);
  }
}
BENCHMARK(BM_LoadGraph)->Arg(100'000)->Iterations(5)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vmap

BENCHMARK_MAIN();
