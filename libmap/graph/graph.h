// The topological graph of the visual memory: nodes are key images, directed edges say where a
// robot at one key image may go on (a key image depends on the direction of travel). Edges are
// `sequence` (consecutive key images of one teach run), `junction` (two runs see the same place
// facing the same way: `mapctl link --auto`, libmap/graph/link.h) and `manual` (`mapctl link A
// B`). The thesis drove single paths and noted the method "can be easily extended for graphs
// with intersections and multiple paths"; this is that graph, with route planning over it.
//
// MapGraph is built from the store (or from plain nodes and edges, for tests and benchmarks) into
// a Boost.Graph adjacency list held inside graph.cc; its public types are plain. Persistent key
// and edge ids (database row ids) are distinct from the dense vertex indices Boost uses.
// Edge costs are metres (schema/FORMAT.md, "Edge costs").
//
// Thread safety: a MapGraph is immutable after construction; its const methods may run on
// several threads at once.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/store/map_store.h"

namespace vmap {

enum class EdgeKind { kSequence, kJunction, kManual };
const char* EdgeKindName(EdgeKind kind);  // "sequence", "junction", "manual"
StatusOr<EdgeKind> ParseEdgeKind(std::string_view name);

struct GraphNode {
  KeyId key;
  SequenceId sequence;
  int64_t key_index = 0;  // 0, 1, ... along its teach run
  std::string family;     // "mi", "lines" or "lines+points"
};

struct GraphEdge {
  EdgeId id;
  KeyId from, to;
  EdgeKind kind = EdgeKind::kSequence;
  double cost = 0.0;  // metres, >= 0
};

// What a plan may not use.
struct PlanMask {
  std::vector<EdgeId> blocked_edges;
  std::vector<KeyId> blocked_keys;  // never entered (a start or goal that is blocked has no path)
};

// A path through the graph in driving order.
struct GraphPath {
  std::vector<KeyId> keys;        // from ... to; consecutive keys are joined by edges[i]
  std::vector<GraphEdge> edges;   // size keys - 1
  double cost_m = 0.0;
  // Positions i in `edges` that leave one teach run for another (junction or manual edges).
  std::vector<size_t> crossings() const;
};

class MapGraph {
 public:
  // InvalidArgument when a key id repeats, an edge names a key that is not a node, joins a key to
  // itself or has a negative or non-finite cost.
  static StatusOr<MapGraph> Build(std::vector<GraphNode> nodes, std::vector<GraphEdge> edges);
  // Every key image, edge, sequence name and place of an open map.
  static StatusOr<MapGraph> Load(MapStore& store);

  MapGraph(MapGraph&&) noexcept;
  MapGraph& operator=(MapGraph&&) noexcept;
  ~MapGraph();

  const std::vector<GraphNode>& nodes() const;
  const std::vector<GraphEdge>& edges() const;
  const GraphNode* Find(KeyId key) const;  // null when not a node

  // Names used for nodes besides key ids (Load sets them from the map).
  void SetSequenceNames(std::vector<std::pair<SequenceId, std::string>> names);
  void SetPlaces(std::vector<std::pair<std::string, KeyId>> places);
  const std::string& SequenceName(SequenceId sequence) const;  // "" when unknown
  // "SEQUENCE:INDEX", or "key N" when its sequence has no name.
  std::string NameOf(KeyId key) const;
  // The place names of a key image, sorted.
  std::vector<std::string> PlacesAt(KeyId key) const;

  // A node given as a place name, "SEQUENCE:INDEX" (a key index of that run; -1 is its last key
  // image, -2 the one before), or "#ID" / "ID" (a key id). A place name wins over the other forms. NotFound naming what was looked for.
  StatusOr<KeyId> Resolve(std::string_view name) const;

  // The cheapest path from `from` to `to` (Dijkstra, stopping when `to` is settled) over the edges
  // whose both ends have `from`'s family and that the mask allows. NotFound when there is no path,
  // with the teach runs reachable from `from` named; InvalidArgument when the keys are not nodes
  // or are of two families. from == to is a path of one key.
  StatusOr<GraphPath> ShortestPath(KeyId from, KeyId to, const PlanMask& mask = {}) const;
  // The cheapest path through `stops` in order (from, via..., to): the cheapest path of each leg,
  // joined.
  StatusOr<GraphPath> PlanThrough(const std::vector<KeyId>& stops, const PlanMask& mask = {}) const;
  // The teach runs with at least one key image reachable from `from`, `from`'s own first.
  std::vector<SequenceId> ReachableSequences(KeyId from, const PlanMask& mask = {}) const;

 private:
  struct Impl;
  explicit MapGraph(std::unique_ptr<Impl> impl);
  // The unmasked plan on the graph with its chains of key images contracted.
  StatusOr<GraphPath> ContractedPath(KeyId from, KeyId to) const;
  Status NoPath(KeyId from, KeyId to, const PlanMask& mask) const;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vmap
