#include "simulation/resources.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "discretization/family.hpp"

namespace ppm::simulation {

std::string MemoryEstimate::describe() const {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%lld points, %lld bonds, %lld tangent nonzeros: families %.2f GiB + tangent "
                "%.2f GiB + factorization %.2f GiB",
                static_cast<long long>(points), static_cast<long long>(bonds),
                static_cast<long long>(tangent_nonzeros), family_bytes / 1073741824.0,
                tangent_bytes / 1073741824.0, factor_bytes / 1073741824.0);
  std::string out = buf;
  if (flow_bytes > 0) {
    std::snprintf(buf, sizeof buf, " + flow %.2f GiB", flow_bytes / 1073741824.0);
    out += buf;
  }
  std::snprintf(buf, sizeof buf, " = %.2f GiB", total_bytes() / 1073741824.0);
  out += buf;
  if (pcg_bond) out += " (mechanics: pcg_bond)";
  if (flow_conductance) out += " (flow: conductance)";
  return out;
}

Index estimate_point_count(const io::Scene& scene) {
  const int dim = scene.dimension;
  const double d = scene.geometry.spacing;
  Vec3 lo{0, 0, 0}, hi{0, 0, 0};
  if (const auto* dom = std::get_if<discretization::Domain>(&scene.geometry.domain)) {
    discretization::bounding_box(*dom, dim, lo, hi);
  } else {
    return 0;  // CAD domain: unknown until meshed (ppm-pre checks the real count)
  }
  double n = 1.0;
  for (int c = 0; c < dim; ++c) n *= std::floor((hi[c] - lo[c]) / d) + 1.0;
  double layers = 0.0;
  for (const auto& l : scene.geometry.layers) {
    const double t = l.thickness > 0 ? l.thickness : scene.geometry.horizon();
    const int axis = static_cast<int>(l.side) / 2;
    layers += n / (std::floor((hi[axis] - lo[axis]) / d) + 1.0) * std::ceil(t / d);
  }
  return static_cast<Index>(std::min(n + layers, 9.0e18));
}

