// MapGraph over Boost.Graph: an adjacency_list with bundled properties holding the persistent
// ids, Dijkstra with an early-exit visitor, and filtered_graph for the family and blocked masks.
#include "libmap/graph/graph.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>
#include <unordered_set>

// Boost's adjacency-list iterators trip GCC's -Wmaybe-uninitialized in their optional members.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/breadth_first_search.hpp>
#include <boost/graph/dijkstra_shortest_paths_no_color_map.hpp>
#include <boost/graph/filtered_graph.hpp>
#include <boost/property_map/property_map.hpp>
#pragma GCC diagnostic pop

namespace vmap {

const char* EdgeKindName(EdgeKind kind) {
  switch (kind) {
    case EdgeKind::kSequence: return "sequence";
    case EdgeKind::kJunction: return "junction";
    case EdgeKind::kManual: return "manual";
  }
  return "?";
}

StatusOr<EdgeKind> ParseEdgeKind(std::string_view name) {
  if (name == "sequence") return EdgeKind::kSequence;
  if (name == "junction") return EdgeKind::kJunction;
  if (name == "manual") return EdgeKind::kManual;
  return InvalidArgument("unknown edge kind '" + std::string(name) + "' (sequence, junction or manual)");
}

std::vector<size_t> GraphPath::crossings() const {
  std::vector<size_t> out;
  for (size_t i = 0; i < edges.size(); ++i) {
    if (edges[i].kind != EdgeKind::kSequence) out.push_back(i);
  }
  return out;
}

namespace {

struct VertexProps {
  int64_t key = 0;      // KeyId value
  int32_t family = 0;   // index into Impl::families
};
struct EdgeProps {
  double cost = 0.0;
  int32_t index = 0;    // into Impl::edges
};
using BoostGraph = boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS, VertexProps, EdgeProps>;
using Vertex = boost::graph_traits<BoostGraph>::vertex_descriptor;
using BoostEdge = boost::graph_traits<BoostGraph>::edge_descriptor;

struct TargetReached {};

// Stops Dijkstra when the goal is settled: its distance is final then.
class StopAtTarget : public boost::default_dijkstra_visitor {
 public:
  explicit StopAtTarget(Vertex target) : target_(target) {}
  template <class G>
  void examine_vertex(Vertex u, const G&) const {
    if (u == target_) throw TargetReached{};
  }

 private:
  Vertex target_;
};

// Dijkstra from s over the (filtered) graph `fg` of `base`, stopping when t is settled: the
// distances (infinity where unreached) and predecessors of every vertex.
template <class FilteredGraph>
void DijkstraUntil(const FilteredGraph& fg, const BoostGraph& base, Vertex s, Vertex t, std::vector<double>* dist,
                   std::vector<Vertex>* pred) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const size_t n = boost::num_vertices(base);
  dist->assign(n, kInf);
  pred->resize(n);
  for (size_t i = 0; i < n; ++i) (*pred)[i] = Vertex(i);
  try {
    boost::dijkstra_shortest_paths_no_color_map(
        fg, s,
        boost::predecessor_map(boost::make_iterator_property_map(pred->begin(), boost::get(boost::vertex_index, base)))
            .distance_map(boost::make_iterator_property_map(dist->begin(), boost::get(boost::vertex_index, base)))
            .weight_map(boost::get(&EdgeProps::cost, base))
            .distance_inf(kInf)
            .visitor(StopAtTarget(t)));
  } catch (const TargetReached&) {
  }
}

}  // namespace

struct MapGraph::Impl {
  std::vector<GraphNode> nodes;
  std::vector<GraphEdge> edges;
  std::vector<std::string> families;
  std::unordered_map<int64_t, Vertex> vertex_of;  // key id -> vertex
  BoostGraph g;
  std::map<int64_t, std::string> sequence_names;
  std::map<std::string, KeyId> places;
  std::unordered_map<std::string, std::unordered_map<int64_t, KeyId>> by_sequence_index;  // name -> index -> key

