#include "navd/plot_cli.h"

#include <cstdio>
#include <exception>
#include <nlohmann/json.hpp>

#include "libmap/navsim/run_plot.h"

namespace navd {

void AddPlotCommand(CLI::App& app, PlotCli* cli) {
  CLI::App* plot = app.add_subcommand(
      "plot",
      "Draw a simulated repeat run (the RUN.json of `navd run --sim --report`): the taught and the "
      "driven path in plan with the key images, key switches and lost stretches, and the lateral "
      "error over time against the family's goal");
  plot->add_option("RUN.json", cli->run, "RUN.json written by navd run --sim --report")->required();
  plot->add_option("OUT", cli->out, "The picture to write: OUT.svg or OUT.png (1200 x 900)")
      ->required();
  plot->add_flag("--json", cli->json, "Print {\"out\": OUT, \"frames\": N} on stdout");
  cli->command = plot;
}

int RunPlotCommand(const PlotCli& cli) {
  try {
    const auto run = vmap::navsim::ReadRunJson(cli.run);
    if (!run.ok()) {
      std::fprintf(stderr, "navd plot: %s\n", run.status().ToString().c_str());
      return 1;
    }
    const vmap::Status written = vmap::navsim::WriteRunPlot(*run, cli.out);
    if (!written.ok()) {
      std::fprintf(stderr, "navd plot: %s\n", written.ToString().c_str());
      return 1;
    }
    const size_t frames = (*run)["frames"].size();
    if (cli.json) {
      std::printf("%s\n", nlohmann::json({{"out", cli.out}, {"frames", frames}}).dump(2).c_str());
    } else {
      std::printf("wrote %s (%zu frames of %s)\n", cli.out.c_str(), frames, cli.run.c_str());
    }
    return 0;
  } catch (const std::exception& e) {  // a bug or out of memory: report, never a bare abort
    std::fprintf(stderr, "navd plot: internal error: %s\n", e.what());
    return 1;
  }
}

}  // namespace navd
