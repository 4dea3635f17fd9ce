// `mapctl export --graph`: the graph of a map drawn with Graphviz. Each teach run is a chain of
// key images in its own colour, junctions are bold red with their evidence, manual links blue,
// places are labelled boxes, and a route (taught or planned) can be drawn over it.
#pragma once

#include <filesystem>
#include <string>

#include "libmap/core/status.h"

namespace vmap {

struct GraphExportOptions {
  std::filesystem::path map_path;
  std::filesystem::path output;  // .svg (rendered by Graphviz's library, layout "dot") or .dot
  std::string route;             // draw this route over the graph ("" = none)
  std::string family;            // only this family's key images ("" = all)
};

struct GraphExportResult {
  int64_t nodes = 0, edges = 0, junctions = 0, route_keys = 0;
  std::string format;  // "svg" or "dot"
};

// The DOT text of the graph (also what the .svg is rendered from).
StatusOr<std::string> GraphToDot(const GraphExportOptions& options, GraphExportResult* counts = nullptr);
// Writes `output` (through a temporary file renamed at the end: a failure leaves no partial file).
// InvalidArgument for an extension other than .svg or .dot; NotFound for an unknown route.
StatusOr<GraphExportResult> RunExportGraph(const GraphExportOptions& options);

}  // namespace vmap
