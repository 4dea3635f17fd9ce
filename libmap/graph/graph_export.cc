#include "libmap/graph/graph_export.h"

#include <graphviz/cgraph.h>
#include <graphviz/gvc.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include "libmap/core/files.h"
#include "libmap/graph/graph.h"
#include "libmap/store/map_store.h"

namespace vmap {

namespace {

// Colours of the runs, in turn (a qualitative palette readable on white).
constexpr const char* kRunColours[] = {"#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2",
                                       "#7f7f7f", "#bcbd22", "#17becf", "#ff7f0e", "#393b79"};

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

struct Xf {  // a planar rigid transform: world_from_run
  double x = 0, y = 0, th = 0;
  Pose2 Apply(const Pose2& p) const {
    const double c = std::cos(th), sn = std::sin(th);
    return {x + c * p.x - sn * p.y, y + sn * p.x + c * p.y, p.theta + th};
  }
};

// Where to draw each key image: its run's odometry, each run placed by the junctions it shares
// with a run placed already (the two key images of a junction see one place), the runs of
// separate components side by side. Empty when a drawn run has no odometry.
std::map<int64_t, std::pair<double, double>> GeometricLayout(
    MapStore& store, const std::map<int64_t, std::vector<const GraphNode*>>& runs,
    const std::vector<LinkRecord>& links, const MapGraph& graph) {
  std::map<int64_t, std::map<int64_t, Pose2>> odom;  // run -> key -> pose
  for (const auto& [seq, nodes] : runs) {
    auto keys = store.ListKeyImages(SequenceId{seq});
    if (!keys.ok()) return {};
    for (const auto& k : *keys) {
      if (!k.odometry) return {};
      odom[seq][k.id.value] = *k.odometry;
    }
  }
  // Junctions between runs, best evidence first.
  std::vector<const LinkRecord*> joins;
  for (const auto& l : links) {
    if (l.edge.kind == "sequence") continue;
    const GraphNode* a = graph.Find(l.edge.from);
    const GraphNode* b = graph.Find(l.edge.to);
    if (a && b && a->sequence != b->sequence && runs.count(a->sequence.value) && runs.count(b->sequence.value)) {
      joins.push_back(&l);
    }
  }
  std::stable_sort(joins.begin(), joins.end(), [](const LinkRecord* x, const LinkRecord* y) {
    const double sx = x->evidence ? x->evidence->score : 0, sy = y->evidence ? y->evidence->score : 0;
    return sx > sy;
  });
  std::map<int64_t, Xf> placed;
  std::map<int64_t, std::pair<double, double>> pos;
  double next_x = 0.0;  // where the next component starts, metres
  for (const auto& [root, nodes] : runs) {
    if (placed.count(root)) continue;
    std::vector<int64_t> component{root};
    placed[root] = Xf{};
    for (bool grew = true; grew;) {
      grew = false;
      for (const LinkRecord* l : joins) {
        const GraphNode* a = graph.Find(l->edge.from);
        const GraphNode* b = graph.Find(l->edge.to);
        for (const auto& [x, y] : {std::pair{a, b}, {b, a}}) {
          if (!placed.count(x->sequence.value) || placed.count(y->sequence.value)) continue;
          // y's key image is where x's is: world_from_y = world_from_x * x_pose * inverse(y_pose).
          const Pose2 wx = placed[x->sequence.value].Apply(odom[x->sequence.value][x->key.value]);
          const Pose2 py = odom[y->sequence.value][y->key.value];
          Xf t;
          t.th = wx.theta - py.theta;
          const double c = std::cos(t.th), sn = std::sin(t.th);
          t.x = wx.x - (c * py.x - sn * py.y);
          t.y = wx.y - (sn * py.x + c * py.y);
          placed[y->sequence.value] = t;
          component.push_back(y->sequence.value);
          grew = true;
        }
      }
    }
    double lo_x = 1e18, hi_x = -1e18;
    std::map<int64_t, Pose2> world;
    for (const int64_t q : component) {
      for (const auto& [key, p] : odom[q]) {
        world[key] = placed[q].Apply(p);
        lo_x = std::min(lo_x, world[key].x);
        hi_x = std::max(hi_x, world[key].x);
      }
    }
    for (const auto& [key, p] : world) pos[key] = {p.x - lo_x + next_x, p.y};
    next_x += (hi_x - lo_x) + 3.0;
  }
  return pos;
}

}  // namespace

StatusOr<std::string> GraphToDot(const GraphExportOptions& o, GraphExportResult* counts) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path));
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  VMAP_ASSIGN_OR_RETURN(const auto links, store->ListLinks());
  std::set<std::pair<int64_t, int64_t>> route_edges;
  std::set<int64_t> route_keys;
  if (!o.route.empty()) {
    VMAP_ASSIGN_OR_RETURN(const auto route, store->FindRoute(o.route));
    if (!route) return NotFound(o.map_path.string() + ": no route named '" + o.route + "'");
    for (size_t i = 0; i < route->keys.size(); ++i) {
      route_keys.insert(route->keys[i].value);
      if (i > 0) route_edges.insert({route->keys[i - 1].value, route->keys[i].value});
    }
  }
  GraphExportResult c;
  std::ostringstream dot;
  // One group per run, in key order.
  std::map<int64_t, std::vector<const GraphNode*>> runs;
  for (const auto& n : graph.nodes()) {
    if (!o.family.empty() && n.family != o.family) continue;
    runs[n.sequence.value].push_back(&n);
  }
  // With odometry, key images are drawn where the runs put them (Graphviz only routes the edges);
  // without, each run is a row laid out by `dot`.
  const auto layout = GeometricLayout(*store, runs, links, graph);
  const bool geometric = !layout.empty();
  constexpr double kPointsPerMetre = 80.0;
  dot << "digraph vmap {\n"
      << "  graph [" << (geometric ? "layout=nop, splines=line, outputorder=edgesfirst" : "rankdir=LR")
      << ", fontname=\"Helvetica\", fontsize=12, labelloc=t, label="
      << Quote(o.map_path.filename().string() + (o.route.empty() ? "" : ", route " + o.route)) << "];\n"
      << "  node [shape=circle, width=0.3, fixedsize=true, fontsize=8, fontname=\"Helvetica\", style=filled, "
         "fillcolor=white];\n"
      << "  edge [arrowsize=0.5];\n";
  std::map<int64_t, std::string> colour;
  size_t run_no = 0;
  for (auto& [seq, nodes] : runs) {
    std::sort(nodes.begin(), nodes.end(), [](const GraphNode* a, const GraphNode* b) { return a->key_index < b->key_index; });
    const std::string col = kRunColours[run_no++ % (sizeof kRunColours / sizeof kRunColours[0])];
    colour[seq] = col;
    const std::string name = graph.SequenceName(SequenceId{seq});
    const std::string title = name + " (" + nodes.front()->family + ", " + std::to_string(nodes.size()) + " key images)";
    if (geometric) {
      // The run's name beside its first key image.
      const auto& p0 = layout.at(nodes.front()->key.value);
      char at[64];
      std::snprintf(at, sizeof at, "%.1f,%.1f!", p0.first * kPointsPerMetre, p0.second * kPointsPerMetre - 18);
      dot << "  " << Quote("run_" + std::to_string(seq)) << " [shape=plaintext, fixedsize=false, fontsize=10, style=\"\", "
          << "fontcolor=" << Quote(col) << ", label=" << Quote(title) << ", pos=" << Quote(at) << "];\n";
    }
    dot << "  subgraph " << Quote("cluster_" + std::to_string(seq)) << " {\n"
        << "    label=" << Quote(title) << "; color=" << Quote(col) << "; fontcolor=" << Quote(col) << ";\n";
    for (const GraphNode* n : nodes) {
      const auto places = graph.PlacesAt(n->key);
      std::string label = std::to_string(n->key_index);
      std::string attrs = "color=" + Quote(col);
      if (!places.empty()) {
        std::string p;
        for (const auto& s : places) p += (p.empty() ? "" : ", ") + s;
        label = p + "\\n" + name + ":" + std::to_string(n->key_index);
        attrs += ", shape=box, fixedsize=false, penwidth=2, fontsize=10";
      }
      if (route_keys.count(n->key.value)) attrs += ", fillcolor=\"#ffd54f\"";
      if (geometric) {
        const auto& p = layout.at(n->key.value);
        char at[64];
        std::snprintf(at, sizeof at, "%.1f,%.1f!", p.first * kPointsPerMetre, p.second * kPointsPerMetre);
        attrs += std::string(", pos=") + Quote(at);
      }
      dot << "    k" << n->key.value << " [label=" << Quote(label) << ", tooltip=" << Quote(graph.NameOf(n->key))
          << ", " << attrs << "];\n";
      ++c.nodes;
    }
    dot << "  }\n";
  }
  for (const auto& l : links) {
    const GraphNode* a = graph.Find(l.edge.from);
    const GraphNode* b = graph.Find(l.edge.to);
    if (!a || !b || !runs.count(a->sequence.value) || !runs.count(b->sequence.value)) continue;
    if (!o.family.empty() && a->family != o.family) continue;
    std::string attrs;
    char buf[160];
    if (l.edge.kind == "sequence") {
      attrs = "color=" + Quote(colour[a->sequence.value]);
    } else {
      const bool junction = l.edge.kind == "junction";
      if (junction) ++c.junctions;
      std::string label;
      if (l.evidence) {
        std::snprintf(buf, sizeof buf, "%s %lld/%lld, %lld pairs, %.2f m", l.evidence->role.c_str(),
                      static_cast<long long>(l.evidence->inliers), static_cast<long long>(l.evidence->matches),
                      static_cast<long long>(l.evidence->consistent_pairs), l.edge.cost);
        label = buf;
      }
      attrs = std::string("color=") + (junction ? "\"#d62728\"" : "\"#1565c0\"") + ", penwidth=2, style=" +
              (junction ? "bold" : "dashed") + ", constraint=false, fontsize=7, fontcolor=" +
              (junction ? "\"#d62728\"" : "\"#1565c0\"") + ", label=" + Quote(label);
    }
    if (route_edges.count({l.edge.from.value, l.edge.to.value})) attrs += ", penwidth=5, color=\"#ff8f00\"";
    dot << "  k" << l.edge.from.value << " -> k" << l.edge.to.value << " [" << attrs << "];\n";
    ++c.edges;
  }
  dot << "}\n";
  c.route_keys = int64_t(route_keys.size());
  if (counts) *counts = c;
  return dot.str();
}

