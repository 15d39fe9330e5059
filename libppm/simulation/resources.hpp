// Memory estimate of a run before anything is allocated (a scene too large for the
// machine is refused with the estimate shown, instead of being killed hours later).
#pragma once

#include <cstdint>
#include <string>

#include "io/scene.hpp"

namespace ppm::simulation {

struct MemoryEstimate {
  Index points = 0;
  Index bonds = 0;             ///< family entries (directed bonds)
  Index tangent_nonzeros = 0;  ///< mechanical tangent (2 delta stencil; matrix-free pcg_bond:
                               ///< its delta-stencil preconditioner), 0 without it
  double family_bytes = 0;     ///< CSR + per-bond state
  double tangent_bytes = 0;    ///< pattern + values, all copies the solver keeps
  double factor_bytes = 0;     ///< sparse direct factor (fill-in model, see .cpp)
  /// The flow stage (0 when dry): its per-bond arrays, the matrix it factorizes (the 2 delta
  /// tangent, or the short-bond conductance matrix: uses_flow_conductance()), that factor and
  /// the GMRES basis.
  double flow_bytes = 0;
  bool pcg_bond = false;          ///< the mechanical stage uses pcg_bond (uses_pcg_bond())
  bool flow_conductance = false;  ///< the flow stage uses the conductance preconditioner
  double total_bytes() const { return family_bytes + tangent_bytes + factor_bytes + flow_bytes; }
  std::string describe() const;  ///< one line, in GiB
};

/// Upper bound on the number of points of a scene's domain (bounding box / d^dim, plus
/// boundary layers), computed without building the lattice.
Index estimate_point_count(const io::Scene& scene);

/// Estimate for `points` points of the scene's lattice (interior families assumed full),
/// with the mechanical linear solver the run will use (uses_pcg_bond()).
MemoryEstimate estimate_memory(const io::Scene& scene, Index points);

/// solver.linear: auto in a dry scene is CHOLMOD while its estimate (the 2 delta tangent and
/// its factor) fits in half of this machine's memory, and pcg_bond beyond (matrix-free
/// unless factorization.matrix_free is off): true when the run uses pcg_bond, chosen or so
/// picked. Scenes with fluid keep the direct solvers under auto (the bond preconditioner
/// lacks the undrained stiffness of their mechanical stage).
bool uses_pcg_bond(const io::Scene& scene, Index points);

/// solver.flow_linear: conductance, or auto in 3D: the flow stage factorizes the short-bond
/// conductance matrix (Flow::conductance_matrix) instead of its 2 delta tangent.
bool uses_flow_conductance(const io::Scene& scene);

/// Physical memory of this machine in bytes (0 if unknown).
double physical_memory_bytes();

/// Throws InputError (naming the scene's geometry.spacing) when the estimate exceeds
/// `fraction` of the physical memory.
void check_memory(const io::Scene& scene, const MemoryEstimate& estimate, double fraction = 0.85);

}  // namespace ppm::simulation
