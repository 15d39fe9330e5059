// Basic scalar and index types shared by every layer of libppm.
#pragma once

#include <array>
#include <cstdint>
#include <span>

namespace ppm {

/// Point, bond and degree-of-freedom indices. 64-bit throughout: a 3D family at
/// m = 3 holds ~120 bonds per point, so 20M points already pass 2^31 bonds.
using Index = std::int64_t;

/// Fixed-size coordinate triple; 2D uses the first two entries, the third is 0.
using Vec3 = std::array<double, 3>;

/// Spatial dimension of a scene: 2 = plane strain (unit thickness), 3.
inline bool valid_dimension(int dim) {
  return dim == 2 || dim == 3;
}

}  // namespace ppm
