// Bond-based (PMB) linearized stiffness on the delta stencil: the preconditioner that
// pcg_bond (linalg/preconditioned_cg.hpp) factorizes once for the 3D correspondence
// tangent (issue 8). Per unbroken bond b = (i -> j), with xi = x_j - x_i (minimum image
// on periodic axes) and c_ij = (c_i + c_j) / 2 the pair's micromodulus,
//   K_ii += c_ij V_i V_j (xi (x) xi) / |xi|^3,   K_ij -= c_ij V_i V_j (xi (x) xi) / |xi|^3,
// i.e. the Hessian of W = 1/4 sum_i sum_j c_ij (xi . eta)^2 / |xi|^3 V_i V_j (the PMB
// energy linearized about the reference state). It has the sign of f_int (SPD up to
// rigid-body modes), so with Dirichlet rows eliminated it is SPD where the family
// graph of unbroken bonds pins every point.
#pragma once

#include <cstdint>
#include <span>

#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"

namespace ppm::physics {

/// Pattern of the delta-stencil stiffness: point i couples to itself and its family
/// (all bonds, broken included, so the pattern survives breakage), dim x dim blocks.
linalg::CsrMatrix bond_stiffness_pattern(const discretization::Points& points,
                                         const discretization::Family& family);

/// The same one-hop pattern with blocks of `block` dofs per point (1: the flow's
/// conductance preconditioner, Flow::conductance_matrix).
linalg::CsrMatrix family_pattern(const discretization::Family& family, int block);

/// Fills `k` (which must have bond_stiffness_pattern()) with the stiffness above.
/// `broken[b]` = 1 drops bond b (both directions must agree); empty means no bond is
/// broken. `micromodulus[i]` is c of point i's material [Pa/m^(dim+1)]
/// (material::micromodulus). `threads` OpenMP threads over rows; each row is summed
/// in family order, so the result does not depend on the thread count.
void bond_stiffness(const discretization::Points& points, const discretization::Family& family,
                    const discretization::FamilyOptions& family_options,
                    std::span<const std::uint8_t> broken, std::span<const double> micromodulus,
                    linalg::CsrMatrix& k, int threads = 1);

}  // namespace ppm::physics
