// `ppm-post plot`: line plots of /history columns (vtkChartXY), written as true vector
// PDF or SVG through vtkGL2PSExporter (vtkPDFExporter draws chart lines as filled
// polygons, dependency-notes.md) or as PNG. Axes are titled "<column> [<unit>]".
//
// Column names: any scalar history column ("time", "dissipated_energy_total",
// "mean_displacement_top_y", ...), "reaction/<set>:<c>" with c = 0/1/2 or x/y/z, or
// "step": the time-step number of each row (1, 2, ...).
#pragma once

#include <string>
#include <vector>

namespace ppm::post {

struct PlotOptions {
  std::vector<std::string> results;  ///< one or more results.h5; one line per (file, y)
  /// One legend name per results file (or none: the file stems, or their folders' names
  /// when the stems agree, as results.h5 in run folders).
  std::vector<std::string> labels;
  std::string x = "time";
  std::vector<std::string> y;  ///< >= 1 columns
  std::string output;          ///< .svg, .pdf or .png (by extension)
  std::string title;
  std::string xlabel, ylabel;             ///< override the "<column> [<unit>]" titles
  double x_factor = 1.0, y_factor = 1.0;  ///< multiply the data (e.g. -1, 1e3 for mm)
  int width = 800, height = 600;
  bool force_xvfb = false;
};

struct PlotResult {
  std::string format;  ///< "svg", "pdf" or "png"
  std::string xlabel, ylabel;
  int lines = 0;
  std::vector<std::string> names;  ///< the legend entries, one per line
  bool started_xvfb = false;
};

/// A history column as a vector (see the column names above); throws ppm::InputError
/// naming the available columns when missing.
std::vector<double> history_column(const std::string& results, const std::string& column);

/// Draws the plot and writes options.output atomically.
PlotResult render_plot(const PlotOptions& options);

}  // namespace ppm::post
