// MapGraph: planning against a brute-force reference, masks, names, and loading from a map.
#include "libmap/graph/graph.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace vmap {
namespace {

namespace fs = std::filesystem;

// Runs of `keys` key images each (sequence edges of random length) and random junctions between
// them in both directions, as link --auto makes them; families alternate every `family_every` runs.
struct Generated {
  std::vector<GraphNode> nodes;
  std::vector<GraphEdge> edges;
};
Generated Generate(int runs, int keys, int junctions, uint32_t seed, int family_every = 1000) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> len(0.2, 0.6), jc(0.0, 0.3);
  Generated g;
  int64_t next_edge = 1;
  for (int r = 0; r < runs; ++r) {
    const std::string family = (r / family_every) % 2 ? "lines" : "lines+points";
    for (int k = 0; k < keys; ++k) {
      g.nodes.push_back({KeyId{int64_t(r * keys + k + 1)}, SequenceId{r + 1}, k, family});
      if (k > 0) {
        g.edges.push_back({EdgeId{next_edge++}, KeyId{int64_t(r * keys + k)}, KeyId{int64_t(r * keys + k + 1)},
                           EdgeKind::kSequence, len(rng)});
      }
    }
  }
  std::uniform_int_distribution<int> pick(0, runs * keys - 1);
  for (int j = 0; j < junctions; ++j) {
    const int a = pick(rng), b = pick(rng);
    if (a == b || g.nodes[size_t(a)].family != g.nodes[size_t(b)].family) continue;
    const double c = jc(rng);
    g.edges.push_back({EdgeId{next_edge++}, g.nodes[size_t(a)].key, g.nodes[size_t(b)].key, EdgeKind::kJunction, c});
    g.edges.push_back({EdgeId{next_edge++}, g.nodes[size_t(b)].key, g.nodes[size_t(a)].key, EdgeKind::kJunction, c});
  }
  return g;
}

// Bellman-Ford over the same edges, restricted to one family: the reference distances.
std::vector<double> Reference(const Generated& g, size_t source, const std::vector<int64_t>& blocked_edges = {}) {
  const double inf = std::numeric_limits<double>::infinity();
  std::map<int64_t, size_t> index;
  for (size_t i = 0; i < g.nodes.size(); ++i) index[g.nodes[i].key.value] = i;
  std::vector<double> d(g.nodes.size(), inf);
  d[source] = 0;
  const std::string family = g.nodes[source].family;
  for (size_t it = 0; it < g.nodes.size(); ++it) {
    bool changed = false;
    for (const auto& e : g.edges) {
      if (std::find(blocked_edges.begin(), blocked_edges.end(), e.id.value) != blocked_edges.end()) continue;
      const size_t a = index[e.from.value], b = index[e.to.value];
      if (g.nodes[a].family != family || g.nodes[b].family != family) continue;
      if (d[a] + e.cost < d[b]) {
        d[b] = d[a] + e.cost;
        changed = true;
      }
    }
    if (!changed) break;
  }
  return d;
}

TEST(MapGraph, ShortestPathCostsEqualTheBruteForceReferenceForEveryPair) {
  // Many junctions, and few (long chains of key images between them: the contracted graph).
  for (uint32_t seed : {1u, 2u, 3u, 4u, 5u}) {
    const Generated g = Generate(5, 12, seed <= 3 ? 10 : 3, seed, 3);
    auto graph = MapGraph::Build(g.nodes, g.edges);
    ASSERT_TRUE(graph.ok()) << graph.status().ToString();
    int paths = 0, none = 0;
    for (size_t s = 0; s < g.nodes.size(); ++s) {
      const auto ref = Reference(g, s);
      for (size_t t = 0; t < g.nodes.size(); ++t) {
        auto p = graph->ShortestPath(g.nodes[s].key, g.nodes[t].key);
        if (g.nodes[s].family != g.nodes[t].family) {
          EXPECT_EQ(p.status().code(), StatusCode::kInvalidArgument);
          continue;
        }
        if (std::isinf(ref[t])) {
          EXPECT_EQ(p.status().code(), StatusCode::kNotFound) << s << " -> " << t;
          ++none;
          continue;
        }
        ASSERT_TRUE(p.ok()) << p.status().ToString();
        ++paths;
        EXPECT_NEAR(p->cost_m, ref[t], 1e-9) << "seed " << seed << ": " << s << " -> " << t;
        // The path is made of the graph's edges and its costs add up.
        ASSERT_EQ(p->edges.size() + 1, p->keys.size());
        double sum = 0;
        for (size_t i = 0; i < p->edges.size(); ++i) {
          EXPECT_EQ(p->edges[i].from, p->keys[i]);
          EXPECT_EQ(p->edges[i].to, p->keys[i + 1]);
          sum += p->edges[i].cost;
        }
        EXPECT_NEAR(sum, p->cost_m, 1e-9);
        EXPECT_EQ(p->keys.front(), g.nodes[s].key);
        EXPECT_EQ(p->keys.back(), g.nodes[t].key);
      }
    }
    EXPECT_GT(paths, 100);
    EXPECT_GT(none, 0);  // edges are directed: a run is no path backwards
  }
}

