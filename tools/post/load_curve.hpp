// The load curve of a run from /history (design §5): the reaction of a
// displacement-controlled node set against the set's mean displacement. Header only so
// that the VTK part (report) and the core commands pick the same set and component.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/results_file.hpp"

namespace ppm::post {

struct LoadCurve {
  std::string set;                         ///< node set
  int component = 0;                       ///< 0 = x, 1 = y, 2 = z
  std::string u_column;                    ///< "mean_displacement_<set>_<c>"
  std::vector<double> displacement, load;  ///< per history row [m], [N or N/m]
  Index peak_row = -1;                     ///< row of the largest |load|
  double peak_load() const { return peak_row >= 0 ? load[peak_row] : 0.0; }
  double peak_displacement() const { return peak_row >= 0 ? displacement[peak_row] : 0.0; }
};

/// The default set is the one whose mean displacement reaches the largest magnitude (the
/// loaded set, not a support); the default component is the one with the largest
/// |reaction|. Throws ppm::InputError when the history has no reaction set, the set is
/// absent, or its mean-displacement column is missing.
inline LoadCurve load_curve_of(const io::History& h, const std::string& file,
                               const std::string& set_in = "", int component = -1) {
  if (h.reactions.empty())
    throw InputError(file, "/history/reaction: no displacement-controlled set");
  LoadCurve c;
  c.set = set_in;
  if (c.set.empty()) {
    double best = -1.0;
    for (const auto& [name, v] : h.reactions)
      for (int a = 0; a < h.dim; ++a) {
        auto col = h.scalars.find("mean_displacement_" + name + "_" + "xyz"[a]);
        if (col == h.scalars.end()) continue;
        for (double x : col->second)
          if (std::abs(x) > best) best = std::abs(x), c.set = name;
      }
    if (c.set.empty()) c.set = h.reactions.begin()->first;
  }
  auto it = h.reactions.find(c.set);
  if (it == h.reactions.end())
    throw InputError(file, "/history/reaction/" + c.set + ": no such set");
  const auto& rv = it->second;
  c.component = component;
  if (c.component < 0) {
    double best = -1.0;
    for (int a = 0; a < h.dim; ++a)
      for (Index k = 0; k < h.rows(); ++k)
        if (std::abs(rv[k * h.dim + a]) > best) best = std::abs(rv[k * h.dim + a]), c.component = a;
  }
  if (c.component < 0) c.component = 0;
  if (c.component >= h.dim) throw InputError(file, "--component: must be < dimension");
  c.u_column = "mean_displacement_" + c.set + "_" + "xyz"[c.component];
  auto u = h.scalars.find(c.u_column);
  if (u == h.scalars.end())
    throw InputError(file, "/history/" + c.u_column + ": not in the results");
  double best = -1.0;
  for (Index k = 0; k < h.rows(); ++k) {
    c.displacement.push_back(u->second[k]);
    c.load.push_back(rv[k * h.dim + c.component]);
    if (std::abs(c.load.back()) > best) best = std::abs(c.load.back()), c.peak_row = k;
  }
  return c;
}

}  // namespace ppm::post
