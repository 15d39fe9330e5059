// Uniform mixed material points (displacement + water pressure), structure of arrays.
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.hpp"

namespace ppm::discretization {

/// The points of a model. Coordinates are stored point-major (x[i*dim + c]), the
/// layout of /points/x in model.h5. All points lie on one lattice of spacing d:
/// x = origin + d * lattice index, and lattice[i*dim + c] holds that integer index
/// (family membership is decided on these integers, design §6.1).
struct Points {
  int dim = 2;
  double spacing = 0.0;               ///< d [m]
  Vec3 origin{0.0, 0.0, 0.0};         ///< lattice origin [m]
  std::vector<double> x;              ///< [N*dim] reference coordinates [m]
  std::vector<std::int64_t> lattice;  ///< [N*dim] integer lattice indices
  std::vector<double> volume;         ///< [N] d^dim (unit thickness in 2D) [m^dim]
  std::vector<std::int32_t> region;   ///< [N] material tag (index into the scene's materials)

  Index size() const { return static_cast<Index>(volume.size()); }
  const double* coords(Index i) const { return x.data() + i * dim; }
};

}  // namespace ppm::discretization
