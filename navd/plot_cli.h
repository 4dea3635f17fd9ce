// `navd plot RUN.json OUT.svg|OUT.png [--json]`: a picture of a simulated repeat run (the
// RUN.json of `navd run --sim --report`), drawn by navsim::WriteRunPlot (libmap/navsim/run_plot.h).
// Kept out of main.cc like the other command groups; no robot, no map, no configuration.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace navd {

struct PlotCli {
  std::string run;              // RUN.json
  std::string out;              // OUT.svg or OUT.png
  bool json = false;            // print {"out": OUT, "frames": N}
  CLI::App* command = nullptr;  // set by AddPlotCommand; parsed() says whether `plot` was asked for
};

// Adds `plot` to `app`; `cli` receives its options and must outlive the parse.
void AddPlotCommand(CLI::App& app, PlotCli* cli);

// Draws the plot. 0 on success; 1 with `navd plot: <message>` on stderr (an unreadable or
// malformed RUN.json, an unknown picture type, an unwritable file: nothing is written then).
int RunPlotCommand(const PlotCli& cli);

}  // namespace navd