// A ring of sequence edges with no way in or out (no branch at all), and a run whose last key image
// joins its first: paths go round.
TEST(MapGraph, PathsGoRoundRings) {
  std::vector<GraphNode> nodes;
  std::vector<GraphEdge> edges;
  for (int i = 0; i < 6; ++i) {
    nodes.push_back({KeyId{i + 1}, SequenceId{1}, i, "mi"});
    edges.push_back({EdgeId{i + 1}, KeyId{i + 1}, KeyId{(i + 1) % 6 + 1}, EdgeKind::kSequence, 1.0 + i});
  }
  auto ring = MapGraph::Build(nodes, edges);
  ASSERT_TRUE(ring.ok());
  auto p = ring->ShortestPath(KeyId{5}, KeyId{2});  // 5 -> 6 -> 1 -> 2: 5 + 6 + 1
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_DOUBLE_EQ(p->cost_m, 12.0);
  EXPECT_EQ(p->keys, (std::vector<KeyId>{KeyId{5}, KeyId{6}, KeyId{1}, KeyId{2}}));
  auto q = ring->ShortestPath(KeyId{2}, KeyId{4});
  ASSERT_TRUE(q.ok());
  EXPECT_DOUBLE_EQ(q->cost_m, 5.0);
  // Every pair against the reference.
  Generated g{nodes, edges};
  for (size_t a = 0; a < nodes.size(); ++a) {
    const auto ref = Reference(g, a);
    for (size_t b = 0; b < nodes.size(); ++b) {
      if (a == b) continue;
      auto r = ring->ShortestPath(nodes[a].key, nodes[b].key);
      ASSERT_TRUE(r.ok());
      EXPECT_NEAR(r->cost_m, ref[b], 1e-12) << a << " -> " << b;
    }
  }
}

TEST(MapGraph, BlockedEdgesAndKeysAreNotUsed) {
  const Generated g = Generate(3, 10, 8, 7);
  auto graph = MapGraph::Build(g.nodes, g.edges);
  ASSERT_TRUE(graph.ok());
  // Block the first run's edge 4 -> 5: from its key 0 to its key 9 the plan must leave the run.
  const KeyId from = g.nodes[0].key, to = g.nodes[9].key;
  auto open = graph->ShortestPath(from, to);
  ASSERT_TRUE(open.ok());
  PlanMask mask;
  mask.blocked_edges = {EdgeId{5}};
  auto blocked = graph->ShortestPath(from, to, mask);
  const auto ref = Reference(g, 0, {5});
  if (std::isinf(ref[9])) {
    EXPECT_EQ(blocked.status().code(), StatusCode::kNotFound);
  } else {
    ASSERT_TRUE(blocked.ok());
    EXPECT_NEAR(blocked->cost_m, ref[9], 1e-9);
    for (const auto& e : blocked->edges) EXPECT_NE(e.id, EdgeId{5});
  }
  PlanMask keys;
  keys.blocked_keys = {to};
  EXPECT_EQ(graph->ShortestPath(from, to, keys).status().code(), StatusCode::kNotFound);
}