  // Edge and vertex predicates of filtered_graph: one family, nothing blocked.
  struct Mask {
    const Impl* impl = nullptr;
    int32_t family = 0;
    const std::vector<char>* blocked_edges = nullptr;  // by edge index
    const std::vector<char>* blocked_vertices = nullptr;
  };
  struct EdgeAllowed {
    const Mask* m = nullptr;
    bool operator()(const BoostEdge& e) const {
      const auto& g = m->impl->g;
      if (m->blocked_edges && (*m->blocked_edges)[size_t(g[e].index)]) return false;
      const Vertex t = boost::target(e, g);
      if (g[t].family != m->family) return false;
      return !(m->blocked_vertices && (*m->blocked_vertices)[t]);
    }
  };
  struct VertexAllowed {
    const Mask* m = nullptr;
    bool operator()(const Vertex& v) const {
      return m->impl->g[v].family == m->family && !(m->blocked_vertices && (*m->blocked_vertices)[v]);
    }
  };

  // The graph with its chains contracted, for unmasked plans: a teach run's key images between
  // two junctions have one way in and one way out, so Dijkstra need not settle them one by one.
  // Branch vertices (any vertex that is not interior: one sequence edge in, one sequence edge
  // out) are the contracted graph's vertices; each chain of interior vertices between two
  // branches is one edge of it, whose cost is the chain's.
  struct Chain {
    Vertex from = 0, to = 0;               // branch vertices at its ends
    std::vector<int32_t> edges;            // the original edges, in order (indices into `edges`)
    double cost = 0.0;
  };
  std::vector<int32_t> branch_of;          // vertex -> contracted vertex, -1 for interior
  std::vector<Vertex> branch_vertex;       // contracted vertex -> vertex
  std::vector<Chain> chains;
  std::vector<int32_t> chain_of;           // interior vertex -> its chain
  std::vector<int32_t> pos_in_chain;       // interior vertex -> index in its chain's edges of the edge into it
  std::vector<double> along_chain;         // interior vertex -> cost from its chain's start to it
  BoostGraph contracted;                   // EdgeProps::index = chain index

  void Contract();

  struct MaskStorage {
    std::vector<char> edges, vertices;
    bool any_edges = false, any_vertices = false;
  };
  MaskStorage MakeMask(const PlanMask& mask) const {
    MaskStorage s;
    if (!mask.blocked_edges.empty()) {
      std::unordered_map<int64_t, int32_t> index;
      for (size_t i = 0; i < edges.size(); ++i) index[edges[i].id.value] = int32_t(i);
      s.edges.assign(edges.size(), 0);
      for (const auto& e : mask.blocked_edges) {
        auto it = index.find(e.value);
        if (it != index.end()) s.edges[size_t(it->second)] = 1, s.any_edges = true;
      }
    }
    if (!mask.blocked_keys.empty()) {
      s.vertices.assign(nodes.size(), 0);
      for (const auto& k : mask.blocked_keys) {
        auto it = vertex_of.find(k.value);
        if (it != vertex_of.end()) s.vertices[it->second] = 1, s.any_vertices = true;
      }
    }
    return s;
  }
};

