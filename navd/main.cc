// navd: the daemon on the robot. It will record teach runs, load a route, localize and drive the
// Pioneer by visual servoing; for now it answers --help and --version.
#include <CLI/CLI.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  CLI::App app{"navd: vmap navigation daemon (records teach runs and repeats routes by visual servoing)"};
  app.set_version_flag("--version", std::string("navd (vmap) ") + VMAP_VERSION);
  app.footer("Navigation commands (record, run, replay, status) arrive with the navigation issues.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  std::fputs(app.help().c_str(), stdout);
  return 0;
}
