#include "libmap/graph/graph_ops.h"

#include <cstdio>
#include <map>
#include <sstream>

namespace vmap {

Status PlanOptions::Validate() const {
  if (from.empty()) return InvalidArgument("plan needs --from");
  if (to.empty()) return InvalidArgument("plan needs --to");
  return Status::Ok();
}

namespace {

// The steps and crossings of a key sequence; length = the cheapest edge between each pair.
void DescribeKeys(const MapGraph& graph, const std::vector<KeyId>& keys, std::vector<RouteStep>* steps,
                  std::vector<RouteCrossing>* crossings, double* length, bool* joined) {
  std::map<std::pair<int64_t, int64_t>, const GraphEdge*> cheapest;
  for (const auto& e : graph.edges()) {
    auto& c = cheapest[{e.from.value, e.to.value}];
    if (!c || e.cost < c->cost || (e.cost == c->cost && e.kind < c->kind)) c = &e;
  }
  *length = 0.0;
  *joined = true;
  for (size_t i = 0; i < keys.size(); ++i) {
    steps->push_back({keys[i], graph.NameOf(keys[i]), graph.PlacesAt(keys[i])});
    if (i == 0) continue;
    auto it = cheapest.find({keys[i - 1].value, keys[i].value});
    if (it == cheapest.end()) {
      *joined = false;
      continue;
    }
    *length += it->second->cost;
    if (it->second->kind != EdgeKind::kSequence) {
      crossings->push_back({i - 1, graph.NameOf(keys[i - 1]), graph.NameOf(keys[i]), EdgeKindName(it->second->kind),
                            it->second->cost});
    }
  }
}

bool LooksLikeNode(const std::string& name) {
  if (name.empty() || name.find(':') != std::string::npos || name[0] == '#') return true;
  return name.find_first_not_of("0123456789") == std::string::npos;
}

}  // namespace

StatusOr<PlanResult> RunPlan(const PlanOptions& o) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path));
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  std::vector<std::string> names{o.from};
  names.insert(names.end(), o.via.begin(), o.via.end());
  names.push_back(o.to);
  std::vector<KeyId> stops;
  for (const auto& n : names) {
    auto k = graph.Resolve(n);
    if (!k.ok()) return k.status().WithContext(store->path().string());
    stops.push_back(*k);
  }
  auto path = graph.PlanThrough(stops);
  if (!path.ok()) return path.status().WithContext(store->path().string());
  PlanResult r;
  r.from = o.from;
  r.to = o.to;
  r.via = o.via;
  r.family = graph.Find(stops.front())->family;
  r.cost_m = path->cost_m;
  double length = 0;
  bool joined = true;
  DescribeKeys(graph, path->keys, &r.keys, &r.junctions, &length, &joined);
  // The crossings of the path as planned (DescribeKeys finds the cheapest edge per pair, which is
  // the one Dijkstra took).
  VMAP_ASSIGN_OR_RETURN(r.graph_revision, store->GraphRevision());
  if (!o.save.empty()) {
    VMAP_ASSIGN_OR_RETURN(const auto existing, store->FindRoute(o.save));
    if (existing && !o.replace) {
      return InvalidArgument(store->path().string() + ": a route named '" + o.save +
                             "' exists already (--replace to replace it, or mapctl route delete)");
    }
    if (path->keys.size() < 2) return InvalidArgument("the start is the goal: a route needs two key images");
    RouteRecord route;
    route.name = o.save;
    route.family = r.family;
    route.keys = path->keys;
    route.planned = PlannedRouteInfo{o.from, o.to, o.via, path->cost_m, r.graph_revision};
    VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
    VMAP_RETURN_IF_ERROR(store->PutRoute(route).status());
    VMAP_RETURN_IF_ERROR(txn->Commit());
    r.saved = o.save;
  }
  return r;
}

namespace {

nlohmann::json StepsToJson(const std::vector<RouteStep>& steps) {
  nlohmann::json keys = nlohmann::json::array();
  for (const auto& k : steps) keys.push_back({{"key", k.key.value}, {"name", k.name}, {"places", k.places}});
  return keys;
}

nlohmann::json CrossingsToJson(const std::vector<RouteCrossing>& crossings) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& c : crossings) {
    j.push_back({{"index", c.index}, {"from", c.from}, {"to", c.to}, {"kind", c.kind}, {"cost", c.cost}});
  }
  return j;
}

}  // namespace

nlohmann::json PlanToJson(const PlanResult& p) {
  return {{"ok", true},           {"from", p.from},   {"to", p.to},
          {"via", p.via},         {"family", p.family}, {"cost_m", p.cost_m},
          {"keys", StepsToJson(p.keys)}, {"junctions", CrossingsToJson(p.junctions)},
          {"saved", p.saved.empty() ? nlohmann::json(nullptr) : nlohmann::json(p.saved)}};
}