void MapGraph::Impl::Contract() {
  const size_t n = boost::num_vertices(g);
  std::vector<int32_t> in_deg(n, 0), out_deg(n, 0), in_seq(n, 0), out_seq(n, 0);
  std::vector<int32_t> out_edge(n, -1);  // the single out-edge of an interior vertex
  for (size_t i = 0; i < edges.size(); ++i) {
    const Vertex a = vertex_of.at(edges[i].from.value), b = vertex_of.at(edges[i].to.value);
    ++out_deg[a];
    ++in_deg[b];
    if (edges[i].kind == EdgeKind::kSequence) ++out_seq[a], ++in_seq[b];
    out_edge[a] = int32_t(i);
  }
  std::vector<char> interior(n, 0);
  for (size_t v = 0; v < n; ++v) interior[v] = in_deg[v] == 1 && out_deg[v] == 1 && in_seq[v] == 1 && out_seq[v] == 1;
  branch_of.assign(n, -1);
  chain_of.assign(n, -1);
  pos_in_chain.assign(n, -1);
  along_chain.assign(n, 0.0);
  std::vector<std::vector<int32_t>> out_of(n);
  for (size_t i = 0; i < edges.size(); ++i) out_of[vertex_of.at(edges[i].from.value)].push_back(int32_t(i));
  auto make_branch = [&](Vertex v) {
    branch_of[v] = int32_t(branch_vertex.size());
    branch_vertex.push_back(v);
  };
  auto chains_from = [&](Vertex b) {
    for (const int32_t first : out_of[b]) {
      Chain c;
      c.from = b;
      int32_t e = first;
      for (;;) {
        c.edges.push_back(e);
        c.cost += edges[size_t(e)].cost;
        const Vertex v = vertex_of.at(edges[size_t(e)].to.value);
        if (!interior[v]) {
          c.to = v;
          break;
        }
        chain_of[v] = int32_t(chains.size());
        pos_in_chain[v] = int32_t(c.edges.size()) - 1;
        along_chain[v] = c.cost;
        e = out_edge[v];
      }
      chains.push_back(std::move(c));
    }
  };
  for (size_t v = 0; v < n; ++v) {
    if (!interior[v]) make_branch(Vertex(v));
  }
  for (const Vertex b : std::vector<Vertex>(branch_vertex)) chains_from(b);
  // A cycle of interior vertices only (no way in or out) has no branch: one of its vertices
  // becomes one.
  for (size_t v = 0; v < n; ++v) {
    if (interior[v] && chain_of[v] < 0) {
      interior[v] = 0;
      make_branch(Vertex(v));
      chains_from(Vertex(v));
    }
  }
  contracted = BoostGraph(branch_vertex.size());
  for (size_t i = 0; i < branch_vertex.size(); ++i) contracted[Vertex(i)] = g[branch_vertex[i]];
  for (size_t c = 0; c < chains.size(); ++c) {
    boost::add_edge(Vertex(branch_of[chains[c].from]), Vertex(branch_of[chains[c].to]),
                    EdgeProps{chains[c].cost, int32_t(c)}, contracted);
  }
}

MapGraph::MapGraph(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MapGraph::MapGraph(MapGraph&&) noexcept = default;
MapGraph& MapGraph::operator=(MapGraph&&) noexcept = default;
MapGraph::~MapGraph() = default;

StatusOr<MapGraph> MapGraph::Build(std::vector<GraphNode> nodes, std::vector<GraphEdge> edges) {
  auto impl = std::make_unique<Impl>();
  impl->g = BoostGraph(nodes.size());
  impl->vertex_of.reserve(nodes.size());
  std::map<std::string, int32_t> family_index;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const auto& n = nodes[i];
    if (!impl->vertex_of.emplace(n.key.value, Vertex(i)).second) {
      return InvalidArgument("graph: key image " + std::to_string(n.key.value) + " is listed twice");
    }
    auto [it, added] = family_index.emplace(n.family, int32_t(impl->families.size()));
    if (added) impl->families.push_back(n.family);
    impl->g[Vertex(i)] = {n.key.value, it->second};
  }
  for (size_t i = 0; i < edges.size(); ++i) {
    const auto& e = edges[i];
    auto a = impl->vertex_of.find(e.from.value), b = impl->vertex_of.find(e.to.value);
    if (a == impl->vertex_of.end() || b == impl->vertex_of.end()) {
      return InvalidArgument("graph: edge " + std::to_string(e.id.value) + " names a key image that is not in the map");
    }
    if (a->second == b->second) {
      return InvalidArgument("graph: edge " + std::to_string(e.id.value) + " joins a key image to itself");
    }
    if (!std::isfinite(e.cost) || e.cost < 0) {
      return InvalidArgument("graph: edge " + std::to_string(e.id.value) + " has a cost that is negative or not finite");
    }
    boost::add_edge(a->second, b->second, EdgeProps{e.cost, int32_t(i)}, impl->g);
  }
  impl->nodes = std::move(nodes);
  impl->edges = std::move(edges);
  impl->Contract();
  return MapGraph(std::move(impl));
}

