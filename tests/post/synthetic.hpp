// Synthetic lattice models and broken-bond sets of a known crack geometry for the
// ppm-post tests: every bond crossing the true crack (discretization::cut_bonds) broken.
#pragma once

#include <cmath>
#include <vector>

#include "discretization/crack.hpp"
#include "discretization/domain.hpp"
#include "discretization/family.hpp"
#include "io/model_file.hpp"
#include "post/compare.hpp"
#include "post/crack_path.hpp"

namespace ppm::post::testing {

/// A box [0, n_c d] per axis filled with lattice points, families at m = delta/d.
inline io::Model lattice_model(int dim, const std::array<int, 3>& n, double d, double m) {
  io::Model model;
  discretization::BoxShape box;
  for (int a = 0; a < dim; ++a) box.max[a] = n[a] * d;
  discretization::Domain dom;
  dom.shapes.push_back(box);
  model.points = discretization::fill_lattice(dom, dim, d, {0, 0, 0});
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m;
  model.family = discretization::build_families(model.points, fo);
  model.horizon = m * d;
  model.material_names = {"soil"};
  return model;
}

/// Per-bond flags of the bonds crossing `cracks` (the model is left untouched).
inline std::vector<std::uint8_t> crossing_bonds(const io::Model& model,
                                                const std::vector<discretization::Crack>& cracks) {
  discretization::Family f = model.family;
  f.precut.assign(f.neighbors.size(), 0);
  discretization::FamilyOptions fo;
  fo.horizon_ratio = model.horizon / model.points.spacing;
  discretization::cut_bonds(model.points, fo, cracks, f);
  return f.precut;
}

inline discretization::Crack polyline_crack(const std::vector<Vec3>& v) {
  return discretization::crack_from_polyline("truth", v);
}

/// Circular arc (centre c, radius r, angles a0..a1 in degrees) as a polyline of 1° steps.
inline std::vector<Vec3> arc(const Vec3& c, double r, double a0, double a1) {
  std::vector<Vec3> v;
  const int n = static_cast<int>(std::ceil(std::abs(a1 - a0)));
  for (int k = 0; k <= n; ++k) {
    const double a = (a0 + (a1 - a0) * k / n) * 3.14159265358979323846 / 180.0;
    v.push_back({c[0] + r * std::cos(a), c[1] + r * std::sin(a), 0.0});
  }
  return v;
}

inline double dist(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

inline double min_dist(const Vec3& p, const std::vector<Vec3>& set) {
  double m = 1e300;
  for (const auto& q : set) m = std::min(m, dist(p, q));
  return m;
}

/// Hausdorff distance between two polyline sets restricted to the samples farther than
/// `exclude` from every point of `special` (tips and junctions of the truth).
inline double hausdorff_away(const std::vector<Polyline>& a, const std::vector<Polyline>& b,
                             const std::vector<Vec3>& special, double exclude, double step) {
  double h = 0;
  for (int dir = 0; dir < 2; ++dir) {
    const auto& from = dir == 0 ? a : b;
    const auto& to = dir == 0 ? b : a;
    const Samples s = sample_polylines(from, step);
    for (const auto& x : s.x) {
      if (min_dist(x, special) < exclude) continue;
      h = std::max(h, distance_to_polylines(x, to));
    }
  }
  return h;
}

}  // namespace ppm::post::testing
