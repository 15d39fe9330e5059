// A matrix-free product against the assembled matrix (the flow tangents' tests).
#pragma once

#include <algorithm>
#include <cmath>
#include <span>

#include "linalg/csr_matrix.hpp"

namespace ppm::test {

/// max_i |out_i - (A v)_i| / max_i sum_c |A_ic v_c|: round-off is ~1e-16 of it.
inline double product_error(const linalg::CsrMatrix& a, std::span<const double> v,
                            std::span<const double> out) {
  double scale = 0.0, err = 0.0;
  for (Index i = 0; i < a.rows; ++i) {
    double av = 0.0, mag = 0.0;
    for (Index k = a.row_ptr[i]; k < a.row_ptr[i + 1]; ++k) {
      av += a.val[k] * v[a.col[k]];
      mag += std::abs(a.val[k] * v[a.col[k]]);
    }
    scale = std::max(scale, mag);
    err = std::max(err, std::abs(out[i] - av));
  }
  return err / scale;
}

}  // namespace ppm::test