StatusOr<MapGraph> MapGraph::Load(MapStore& store) {
  VMAP_ASSIGN_OR_RETURN(const auto keys, store.ListKeyNodes());
  VMAP_ASSIGN_OR_RETURN(const auto stored, store.ListEdges());
  std::vector<GraphNode> nodes;
  nodes.reserve(keys.size());
  for (const auto& k : keys) nodes.push_back({k.id, k.sequence, k.key_index, k.family});
  std::vector<GraphEdge> edges;
  edges.reserve(stored.size());
  for (const auto& e : stored) {
    VMAP_ASSIGN_OR_RETURN(const EdgeKind kind, ParseEdgeKind(e.kind));
    edges.push_back({e.id, e.from, e.to, kind, e.cost});
  }
  auto graph = Build(std::move(nodes), std::move(edges));
  if (!graph.ok()) return graph.status().WithContext(store.path().string());
  VMAP_ASSIGN_OR_RETURN(const auto sequences, store.ListSequences());
  std::vector<std::pair<SequenceId, std::string>> names;
  for (const auto& q : sequences) names.emplace_back(q.id, q.name);
  graph->SetSequenceNames(std::move(names));
  VMAP_ASSIGN_OR_RETURN(const auto places, store.ListPlaces());
  std::vector<std::pair<std::string, KeyId>> p;
  for (const auto& r : places) p.emplace_back(r.name, r.key);
  graph->SetPlaces(std::move(p));
  return graph;
}

const std::vector<GraphNode>& MapGraph::nodes() const { return impl_->nodes; }
const std::vector<GraphEdge>& MapGraph::edges() const { return impl_->edges; }

const GraphNode* MapGraph::Find(KeyId key) const {
  auto it = impl_->vertex_of.find(key.value);
  return it == impl_->vertex_of.end() ? nullptr : &impl_->nodes[it->second];
}

void MapGraph::SetSequenceNames(std::vector<std::pair<SequenceId, std::string>> names) {
  impl_->sequence_names.clear();
  for (auto& [id, name] : names) impl_->sequence_names[id.value] = std::move(name);
  impl_->by_sequence_index.clear();
  for (const auto& n : impl_->nodes) {
    auto it = impl_->sequence_names.find(n.sequence.value);
    if (it != impl_->sequence_names.end()) impl_->by_sequence_index[it->second][n.key_index] = n.key;
  }
}

void MapGraph::SetPlaces(std::vector<std::pair<std::string, KeyId>> places) {
  impl_->places.clear();
  for (auto& [name, key] : places) impl_->places[std::move(name)] = key;
}

const std::string& MapGraph::SequenceName(SequenceId sequence) const {
  static const std::string kNone;
  auto it = impl_->sequence_names.find(sequence.value);
  return it == impl_->sequence_names.end() ? kNone : it->second;
}

std::string MapGraph::NameOf(KeyId key) const {
  const GraphNode* n = Find(key);
  if (!n) return "key " + std::to_string(key.value);
  const std::string& seq = SequenceName(n->sequence);
  if (seq.empty()) return "key " + std::to_string(key.value);
  return seq + ":" + std::to_string(n->key_index);
}

std::vector<std::string> MapGraph::PlacesAt(KeyId key) const {
  std::vector<std::string> out;
  for (const auto& [name, k] : impl_->places) {
    if (k == key) out.push_back(name);
  }
  return out;
}

namespace {

std::optional<int64_t> ParseInt(std::string_view s) {
  if (s.empty() || s.size() > 18) return std::nullopt;
  int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  return v;
}

}  // namespace

