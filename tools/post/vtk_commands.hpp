// ppm-post subcommands built on VTK (PPM_WITH_VTK): `vtk` (VTK XML files + XDMF sidecar),
// `render` (off-screen contour maps to PNG), `plot` (history line plots to SVG/PDF/PNG)
// and `report` (one Markdown/HTML page per run, post/report.hpp).
// This header includes no VTK header: post/commands.cpp includes it.
#pragma once

#include <CLI/CLI.hpp>
#include <vector>

#include "post/commands.hpp"

namespace ppm::post {

/// Registers vtk, render, plot and report on `app`.
std::vector<Command> add_vtk_commands(CLI::App& app);

}  // namespace ppm::post
