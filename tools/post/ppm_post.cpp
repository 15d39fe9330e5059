// ppm-post SUBCOMMAND results.h5 [options]: what users look at and put in papers. Reads
// results.h5 only (design §5). Subcommands are registered in post/commands.hpp.
#include <CLI/CLI.hpp>

#include <spdlog/spdlog.h>

#include "common/cli.hpp"
#include "config.hpp"
#include "post/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "ppm-post: post-processing of results.h5 (fields, load curves, energy, VTK, "
      "figures).\nExit codes: 0 success, 2 bad input."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("ppm-post ") + PPM_VERSION);
  int verbose = 0, quiet = 0;
  app.add_flag("-v,--verbose", verbose, "more log output");
  app.add_flag("-q,--quiet", quiet, "warnings and errors only");
  std::vector<ppm::post::Command> commands = ppm::post::register_commands(app);
  if (const int rc = ppm::cli::parse(app, argc, argv); rc >= 0) return rc;
  ppm::cli::setup_logging("ppm-post", verbose, quiet);
  return ppm::cli::guarded_main("ppm-post", [&]() {
    for (auto& c : commands)
      if (c.sub->parsed()) return c.run();
    return 2;
  });
}