StatusOr<KeyId> MapGraph::Resolve(std::string_view name) const {
  const std::string n(name);
  if (n.empty()) return InvalidArgument("an empty node name (give a place, SEQUENCE:INDEX or a key id)");
  if (auto it = impl_->places.find(n); it != impl_->places.end()) {
    if (!Find(it->second)) return NotFound("place '" + n + "' names a key image that is not in the map");
    return it->second;
  }
  const size_t colon = n.rfind(':');
  if (colon != std::string::npos) {
    const std::string seq = n.substr(0, colon);
    const std::string_view index_text = std::string_view(n).substr(colon + 1);
    auto index = ParseInt(index_text);
    auto it = impl_->by_sequence_index.find(seq);
    if (it == impl_->by_sequence_index.end()) {
      bool known = false;
      for (const auto& [id, s] : impl_->sequence_names) known = known || s == seq;
      if (!known) return NotFound("no teach run named '" + seq + "' (node '" + n + "')");
      return NotFound("teach run '" + seq + "' has no key images (run mapctl select-keys)");
    }
    // SEQUENCE:-1 is the run's last key image, -2 the one before, ...
    if (!index && index_text.size() > 1 && index_text[0] == '-') {
      if (const auto back = ParseInt(index_text.substr(1)); back && *back >= 1) {
        index = int64_t(it->second.size()) - *back;
      }
    }
    if (!index) return InvalidArgument("node '" + n + "': the part after ':' must be a key index (or -1 for the last)");
    auto k = it->second.find(*index);
    if (k == it->second.end()) {
      return NotFound("teach run '" + seq + "' has key images 0-" + std::to_string(it->second.size() - 1) +
                      ", not " + std::to_string(*index));
    }
    return k->second;
  }
  const auto id = ParseInt(n[0] == '#' ? std::string_view(n).substr(1) : std::string_view(n));
  if (id) {
    if (!Find(KeyId{*id})) return NotFound("no key image with id " + std::to_string(*id));
    return KeyId{*id};
  }
  return NotFound("no place named '" + n + "' (a node is a place, SEQUENCE:INDEX or a key id)");
}

Status MapGraph::NoPath(KeyId from, KeyId to, const PlanMask& mask) const {
  std::string reach;
  for (const SequenceId q : ReachableSequences(from, mask)) {
    reach += (reach.empty() ? "" : ", ") + (SequenceName(q).empty() ? "#" + std::to_string(q.value) : SequenceName(q));
  }
  return NotFound("no path from " + NameOf(from) + " to " + NameOf(to) +
                  " (edges are directed: a run taught one way is no path the other way); the teach runs "
                  "reachable from " + NameOf(from) + " are: " + reach);
}