std::string PlanToText(const PlanResult& p) {
  std::ostringstream out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "path from %s to %s: %zu key images, %.2f m, %zu junction%s (%s)\n", p.from.c_str(),
                p.to.c_str(), p.keys.size(), p.cost_m, p.junctions.size(), p.junctions.size() == 1 ? "" : "s",
                p.family.c_str());
  out << buf;
  // The key images run by run: "hall:3..hall:12, then corridor:5..corridor:20".
  size_t run_start = 0;
  size_t next_crossing = 0;
  for (size_t i = 0; i < p.keys.size(); ++i) {
    const bool crossing_here = next_crossing < p.junctions.size() && p.junctions[next_crossing].index == i;
    if (crossing_here || i + 1 == p.keys.size()) {
      out << "  " << p.keys[run_start].name;
      if (i > run_start) out << " .. " << p.keys[i].name;
      out << "\n";
      if (crossing_here) {
        const auto& c = p.junctions[next_crossing];
        std::snprintf(buf, sizeof buf, "    %s %s -> %s (%.2f m)\n", c.kind.c_str(), c.from.c_str(), c.to.c_str(), c.cost);
        out << buf;
        ++next_crossing;
      }
      run_start = i + 1;
    }
  }
  for (const auto& k : p.keys) {
    for (const auto& place : k.places) out << "  place '" << place << "' at " << k.name << "\n";
  }
  if (!p.saved.empty()) out << "saved as route '" << p.saved << "'\n";
  return out.str();
}

StatusOr<PlaceInfo> RunPlaceSet(const std::filesystem::path& map, const std::string& name, const std::string& node) {
  if (LooksLikeNode(name)) {
    return InvalidArgument("place name '" + name + "' could be read as a node: a place name is not empty, has no ':', "
                           "does not start with '#' and is not a number");
  }
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map));
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  auto key = graph.Resolve(node);
  if (!key.ok()) return key.status().WithContext(map.string());
  VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
  VMAP_RETURN_IF_ERROR(store->PutPlace(name, *key));
  VMAP_RETURN_IF_ERROR(txn->Commit());
  return PlaceInfo{name, *key, graph.NameOf(*key), graph.Find(*key)->family};
}

StatusOr<std::vector<PlaceInfo>> RunPlaceList(const std::filesystem::path& map) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map));
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  VMAP_ASSIGN_OR_RETURN(const auto places, store->ListPlaces());
  std::vector<PlaceInfo> out;
  for (const auto& p : places) {
    const GraphNode* n = graph.Find(p.key);
    out.push_back({p.name, p.key, graph.NameOf(p.key), n ? n->family : ""});
  }
  return out;
}

Status RunPlaceDelete(const std::filesystem::path& map, const std::string& name) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map));
  VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
  VMAP_ASSIGN_OR_RETURN(const bool had, store->DeletePlace(name));
  if (!had) return NotFound(map.string() + ": no place named '" + name + "'");
  return txn->Commit();
}

namespace {

RouteInfo DescribeRoute(const MapGraph& graph, const RouteRecord& r, int64_t revision) {
  RouteInfo info;
  info.name = r.name;
  info.family = r.family;
  if (r.sequence) info.sequence = graph.SequenceName(*r.sequence);
  info.created_at = r.created_at;
  info.planned = r.planned;
  info.graph_changed = r.planned && r.planned->graph_revision != revision;
  DescribeKeys(graph, r.keys, &info.keys, &info.junctions, &info.length_m, &info.joined);
  return info;
}

}  // namespace

StatusOr<std::vector<RouteInfo>> RunRouteList(const std::filesystem::path& map) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map));
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  VMAP_ASSIGN_OR_RETURN(const auto routes, store->ListRoutes());
  VMAP_ASSIGN_OR_RETURN(const int64_t revision, store->GraphRevision());
  std::vector<RouteInfo> out;
  for (const auto& r : routes) out.push_back(DescribeRoute(graph, r, revision));
  return out;
}

StatusOr<RouteInfo> RunRouteShow(const std::filesystem::path& map, const std::string& name) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map));
  VMAP_ASSIGN_OR_RETURN(const auto route, store->FindRoute(name));
  if (!route) return NotFound(map.string() + ": no route named '" + name + "'");
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  VMAP_ASSIGN_OR_RETURN(const int64_t revision, store->GraphRevision());
  return DescribeRoute(graph, *route, revision);
}

Status RunRouteDelete(const std::filesystem::path& map, const std::string& name) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map));
  VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
  VMAP_ASSIGN_OR_RETURN(const bool had, store->DeleteRoute(name));
  if (!had) return NotFound(map.string() + ": no route named '" + name + "'");
  return txn->Commit();
}

Status RunRouteRename(const std::filesystem::path& map, const std::string& name, const std::string& new_name) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map));
  VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
  VMAP_ASSIGN_OR_RETURN(const bool had, store->RenameRoute(name, new_name));
  if (!had) return NotFound(map.string() + ": no route named '" + name + "'");
  return txn->Commit();
}

nlohmann::json RouteToJson(const RouteInfo& r, bool with_keys) {
  nlohmann::json j{{"name", r.name},
                   {"family", r.family},
                   {"sequence", r.sequence.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.sequence)},
                   {"created_at", r.created_at},
                   {"key_images", r.keys.size()},
                   {"length_m", r.length_m},
                   {"joined", r.joined},
                   {"junctions", CrossingsToJson(r.junctions)}};
  if (r.planned) {
    j["planned"] = {{"from", r.planned->from},     {"to", r.planned->to},
                    {"via", r.planned->via},       {"cost_m", r.planned->cost_m},
                    {"graph_revision", r.planned->graph_revision}, {"graph_changed", r.graph_changed}};
  } else {
    j["planned"] = nullptr;
  }
  if (with_keys) j["keys"] = StepsToJson(r.keys);
  return j;
}

}  // namespace vmap
