// Compressed sparse row matrix with a fixed pattern: assembled in place every Newton
// iteration (no re-allocation), handed to the linear solvers by span.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/types.hpp"

namespace ppm::linalg {

/// Square CSR matrix. Column indices within a row are sorted ascending and unique.
struct CsrMatrix {
  Index rows = 0;
  std::vector<Index> row_ptr;  ///< [rows+1]
  std::vector<Index> col;      ///< [nnz]
  std::vector<double> val;     ///< [nnz]

  Index nnz() const { return static_cast<Index>(col.size()); }
  /// Position of (r, c) in col/val, or -1 when not in the pattern (binary search).
  Index find(Index r, Index c) const;
  /// y = A x
  void multiply(std::span<const double> x, std::span<double> y) const;
  void set_zero();
};

/// Builds a block pattern: point adjacency `adj_offsets/adj` (CSR over points, each
/// list sorted and containing the point itself) expanded to dof blocks of size
/// `block` (dof = point*block + component). Values are zero.
CsrMatrix block_pattern(std::span<const Index> adj_offsets, std::span<const Index> adj, int block);

/// Eliminates Dirichlet dofs in place without changing the pattern: rows and columns
/// of constrained dofs are zeroed and their diagonal set to `diag_value` (so an SPD
/// matrix stays SPD). `constrained` has one flag per row; every constrained row must hold
/// its diagonal in the pattern (block_pattern guarantees it), else NumericalError.
void apply_dirichlet(CsrMatrix& a, std::span<const std::uint8_t> constrained, double diag_value);

}  // namespace ppm::linalg