namespace {

MemoryEstimate estimate(const io::Scene& scene, Index points, bool pcg) {
  const int dim = scene.dimension;
  const double m = scene.geometry.horizon_ratio;
  MemoryEstimate e;
  e.points = points;
  const double family = static_cast<double>(discretization::family_stencil(dim, m).size());
  const double n = static_cast<double>(points);
  e.bonds = static_cast<Index>(std::min(n * family, 9.0e18));
  // Per bond: neighbor, reverse (8 + 8), precut and broken flags (2), bond energy (8),
  // two pair-force vectors (2 * 8 * dim), damage weight (8).
  const bool fracture = [&] {
    for (const auto& mat : scene.materials)
      if (mat.fracture) return true;
    return false;
  }();
  const double per_bond = 8 + 8 + 2 + 8 + (fracture ? 8 + 16.0 * dim : 0.0);
  // Per point: coordinates and state (3 dim doubles + 64 B) and the fused residual's two
  // dim x dim matrices (physics::Mechanics, force_fused).
  e.family_bytes = n * family * per_bond + n * (8.0 * 3 * dim + 64 + 16.0 * dim * dim);
  if (!scene.physics.rigid_skeleton) {
    // Tangent: every point within 2 delta (the correspondence stencil), dim^2 entries
    // per block, 8 bytes value + 8 bytes column index, held three times (the operator's
    // pattern, the Newton Jacobian, the direct solver's copy of one triangle ~ 1/2), plus
    // the mechanics operator's cache of the values (8 bytes; kept where the tangent
    // depends on the bond state alone, physics::Mechanics::tangent).
    const double stencil2 =
        static_cast<double>(discretization::family_stencil(dim, 2 * m).size()) + 1;
    const double nnz = n * stencil2 * dim * dim;
    // pcg_bond factors the bond stiffness (of the bonds within solver.pcg_bond_radius)
    // instead, held twice (given and with the Dirichlet rows) plus CHOLMOD's triangle;
    // matrix-free it assembles no tangent.
    const bool operator_only = pcg && scene.solver.matrix_free;
    const double pre_family = static_cast<double>(
        discretization::family_stencil(dim, std::min(scene.solver.pcg_bond_radius, m)).size());
    const double nnz_p = n * (pre_family + 1) * dim * dim;
    e.tangent_nonzeros = static_cast<Index>(std::min(operator_only ? nnz_p : nnz, 9.0e18));
    e.tangent_bytes =
        (operator_only ? 0.0 : nnz * (16.0 * 2.5 + 8.0)) + (pcg ? nnz_p * 16.0 * 2.5 : 0.0);
    // Direct factor: nested-dissection fill of a lattice graph, nnz(L) ~ c * n_dof *
    // stencil * log2(n_dof) in 2D and ~ n_dof^(4/3) * stencil in 3D (measured ratios on
    // our 2D lattices are 3-6x nnz(A)/2).
    const double ndof = n * dim;
    const double fill = dim == 2 ? 0.5 * std::log2(std::max(ndof, 2.0))
                                 : std::pow(std::max(ndof, 1.0), 1.0 / 3.0) / 4.0;
    e.factor_bytes = 0.5 * (pcg ? nnz_p : nnz) * std::max(fill, 1.0) * 8.0;
  }
  e.pcg_bond = pcg;
  if (scene.physics.fluid != io::FluidPhysics::none) {
    // Flow: per bond xi, w (2 dim doubles), |xi|, omega, gravity, Qh and the product's
    // dQh (5 doubles); the factorized matrix (one dof per point, block 1) held three times
    // (the system's, Newton's, the solver's copy; 16 B an entry), its LU factor (both
    // triangles, the fill model above) and GMRES's basis (200 vectors with the conductance
    // preconditioner, 60 with the tangent). The 2 delta tangent also keeps Flow's
    // adjacency (8 B an entry).
    e.flow_conductance = uses_flow_conductance(scene);
    const double stencil =
        e.flow_conductance
            ? static_cast<double>(
                  discretization::family_stencil(dim, std::min(scene.solver.pcg_bond_radius, m))
                      .size()) +
                  1
            : static_cast<double>(discretization::family_stencil(dim, 2 * m).size()) + 1;
    const double nnz_f = n * stencil;
    const double fill =
        dim == 2 ? 0.5 * std::log2(std::max(n, 2.0)) : std::pow(std::max(n, 1.0), 1.0 / 3.0) / 4.0;
    e.flow_bytes =
        n * family * (16.0 * dim + 40.0) + nnz_f * (16.0 * 3 + (e.flow_conductance ? 0.0 : 8.0)) +
        nnz_f * std::max(fill, 1.0) * 8.0 + (e.flow_conductance ? 200.0 : 60.0) * n * 8.0;
  }
  return e;
}

}  // namespace

bool uses_pcg_bond(const io::Scene& scene, Index points) {
  if (scene.solver.linear == io::LinearSolverChoice::pcg_bond) return true;
  if (scene.solver.linear != io::LinearSolverChoice::automatic ||
      scene.physics.fluid != io::FluidPhysics::none || scene.physics.rigid_skeleton)
    return false;
  const double mem = physical_memory_bytes();
  return mem > 0 && estimate(scene, points, false).total_bytes() > 0.5 * mem;
}

bool uses_flow_conductance(const io::Scene& scene) {
  return scene.solver.flow_linear == io::FlowLinearChoice::conductance ||
         (scene.solver.flow_linear == io::FlowLinearChoice::automatic && scene.dimension == 3);
}

MemoryEstimate estimate_memory(const io::Scene& scene, Index points) {
  return estimate(scene, points, uses_pcg_bond(scene, points));
}

double physical_memory_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long size = sysconf(_SC_PAGE_SIZE);
  return pages > 0 && size > 0 ? static_cast<double>(pages) * static_cast<double>(size) : 0.0;
}

void check_memory(const io::Scene& scene, const MemoryEstimate& estimate, double fraction) {
  const double mem = physical_memory_bytes();
  if (mem <= 0 || estimate.total_bytes() <= fraction * mem) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, " exceeds %.0f%% of this machine's %.1f GiB", 100 * fraction,
                mem / 1073741824.0);
  throw InputError({Diagnostic{scene.file, 0, 0, "geometry.spacing",
                               "the run would need about " + estimate.describe() + buf +
                                   "; coarsen the spacing, shrink the domain or use a larger "
                                   "machine"}});
}

}  // namespace ppm::simulation