StatusOr<GraphPath> MapGraph::ContractedPath(KeyId from, KeyId to) const {
  const auto& I = *impl_;
  const Vertex s = I.vertex_of.at(from.value), t = I.vertex_of.at(to.value);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Leaving s: from an interior vertex, only along its chain to the chain's end branch.
  Vertex src = s;
  double off_s = 0.0;
  if (I.branch_of[s] < 0) {
    const auto& c = I.chains[size_t(I.chain_of[s])];
    src = c.to;
    off_s = c.cost - I.along_chain[s];
  }
  // Reaching t: into an interior vertex, only along its chain from the chain's start branch.
  Vertex tgt = t;
  double off_t = 0.0;
  if (I.branch_of[t] < 0) {
    tgt = I.chains[size_t(I.chain_of[t])].from;
    off_t = I.along_chain[t];
  }
  // Both on one chain, t after s: along it, without leaving.
  double direct = kInf;
  if (I.branch_of[s] < 0 && I.branch_of[t] < 0 && I.chain_of[s] == I.chain_of[t] && I.along_chain[t] > I.along_chain[s]) {
    direct = I.along_chain[t] - I.along_chain[s];
  }
  const int32_t family = I.g[s].family;
  struct FamilyOnly {
    const BoostGraph* g = nullptr;
    int32_t family = 0;
    bool operator()(const BoostEdge& e) const { return (*g)[boost::target(e, *g)].family == family; }
    bool operator()(const Vertex& v) const { return (*g)[v].family == family; }
  };
  const FamilyOnly pred_family{&I.contracted, family};
  boost::filtered_graph<BoostGraph, FamilyOnly, FamilyOnly> fg(I.contracted, pred_family, pred_family);
  std::vector<double> dist;
  std::vector<Vertex> pred;
  const Vertex cs = Vertex(I.branch_of[src]), ct = Vertex(I.branch_of[tgt]);
  DijkstraUntil(fg, I.contracted, cs, ct, &dist, &pred);
  const double via = dist[ct] < kInf ? off_s + dist[ct] + off_t : kInf;
  if (!(std::min(direct, via) < kInf)) return NoPath(from, to, {});
  // The original edges of the path, in order.
  std::vector<int32_t> path_edges;
  if (direct <= via) {
    const auto& c = I.chains[size_t(I.chain_of[s])];
    for (int32_t i = I.pos_in_chain[s] + 1; i <= I.pos_in_chain[t]; ++i) path_edges.push_back(c.edges[size_t(i)]);
  } else {
    if (I.branch_of[s] < 0) {
      const auto& c = I.chains[size_t(I.chain_of[s])];
      for (size_t i = size_t(I.pos_in_chain[s]) + 1; i < c.edges.size(); ++i) path_edges.push_back(c.edges[i]);
    }
    std::vector<Vertex> vs;
    for (Vertex v = ct; v != cs; v = pred[v]) vs.push_back(v);
    vs.push_back(cs);
    std::reverse(vs.begin(), vs.end());
    for (size_t i = 1; i < vs.size(); ++i) {
      // The cheapest chain between the two branches (parallel chains may join them).
      int32_t best = -1;
      for (auto [e, end] = boost::out_edges(vs[i - 1], fg); e != end; ++e) {
        if (boost::target(*e, fg) != vs[i]) continue;
        const int32_t c = I.contracted[*e].index;
        if (best < 0 || I.chains[size_t(c)].cost < I.chains[size_t(best)].cost) best = c;
      }
      const auto& c = I.chains[size_t(best)];
      path_edges.insert(path_edges.end(), c.edges.begin(), c.edges.end());
    }
    if (I.branch_of[t] < 0) {
      const auto& c = I.chains[size_t(I.chain_of[t])];
      for (int32_t i = 0; i <= I.pos_in_chain[t]; ++i) path_edges.push_back(c.edges[size_t(i)]);
    }
  }
  GraphPath path;
  path.keys.push_back(from);
  for (const int32_t e : path_edges) {
    path.edges.push_back(I.edges[size_t(e)]);
    path.keys.push_back(I.edges[size_t(e)].to);
    path.cost_m += I.edges[size_t(e)].cost;
  }
  return path;
}

