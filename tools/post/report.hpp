// `ppm-post report`: one page per run, as Markdown (report.md) and its HTML twin
// (report.html), with the figures rendered off-screen next to them:
//   damage.png                          damage at the last output step (colour bar, time)
//   pressure.png                        pressure [kPa] at the last output step, if stored
//   load_curve.png / .svg               reaction against mean displacement of the loaded set
//   dissipation.png / .svg              dissipated_energy_total against time
//   newton.png                          Newton iterations per time step (mechanics, flow)
//   step_time.png                       wall time per time step
//   mass_balance.png                    water mass balance error per time step, if stored
// and a table of key numbers (ReportNumbers). A figure whose data the file lacks is
// listed on the page as missing instead. Reads results.h5 only (design §5).
#pragma once

#include <string>
#include <vector>

#include "core/types.hpp"

namespace ppm::post {

struct ReportOptions {
  std::string results;     ///< results.h5
  std::string output_dir;  ///< created when missing
  bool deformed = false;   ///< field maps on the deformed configuration
  double scale = 1.0;      ///< displacement magnification with `deformed`
  bool force_xvfb = false;
};

/// The page's key numbers; NaN (or empty) where the file lacks the data.
struct ReportNumbers {
  int dim = 2;
  Index points = 0;
  Index bonds = 0;           ///< undirected bonds of the families (nnz / 2)
  Index time_steps = 0;      ///< history rows
  Index output_steps = 0;    ///< stored /steps
  Index last_step = -1;      ///< the output step the maps and crack numbers describe
  double final_time = 0.0;   ///< [s] last history row (the last output step's time if none)
  double wall_time = 0.0;    ///< [s] sum of step_wall_time
  double newton_mech = 0.0;  ///< total mechanical Newton iterations
  double newton_flow = 0.0;  ///< total flow Newton iterations (NaN without flow)
  std::string load_set;      ///< empty when there is no reaction set
  int load_component = 0;
  double peak_load = 0.0;          ///< largest |reaction| (signed) [N or N/m]
  double peak_displacement = 0.0;  ///< the set's mean displacement there [m]
  Index broken_bonds = 0;  ///< undirected, at last_step, pre-cut included (-1: no flags stored)
  Index precut_bonds = 0;  ///< undirected (-1: no flags stored)
  double final_dissipation = 0.0;  ///< last dissipated_energy_total [J or J/m]
  double crack_size = 0.0;         ///< new growth at last_step: length (2D) [m], area (3D) [m^2]
  std::vector<Vec3> tips;          ///< 2D crack tips of the growth at last_step [m]
  double max_mass_balance_error = 0.0;  ///< max |water_mass_balance_error| [kg] (NaN without)
};

struct ReportFigure {
  std::string file;     ///< file name inside output_dir
  std::string caption;  ///< alt text / caption
};

struct ReportResult {
  ReportNumbers numbers;
  std::string markdown, html;         ///< paths written
  std::vector<ReportFigure> figures;  ///< every figure embedded (PNG)
  std::vector<std::string> vectors;   ///< SVG twins written
  std::vector<std::string> missing;   ///< figures left out, with the reason
};

/// Writes the page and its figures. Throws ppm::InputError on an unreadable results
/// file, a file without output steps, or no X server obtainable for rendering.
ReportResult write_report(const ReportOptions& options);

/// The key numbers alone (no rendering).
ReportNumbers report_numbers(const std::string& results);

}  // namespace ppm::post