TEST(MapGraph, NoPathSaysWhichRunsAreReachable) {
  std::vector<GraphNode> nodes{{KeyId{1}, SequenceId{1}, 0, "lines"}, {KeyId{2}, SequenceId{1}, 1, "lines"},
                               {KeyId{3}, SequenceId{2}, 0, "lines"}, {KeyId{4}, SequenceId{2}, 1, "lines"}};
  std::vector<GraphEdge> edges{{EdgeId{1}, KeyId{1}, KeyId{2}, EdgeKind::kSequence, 0.5},
                               {EdgeId{2}, KeyId{3}, KeyId{4}, EdgeKind::kSequence, 0.5},
                               {EdgeId{3}, KeyId{4}, KeyId{1}, EdgeKind::kJunction, 0.1}};
  auto graph = MapGraph::Build(nodes, edges);
  ASSERT_TRUE(graph.ok());
  graph->SetSequenceNames({{SequenceId{1}, "east"}, {SequenceId{2}, "south"}});
  auto back = graph->ShortestPath(KeyId{2}, KeyId{1});
  ASSERT_EQ(back.status().code(), StatusCode::kNotFound);
  EXPECT_NE(back.status().message().find("no path from east:1 to east:0"), std::string::npos) << back.status().message();
  EXPECT_NE(back.status().message().find("reachable from east:1 are: east"), std::string::npos);
  auto across = graph->ShortestPath(KeyId{3}, KeyId{2});
  ASSERT_TRUE(across.ok());
  EXPECT_NEAR(across->cost_m, 1.1, 1e-12);
  EXPECT_EQ(across->crossings(), (std::vector<size_t>{1}));
  EXPECT_EQ(graph->ReachableSequences(KeyId{3}), (std::vector<SequenceId>{SequenceId{2}, SequenceId{1}}));
  auto via = graph->PlanThrough({KeyId{3}, KeyId{1}, KeyId{2}});
  ASSERT_TRUE(via.ok());
  EXPECT_EQ(via->keys, (std::vector<KeyId>{KeyId{3}, KeyId{4}, KeyId{1}, KeyId{2}}));
  auto self = graph->ShortestPath(KeyId{3}, KeyId{3});
  ASSERT_TRUE(self.ok());
  EXPECT_EQ(self->keys.size(), 1u);
}

TEST(MapGraph, NamesResolveAsPlacesRunIndicesOrIds) {
  std::vector<GraphNode> nodes{{KeyId{10}, SequenceId{1}, 0, "mi"}, {KeyId{11}, SequenceId{1}, 1, "mi"}};
  auto graph = MapGraph::Build(nodes, {});
  ASSERT_TRUE(graph.ok());
  graph->SetSequenceNames({{SequenceId{1}, "hall"}});
  graph->SetPlaces({{"kitchen", KeyId{11}}});
  EXPECT_EQ(*graph->Resolve("kitchen"), KeyId{11});
  EXPECT_EQ(*graph->Resolve("hall:0"), KeyId{10});
  EXPECT_EQ(*graph->Resolve("hall:-1"), KeyId{11});
  EXPECT_EQ(*graph->Resolve("hall:-2"), KeyId{10});
  EXPECT_EQ(graph->Resolve("hall:-3").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(*graph->Resolve("10"), KeyId{10});
  EXPECT_EQ(*graph->Resolve("#11"), KeyId{11});
  EXPECT_EQ(graph->NameOf(KeyId{11}), "hall:1");
  EXPECT_EQ(graph->PlacesAt(KeyId{11}), (std::vector<std::string>{"kitchen"}));
  EXPECT_EQ(graph->Resolve("hall:2").status().code(), StatusCode::kNotFound);
  EXPECT_NE(graph->Resolve("hall:2").status().message().find("key images 0-1"), std::string::npos);
  EXPECT_EQ(graph->Resolve("lab:0").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(graph->Resolve("12").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(graph->Resolve("garage").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(graph->Resolve("hall:x").status().code(), StatusCode::kInvalidArgument);
}

TEST(MapGraph, BadGraphsAreRefused) {
  std::vector<GraphNode> nodes{{KeyId{1}, SequenceId{1}, 0, "lines"}, {KeyId{2}, SequenceId{1}, 1, "lines"}};
  EXPECT_EQ(MapGraph::Build(nodes, {{EdgeId{1}, KeyId{1}, KeyId{3}, EdgeKind::kManual, 1}}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(MapGraph::Build(nodes, {{EdgeId{1}, KeyId{1}, KeyId{1}, EdgeKind::kManual, 1}}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(MapGraph::Build(nodes, {{EdgeId{1}, KeyId{1}, KeyId{2}, EdgeKind::kManual, -1}}).status().code(),
            StatusCode::kInvalidArgument);
  nodes.push_back(nodes[0]);
  EXPECT_EQ(MapGraph::Build(nodes, {}).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vmap
