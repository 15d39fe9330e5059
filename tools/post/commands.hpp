// Registry of ppm-post subcommands: each adds its CLI11 subcommand and a run function.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <vector>

namespace ppm::post {

struct Command {
  CLI::App* sub = nullptr;
  std::function<int()> run;
};

/// Every subcommand of this build (VTK-based ones only with PPM_WITH_VTK).
std::vector<Command> register_commands(CLI::App& app);

/// Registration functions, one per source file.
Command add_info(CLI::App& app);
Command add_load_curve(CLI::App& app);
Command add_energy(CLI::App& app);
Command add_history(CLI::App& app);
Command add_diff(CLI::App& app);
Command add_crack_path(CLI::App& app);  ///< crack_commands.cpp
Command add_aperture(CLI::App& app);
Command add_compare(CLI::App& app);

}  // namespace ppm::post
