// Test matrices with known properties for the linalg tests: a 5-point Laplacian on an
// n x n grid (SPD, Dirichlet boundary) and a convection-diffusion operator
// (nonsymmetric values, symmetric pattern), both assembled directly in CSR.
#pragma once

#include <cmath>
#include <vector>

#include "linalg/csr_matrix.hpp"

namespace ppm::linalg::test {

/// -Laplace(u) on an n x n interior grid, spacing h = 1/(n+1), scaled by h^2: diagonal
/// 4 + shift, neighbours -1. Plus `conv` times central differences of u_x (times h),
/// which makes it nonsymmetric for conv != 0 (cell Peclet number conv/2).
inline CsrMatrix grid_operator(Index n, double conv = 0.0, double shift = 0.0) {
  CsrMatrix a;
  a.rows = n * n;
  a.row_ptr.push_back(0);
  for (Index j = 0; j < n; ++j) {
    for (Index i = 0; i < n; ++i) {
      const Index r = j * n + i;
      auto add = [&](Index c, double v) {
        a.col.push_back(c);
        a.val.push_back(v);
      };
      if (j > 0) add(r - n, -1.0);
      if (i > 0) add(r - 1, -1.0 - 0.5 * conv);
      add(r, 4.0 + shift);
      if (i + 1 < n) add(r + 1, -1.0 + 0.5 * conv);
      if (j + 1 < n) add(r + n, -1.0);
      a.row_ptr.push_back(a.nnz());
    }
  }
  return a;
}

/// The known solution used throughout: x_i = sin(0.37 i) + 0.5 cos(0.11 i).
inline std::vector<double> sin_pattern(Index n) {
  std::vector<double> x(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) x[i] = std::sin(0.37 * i) + 0.5 * std::cos(0.11 * i);
  return x;
}

inline double norm2(const std::vector<double>& v) {
  double s = 0.0;
  for (double e : v) s += e * e;
  return std::sqrt(s);
}

/// ||b - A x|| / ||b||
inline double relative_residual(const CsrMatrix& a, const std::vector<double>& x,
                                const std::vector<double>& b) {
  std::vector<double> r(b.size());
  a.multiply(x, r);
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = b[i] - r[i];
  return norm2(r) / norm2(b);
}

/// ||x - y|| / ||y||
inline double relative_error(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> d(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) d[i] = x[i] - y[i];
  return norm2(d) / norm2(y);
}

}  // namespace ppm::linalg::test