StatusOr<GraphPath> MapGraph::ShortestPath(KeyId from, KeyId to, const PlanMask& mask) const {
  const auto& I = *impl_;
  auto fa = I.vertex_of.find(from.value), ta = I.vertex_of.find(to.value);
  if (fa == I.vertex_of.end()) return InvalidArgument("key image " + std::to_string(from.value) + " is not in the graph");
  if (ta == I.vertex_of.end()) return InvalidArgument("key image " + std::to_string(to.value) + " is not in the graph");
  const Vertex s = fa->second, t = ta->second;
  if (I.g[s].family != I.g[t].family) {
    return InvalidArgument(NameOf(from) + " is a " + I.families[size_t(I.g[s].family)] + " key image and " + NameOf(to) +
                           " a " + I.families[size_t(I.g[t].family)] + " one: a route keeps one feature family");
  }
  if (mask.blocked_edges.empty() && mask.blocked_keys.empty() && s != t) return ContractedPath(from, to);
  const auto storage = I.MakeMask(mask);
  Impl::Mask m{&I, I.g[s].family, storage.any_edges ? &storage.edges : nullptr,
               storage.any_vertices ? &storage.vertices : nullptr};
  if (m.blocked_vertices && ((*m.blocked_vertices)[s] || (*m.blocked_vertices)[t])) return NoPath(from, to, mask);
  GraphPath path;
  if (s == t) {
    path.keys = {from};
    return path;
  }
  Impl::EdgeAllowed ea{&m};
  Impl::VertexAllowed va{&m};
  boost::filtered_graph<BoostGraph, Impl::EdgeAllowed, Impl::VertexAllowed> fg(I.g, ea, va);
  std::vector<double> dist;
  std::vector<Vertex> pred;
  DijkstraUntil(fg, I.g, s, t, &dist, &pred);
  if (!(dist[t] < std::numeric_limits<double>::infinity())) return NoPath(from, to, mask);
  // Walk back from the goal; between two vertices take the cheapest allowed edge (parallel edges
  // of two kinds may join them).
  std::vector<Vertex> vs;
  for (Vertex v = t; v != s; v = pred[v]) vs.push_back(v);
  vs.push_back(s);
  std::reverse(vs.begin(), vs.end());
  path.cost_m = dist[t];
  for (size_t i = 0; i < vs.size(); ++i) {
    path.keys.push_back(KeyId{I.g[vs[i]].key});
    if (i == 0) continue;
    const GraphEdge* best = nullptr;
    for (auto [e, end] = boost::out_edges(vs[i - 1], fg); e != end; ++e) {
      if (boost::target(*e, fg) != vs[i]) continue;
      const GraphEdge& ge = I.edges[size_t(I.g[*e].index)];
      if (!best || ge.cost < best->cost || (ge.cost == best->cost && ge.id < best->id)) best = &ge;
    }
    path.edges.push_back(*best);
  }
  return path;
}

StatusOr<GraphPath> MapGraph::PlanThrough(const std::vector<KeyId>& stops, const PlanMask& mask) const {
  if (stops.size() < 2) return InvalidArgument("a plan needs a start and a goal");
  GraphPath out;
  for (size_t i = 0; i + 1 < stops.size(); ++i) {
    VMAP_ASSIGN_OR_RETURN(GraphPath leg, ShortestPath(stops[i], stops[i + 1], mask));
    if (out.keys.empty()) out.keys.push_back(leg.keys.front());
    out.keys.insert(out.keys.end(), leg.keys.begin() + 1, leg.keys.end());
    out.edges.insert(out.edges.end(), leg.edges.begin(), leg.edges.end());
    out.cost_m += leg.cost_m;
  }
  return out;
}

std::vector<SequenceId> MapGraph::ReachableSequences(KeyId from, const PlanMask& mask) const {
  const auto& I = *impl_;
  std::vector<SequenceId> out;
  auto fa = I.vertex_of.find(from.value);
  if (fa == I.vertex_of.end()) return out;
  const auto storage = I.MakeMask(mask);
  Impl::Mask m{&I, I.g[fa->second].family, storage.any_edges ? &storage.edges : nullptr,
               storage.any_vertices ? &storage.vertices : nullptr};
  std::vector<char> seen(boost::num_vertices(I.g), 0);
  std::vector<Vertex> stack{fa->second};
  seen[fa->second] = 1;
  Impl::EdgeAllowed ea{&m};
  std::vector<int64_t> order;
  std::unordered_set<int64_t> have;
  while (!stack.empty()) {
    const Vertex u = stack.back();
    stack.pop_back();
    const int64_t q = I.nodes[u].sequence.value;
    if (have.insert(q).second) order.push_back(q);
    for (auto [e, end] = boost::out_edges(u, I.g); e != end; ++e) {
      const Vertex v = boost::target(*e, I.g);
      if (!seen[v] && ea(*e)) {
        seen[v] = 1;
        stack.push_back(v);
      }
    }
  }
  for (int64_t q : order) out.push_back(SequenceId{q});
  std::sort(out.begin() + 1, out.end());
  return out;
}

}  // namespace vmap