namespace {

// Graphviz's context is not thread-safe; one render at a time.
std::mutex& GvcMutex() {
  static std::mutex mu;
  return mu;
}

// Renders with the layout the graph names ("nop": positions given) or "dot".
StatusOr<std::string> RenderSvg(const std::string& dot, const std::string& what) {
  std::lock_guard<std::mutex> lock(GvcMutex());
  GVC_t* gvc = gvContext();
  if (!gvc) return Internal("Graphviz: cannot create a context");
  Agraph_t* g = agmemread(dot.c_str());
  if (!g) {
    gvFreeContext(gvc);
    return Internal(what + ": Graphviz could not read the generated graph");
  }
  std::string out;
  const char* engine = agget(g, const_cast<char*>("layout"));
  if (gvLayout(gvc, g, engine && *engine ? engine : "dot") == 0) {
    char* data = nullptr;
    unsigned int length = 0;
    if (gvRenderData(gvc, g, "svg", &data, &length) == 0 && data) out.assign(data, length);
    if (data) gvFreeRenderData(data);
    gvFreeLayout(gvc, g);
  }
  agclose(g);
  gvFreeContext(gvc);
  if (out.empty()) return Internal(what + ": Graphviz could not lay out or render the graph");
  return out;
}

}  // namespace

StatusOr<GraphExportResult> RunExportGraph(const GraphExportOptions& o) {
  const std::string ext = o.output.extension().string();
  if (ext != ".svg" && ext != ".dot") {
    return InvalidArgument(o.output.string() + ": the graph is written as .svg or .dot");
  }
  GraphExportResult r;
  VMAP_ASSIGN_OR_RETURN(const std::string dot, GraphToDot(o, &r));
  r.format = ext.substr(1);
  if (ext == ".dot") {
    VMAP_RETURN_IF_ERROR(WriteFileAtomic(o.output, dot));
  } else {
    VMAP_ASSIGN_OR_RETURN(const std::string svg, RenderSvg(dot, o.output.string()));
    VMAP_RETURN_IF_ERROR(WriteFileAtomic(o.output, svg));
  }
  return r;
}

}  // namespace vmap
