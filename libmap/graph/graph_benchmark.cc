// Route planning and graph loading at scale: generated graphs of 10k, 100k and 1M key images
// (teach runs of 100 key images, a junction pair every ~50 key images), random queries between
// any two key images, Release build, one thread. Median and p99 per query are reported as
// counters (ms), with the share of queries that found a path.
//
//   build/libmap/graph/vmap_graph_benchmark --benchmark_filter=Plan
//   build/libmap/graph/vmap_graph_benchmark --benchmark_filter=Load   (writes a 100k-key map in /tmp)
//   build/libmap/graph/vmap_graph_benchmark --benchmark_filter=Link   (records the junction world's four
//       teach runs in /tmp, then links them, and links a 5,000-key map made of copies of them)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/core.hpp>

#include "libmap/core/image_io.h"
#include "libmap/graph/graph.h"
#include "libmap/graph/link.h"
#include "libmap/mapping/select_keys.h"
#include "libmap/ops/import.h"
#include "libmap/sim/record.h"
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

// The junction world's four teach runs (seeds 1-4), mapped with lines + points, made once.
std::filesystem::path JunctionMap() {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "vmap_link_bench";
  const fs::path map = dir / "junction.db";
  if (fs::exists(dir / "done")) return map;
  fs::remove_all(dir);
  fs::create_directories(dir);
  uint64_t seed = 1;
  for (const char* run : {"west_south", "south_east", "west_east", "east_west"}) {
    sim::RecordSimOptions r;
    r.world_file = fs::path(VMAP_SOURCE_DIR) / "data/worlds/junction.yaml";
    r.path_name = run;
    r.out_dir = dir / run;
    r.seed = seed++;
    if (!sim::RunRecordSim(r).ok()) return {};
    ImportOptions i;
    i.map_path = map;
    i.name = run;
    i.images_dir = r.out_dir / "frames";
    i.camera_file = r.out_dir / "camera.yaml";
    i.odometry_file = r.out_dir / "odometry.csv";
    if (!RunImport(i).ok()) return {};
    SelectKeysOptions k;
    k.map_path = map;
    k.sequence = run;
    if (!RunSelectKeys(k).ok()) return {};
  }
  std::ofstream(dir / "done") << "ok\n";
  return map;
}

// `copies` copies of every run of `source` (their key images, features and sequence edges; each
// key image's frame is the only frame kept) in a new map: a map of many runs that all share
// places with each other, the most work link --auto can be given per key image.
StatusOr<std::filesystem::path> CopiedMap(const std::filesystem::path& source, int copies) {
  namespace fs = std::filesystem;
  const fs::path map = source.parent_path() / ("copies_" + std::to_string(copies) + ".db");
  if (fs::exists(source.parent_path() / ("copies_" + std::to_string(copies) + ".done"))) return map;
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(map.string() + suffix);
  VMAP_ASSIGN_OR_RETURN(auto src, MapStore::Open(source));
  OpenOptions oo;
  oo.create_if_missing = true;
  VMAP_ASSIGN_OR_RETURN(auto dst, MapStore::Open(map, oo));
  VMAP_ASSIGN_OR_RETURN(auto txn, dst->BeginWrite());
  VMAP_ASSIGN_OR_RETURN(const auto sequences, src->ListSequences());
  for (const auto& q : sequences) {
    VMAP_ASSIGN_OR_RETURN(const auto keys, src->ListKeyImages(q.id));
    VMAP_ASSIGN_OR_RETURN(const auto frames, src->ListFrames(q.id));
    for (int c = 0; c < copies; ++c) {
      std::optional<CameraId> cam;
      if (q.camera) {
        VMAP_ASSIGN_OR_RETURN(cam, dst->FindOrAddCamera(*q.camera));
      }
      VMAP_ASSIGN_OR_RETURN(const SequenceId seq,
                            dst->AddSequence({q.name + "_" + std::to_string(c), "sim", q.source, cam, q.width, q.height}));
      KeyId prev{};
      for (size_t k = 0; k < keys.size(); ++k) {
        FrameRecord f = frames[size_t(keys[k].frame_index)];
        VMAP_ASSIGN_OR_RETURN(const std::string bytes, src->ReadFrameImage(f));
        f.sequence = seq;
        f.index = int64_t(k);
        f.source_index = int64_t(k);
        VMAP_ASSIGN_OR_RETURN(const FrameId fid, dst->AddFrame(f, bytes));
        KeyImageRecord r = keys[k];
        r.sequence = seq;
        r.frame = fid;
        r.key_index = int64_t(k);
        VMAP_ASSIGN_OR_RETURN(const std::string image, src->ReadKeyImage(keys[k].id));
        VMAP_ASSIGN_OR_RETURN(const KeyId id, dst->AddKeyImage(r, image));
        VMAP_ASSIGN_OR_RETURN(const auto features, src->GetFeatures(keys[k].id));
        for (const auto& fs : features) VMAP_RETURN_IF_ERROR(dst->PutFeatures(id, fs));
        if (k > 0) VMAP_RETURN_IF_ERROR(dst->AddEdge({{}, prev, id, "sequence", 0.3, 0}).status());
        prev = id;
      }
    }
  }
  VMAP_RETURN_IF_ERROR(txn->Commit());
  std::ofstream(source.parent_path() / ("copies_" + std::to_string(copies) + ".done")) << "ok\n";
  return map;
}

void RunLinkBenchmark(benchmark::State& state, const std::filesystem::path& map) {
  if (map.empty()) {
    state.SkipWithError("could not make the map");
    return;
  }
  LinkResult last;
  for (auto _ : state) {
    LinkOptions o;
    o.map_path = map;
    o.dry_run = true;
    auto r = RunLinkAuto(o);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    last = *r;
  }
  state.counters["key_images"] = double(last.key_images);
  state.counters["key_images_per_s"] = last.key_images_per_second;
  state.counters["pairs_verified"] = double(last.pairs_verified);
  state.counters["junctions"] = double(last.junctions.size());
}

void BM_LinkJunctionWorld(benchmark::State& state) { RunLinkBenchmark(state, JunctionMap()); }
BENCHMARK(BM_LinkJunctionWorld)->Iterations(1)->Unit(benchmark::kSecond);

void BM_LinkCopies(benchmark::State& state) {
  const auto source = JunctionMap();
  auto map = source.empty() ? StatusOr<std::filesystem::path>(Internal("no junction map")) : CopiedMap(source, int(state.range(0)));
  if (!map.ok()) {
    state.SkipWithError(map.status().ToString().c_str());
    return;
  }
  RunLinkBenchmark(state, *map);
}
// 14 copies of the junction world's 364 key images: about 5,000.
BENCHMARK(BM_LinkCopies)->Arg(14)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
}  // namespace vmap

BENCHMARK_MAIN();
