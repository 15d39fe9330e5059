// Node-set selectors on points and their set algebra.
#include "discretization/selector.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>

#include "core/error.hpp"

namespace ppm::discretization {

namespace {

/// Indices i (ascending) for which pick(x_i) holds.
template <class Pick>
std::vector<Index> collect(const Points& points, Pick pick) {
  std::vector<Index> out;
  const Index n = points.size();
  for (Index i = 0; i < n; ++i) {
    if (pick(points.coords(i))) out.push_back(i);
  }
  return out;
}

}  // namespace

std::vector<Index> select(const Points& points, const Selector& selector) {
  const int dim = points.dim;
  if (!valid_dimension(dim)) {
    throw InputError("", "selector: points have dimension " + std::to_string(dim));
  }
  const double d = points.spacing;
  const double slack = 1e-9 * d;

  if (const auto* box = std::get_if<BoxSelector>(&selector)) {
    for (int a = 0; a < dim; ++a) {
      if (box->max[a] < box->min[a]) throw InputError("", "box selector: max < min");
    }
    return collect(points, [&](const double* x) {
      for (int a = 0; a < dim; ++a) {
        if (x[a] < box->min[a] - slack || x[a] > box->max[a] + slack) return false;
      }
      return true;
    });
  }

  if (const auto* plane = std::get_if<PlaneSelector>(&selector)) {
    double norm = 0.0;
    for (int a = 0; a < dim; ++a) norm += plane->normal[a] * plane->normal[a];
    norm = std::sqrt(norm);
    if (!(norm > 0.0)) throw InputError("", "plane selector: normal must be non-zero");
    if (plane->tolerance < 0.0) throw InputError("", "plane selector: tolerance must be >= 0");
    double n[3] = {0, 0, 0};
    for (int a = 0; a < dim; ++a) n[a] = plane->normal[a] / norm;
    // Tolerance 0 means half a spacing: one lattice row for a plane through a row, both
    // neighbouring rows for a plane half-way between two. The 1e-9*d slack makes rows
    // at exactly the tolerance robust to rounding in the coordinates.
    const double tol = (plane->tolerance > 0.0 ? plane->tolerance : 0.5 * d) + slack;
    return collect(points, [&](const double* x) {
      double s = 0.0;
      for (int a = 0; a < dim; ++a) s += n[a] * (x[a] - plane->point[a]);
      return std::abs(s) <= tol;
    });
  }

  const auto& sphere = std::get<SphereSelector>(selector);
  if (sphere.radius < 0.0) throw InputError("", "sphere selector: radius must be >= 0");
  const double r = sphere.radius + slack;
  return collect(points, [&](const double* x) {
    double r_sq = 0.0;
    for (int a = 0; a < dim; ++a) {
      const double dx = x[a] - sphere.center[a];
      r_sq += dx * dx;
    }
    return r_sq <= r * r;
  });
}

std::vector<Index> set_union(const std::vector<Index>& a, const std::vector<Index>& b) {
  std::vector<Index> out;
  out.reserve(a.size() + b.size());
  std::set_union(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<Index> set_difference(const std::vector<Index>& a, const std::vector<Index>& b) {
  std::vector<Index> out;
  out.reserve(a.size());
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace ppm::discretization
