// Bond-based delta-stencil stiffness (bond_stiffness.hpp).
#include "physics/bond_stiffness.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace ppm::physics {

linalg::CsrMatrix bond_stiffness_pattern(const discretization::Points& points,
                                         const discretization::Family& family) {
  if (family.num_points() != points.size())
    throw NumericalError("bond_stiffness: family and points differ in size");
  return family_pattern(family, points.dim);
}

linalg::CsrMatrix family_pattern(const discretization::Family& family, int block) {
  const Index n = family.num_points();
  std::vector<Index> offsets(static_cast<std::size_t>(n) + 1, 0), adj;
  adj.reserve(static_cast<std::size_t>(family.num_bonds() + n));
  for (Index i = 0; i < n; ++i) {
    const auto first = adj.size();
    adj.push_back(i);
    for (Index b = family.begin(i); b < family.end(i); ++b) adj.push_back(family.neighbors[b]);
    std::sort(adj.begin() + static_cast<std::ptrdiff_t>(first), adj.end());
    adj.erase(std::unique(adj.begin() + static_cast<std::ptrdiff_t>(first), adj.end()), adj.end());
    offsets[i + 1] = static_cast<Index>(adj.size());
  }
  return linalg::block_pattern(offsets, adj, block);
}

void bond_stiffness(const discretization::Points& points, const discretization::Family& family,
                    const discretization::FamilyOptions& family_options,
                    std::span<const std::uint8_t> broken, std::span<const double> micromodulus,
                    linalg::CsrMatrix& k, int threads) {
  const int dim = points.dim;
  const Index n = family.num_points();
  if (n != points.size() || static_cast<Index>(micromodulus.size()) != n)
    throw NumericalError("bond_stiffness: points, family and micromodulus differ in size");
  if (!broken.empty() && static_cast<Index>(broken.size()) != family.num_bonds())
    throw NumericalError("bond_stiffness: broken has " + std::to_string(broken.size()) +
                         " entries for " + std::to_string(family.num_bonds()) + " bonds");
  if (k.rows != n * dim)
    throw NumericalError("bond_stiffness: matrix does not have bond_stiffness_pattern()");
  const auto opt = discretization::resolved_options(points, family_options);
  const double* vol = points.volume.data();
  const int nt = std::max(1, threads);
  bool pattern_ok = true;
#pragma omp parallel for num_threads(nt) schedule(dynamic, 256) reduction(&& : pattern_ok)
  for (Index i = 0; i < n; ++i) {
    for (int a = 0; a < dim; ++a) {
      const Index r = i * dim + a;
      for (Index q = k.row_ptr[r]; q < k.row_ptr[r + 1]; ++q) k.val[q] = 0.0;
    }
    double kii[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (Index b = family.begin(i); b < family.end(i); ++b) {
      if (!broken.empty() && broken[b]) continue;
      const Index j = family.neighbors[b];
      double xi[3] = {0.0, 0.0, 0.0};
      discretization::bond_vector(points, opt, i, j, xi);
      double l2 = 0.0;
      for (int a = 0; a < dim; ++a) l2 += xi[a] * xi[a];
      const double len = std::sqrt(l2);
      const double s = 0.5 * (micromodulus[i] + micromodulus[j]) * vol[i] * vol[j] / (l2 * len);
      for (int a = 0; a < dim; ++a) {
        const Index r = i * dim + a;
        const Index q = k.find(r, j * dim);
        if (q < 0) {
          pattern_ok = false;
          continue;
        }
        for (int c = 0; c < dim; ++c) {
          const double v = s * (xi[a] * xi[c]);  // symmetric in (a, c) bit for bit
          kii[a * dim + c] += v;
          k.val[q + c] -= v;
        }
      }
    }
    for (int a = 0; a < dim; ++a) {
      const Index q = k.find(i * dim + a, i * dim);
      if (q < 0) {
        pattern_ok = false;
        continue;
      }
      for (int c = 0; c < dim; ++c) k.val[q + c] += kii[a * dim + c];
    }
  }
  if (!pattern_ok)
    throw NumericalError("bond_stiffness: matrix does not have bond_stiffness_pattern()");
}

}  // namespace ppm::physics
