// CSR matrix kernels: lookup, product, block pattern construction, Dirichlet elimination.
#include "linalg/csr_matrix.hpp"

#include <algorithm>
#include <string>

#include "core/error.hpp"

namespace ppm::linalg {

Index CsrMatrix::find(Index r, Index c) const {
  if (r < 0 || r >= rows) return -1;
  const auto first = col.begin() + row_ptr[r];
  const auto last = col.begin() + row_ptr[r + 1];
  const auto it = std::lower_bound(first, last, c);
  if (it == last || *it != c) return -1;
  return static_cast<Index>(it - col.begin());
}

void CsrMatrix::multiply(std::span<const double> x, std::span<double> y) const {
  PPM_ASSERT(static_cast<Index>(x.size()) >= rows && static_cast<Index>(y.size()) >= rows);
  const Index* rp = row_ptr.data();
  const Index* cp = col.data();
  const double* vp = val.data();
  const double* xp = x.data();
  double* yp = y.data();
  // Each row summed in CSR order by one thread: deterministic for any thread count.
#pragma omp parallel for schedule(static) if (rows > 4096)
  for (Index r = 0; r < rows; ++r) {
    double s = 0.0;
    for (Index k = rp[r]; k < rp[r + 1]; ++k) s += vp[k] * xp[cp[k]];
    yp[r] = s;
  }
}

void CsrMatrix::set_zero() {
  std::fill(val.begin(), val.end(), 0.0);
}

CsrMatrix block_pattern(std::span<const Index> adj_offsets, std::span<const Index> adj, int block) {
  if (block < 1) throw NumericalError("block_pattern: block size must be >= 1");
  if (adj_offsets.empty()) throw NumericalError("block_pattern: empty adjacency offsets");
  const Index n_points = static_cast<Index>(adj_offsets.size()) - 1;
  if (adj_offsets[0] != 0 || adj_offsets[n_points] != static_cast<Index>(adj.size()))
    throw NumericalError("block_pattern: adjacency offsets do not match the adjacency list");
  const Index b = block;
  CsrMatrix a;
  a.rows = n_points * b;
  a.row_ptr.resize(static_cast<std::size_t>(a.rows) + 1);
  a.row_ptr[0] = 0;
  for (Index p = 0; p < n_points; ++p) {
    const Index len = (adj_offsets[p + 1] - adj_offsets[p]) * b;
    for (Index c = 0; c < b; ++c) a.row_ptr[p * b + c + 1] = a.row_ptr[p * b + c] + len;
  }
  a.col.resize(static_cast<std::size_t>(a.row_ptr[a.rows]));
  a.val.assign(a.col.size(), 0.0);
  // Adjacency lists are sorted, so point-major/component-minor columns are sorted too.
#pragma omp parallel for schedule(static)
  for (Index p = 0; p < n_points; ++p) {
    for (Index c = 0; c < b; ++c) {
      Index k = a.row_ptr[p * b + c];
      for (Index j = adj_offsets[p]; j < adj_offsets[p + 1]; ++j)
        for (Index d = 0; d < b; ++d) a.col[k++] = adj[j] * b + d;
    }
  }
  return a;
}

void apply_dirichlet(CsrMatrix& a, std::span<const std::uint8_t> constrained, double diag_value) {
  if (static_cast<Index>(constrained.size()) != a.rows)
    throw NumericalError("apply_dirichlet: one constraint flag per row expected");
  const Index* rp = a.row_ptr.data();
  const Index* cp = a.col.data();
  double* vp = a.val.data();
  const std::uint8_t* fixed = constrained.data();
  Index missing_diagonal = 0;
#pragma omp parallel for schedule(static) reduction(+ : missing_diagonal) if (a.rows > 4096)
  for (Index r = 0; r < a.rows; ++r) {
    if (fixed[r]) {
      bool has_diagonal = false;
      for (Index k = rp[r]; k < rp[r + 1]; ++k) {
        has_diagonal = has_diagonal || cp[k] == r;
        vp[k] = cp[k] == r ? diag_value : 0.0;
      }
      if (!has_diagonal) ++missing_diagonal;
    } else {
      for (Index k = rp[r]; k < rp[r + 1]; ++k)
        if (fixed[cp[k]]) vp[k] = 0.0;
    }
  }
  if (missing_diagonal > 0)
    throw NumericalError("apply_dirichlet: " + std::to_string(missing_diagonal) +
                         " constrained rows have no diagonal entry in the pattern");
}

}  // namespace ppm::linalg
