// The graph commands of mapctl as typed functions: `plan` (routes through the graph), `place`
// (names for key images) and `route` (list, show, delete, rename). Each opens the map, does one
// thing, and writes in one transaction or not at all.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libmap/core/status.h"
#include "libmap/graph/graph.h"
#include "libmap/store/map_store.h"

namespace vmap {

struct PlanOptions {
  std::filesystem::path map_path;
  std::string from, to;            // nodes: place, SEQUENCE:INDEX or key id
  std::vector<std::string> via;    // stops in between, in order
  std::string save;                // store the path as a route of this name ("" = do not)
  bool replace = false;            // with save: replace a route of that name (else refused)
  Status Validate() const;
};

// One key image of a planned or stored route.
struct RouteStep {
  KeyId key;
  std::string name;                 // SEQUENCE:INDEX
  std::vector<std::string> places;  // place names of the key image
};

// A step across runs: edges[index] of the path.
struct RouteCrossing {
  size_t index = 0;                 // the route's key images index and index + 1
  std::string from, to;             // SEQUENCE:INDEX
  std::string kind;                 // "junction" or "manual"
  double cost = 0.0;
};

struct PlanResult {
  std::string from, to;             // as given
  std::vector<std::string> via;
  std::string family;
  double cost_m = 0.0;
  std::vector<RouteStep> keys;
  std::vector<RouteCrossing> junctions;
  std::string saved;                // the route written, "" when none
  int64_t graph_revision = 0;
};

// NotFound when a node is unknown or there is no path (naming the runs reachable from the
// start), InvalidArgument for nodes of two families or a route name in use; nothing is written
// then.
StatusOr<PlanResult> RunPlan(const PlanOptions& options);
// {"from", "to", "via", "family", "cost_m", "keys": [{"key", "name", "places"}], "junctions":
// [{"index", "from", "to", "kind", "cost"}], "saved"}
nlohmann::json PlanToJson(const PlanResult& plan);
std::string PlanToText(const PlanResult& plan);

// ---- places ----
struct PlaceInfo {
  std::string name;
  KeyId key;
  std::string node;  // SEQUENCE:INDEX
  std::string family;
};
// Names `node` as `name` (replacing a place of that name). InvalidArgument for a name that
// could be read as a node (empty, containing ':', or a number): places, SEQUENCE:INDEX and key
// ids share one namespace.
StatusOr<PlaceInfo> RunPlaceSet(const std::filesystem::path& map, const std::string& name, const std::string& node);
StatusOr<std::vector<PlaceInfo>> RunPlaceList(const std::filesystem::path& map);
// NotFound when there is no such place.
Status RunPlaceDelete(const std::filesystem::path& map, const std::string& name);

// ---- routes ----
struct RouteInfo {
  std::string name;
  std::string family;
  std::string sequence;   // the teach run it follows; "" for planned routes
  std::string created_at;
  std::optional<PlannedRouteInfo> planned;
  bool graph_changed = false;  // planned: the graph changed since (its revision differs)
  double length_m = 0.0;       // sum of the costs of the edges it uses
  bool joined = true;          // every consecutive pair is joined by an edge
  std::vector<RouteStep> keys;
  std::vector<RouteCrossing> junctions;
};
StatusOr<std::vector<RouteInfo>> RunRouteList(const std::filesystem::path& map);
StatusOr<RouteInfo> RunRouteShow(const std::filesystem::path& map, const std::string& name);
Status RunRouteDelete(const std::filesystem::path& map, const std::string& name);
Status RunRouteRename(const std::filesystem::path& map, const std::string& name, const std::string& new_name);
nlohmann::json RouteToJson(const RouteInfo& route, bool with_keys);

}  // namespace vmap
