// `navd plot`: a picture of a simulated repeat run, drawn from its RUN.json (`navd run --sim
// --report`, navsim::ToJson), to see a failure at a glance. Top: a plan view of the world (equal
// axis scale, a metres grid) with the taught path (the teach ground truth), the key images' true
// places, the driven true path coloured by the navigator's state (localized / lost), the key-image
// switches (where I_P moved on), the start, the end and the failure. Bottom: the lateral error
// over time against the family's goal (LateralGoalM), lost periods shaded, switches ticked.
// A title line names the world, route, family, law, the result and the lateral p95.
// A RUN.json of an older navd (no summary.taught_path or key_places) is drawn without them.
// Pure functions of the JSON; the files are written atomically (temporary name, then rename).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "libmap/core/status.h"

namespace vmap::navsim {

// Size of the picture, pixels (the SVG's width and height, the PNG's columns and rows).
constexpr int kRunPlotWidth = 1200;
constexpr int kRunPlotHeight = 900;

// Reads and parses a RUN.json and checks that it can be drawn. Errors name the file: NotFound or
// IoError when it cannot be read, InvalidArgument when it is not JSON or not a RUN.json (no
// "summary" object or "frames" array, a field of the wrong type).
StatusOr<nlohmann::json> ReadRunJson(const std::filesystem::path& file);

// The plot as an SVG document. InvalidArgument ("not a RUN.json: ...", naming the field) when
// `run` cannot be drawn.
StatusOr<std::string> RunPlotSvg(const nlohmann::json& run);

// Writes the plot to `out`: SVG for a .svg name, PNG (kRunPlotWidth x kRunPlotHeight, BGR) for
// .png (case-insensitive). InvalidArgument for another extension or a `run` that cannot be
// drawn, IoError when the file cannot be written; on any error nothing is left at `out` (an
// earlier file there is kept).
Status WriteRunPlot(const nlohmann::json& run, const std::filesystem::path& out);

}  // namespace vmap::navsim
