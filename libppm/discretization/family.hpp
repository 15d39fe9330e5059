// Peridynamic families as CSR, with per-bond arrays indexed like `neighbors`.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/types.hpp"
#include "discretization/points.hpp"

namespace ppm::discretization {

/// Family of every point: the neighbours of point i are neighbors[offsets[i] ..
/// offsets[i+1]), sorted ascending. Families are symmetric (j in H_i <=> i in H_j).
/// precut[b] = 1 when bond b crosses a pre-cut crack (kept in the family, broken from
/// the start, design §5). reverse[b] is the index of the opposite bond (j -> i).
struct Family {
  std::vector<Index> offsets;        ///< [N+1]
  std::vector<Index> neighbors;      ///< [nnz]
  std::vector<std::uint8_t> precut;  ///< [nnz] 1 = crosses a pre-cut crack
  std::vector<Index> reverse;        ///< [nnz] index of bond j->i

  Index num_points() const { return offsets.empty() ? 0 : static_cast<Index>(offsets.size()) - 1; }
  Index num_bonds() const { return static_cast<Index>(neighbors.size()); }
  Index begin(Index i) const { return offsets[i]; }
  Index end(Index i) const { return offsets[i + 1]; }
};

/// Options for family construction.
struct FamilyOptions {
  double horizon_ratio = 3.0;                         ///< m = delta / d
  std::array<bool, 3> periodic{false, false, false};  ///< periodic families per axis
  /// Lattice period per axis (number of points) where periodic; derived from the
  /// points' lattice extent when 0.
  std::array<std::int64_t, 3> period{0, 0, 0};
};

/// Integer lattice offsets o != 0 with sum(o_i^2) <= m^2 (1 + 1e-12), sorted
/// lexicographically: the stencil of one full family (design §6.1).
std::vector<std::array<std::int64_t, 3>> family_stencil(int dim, double horizon_ratio);

/// Builds families by integer lattice offsets (hash lookup of lattice indices):
/// O(N * stencil). Periodic axes wrap the lattice index. Fills offsets, neighbors,
/// reverse; precut is all zero (see cut_bonds in crack.hpp). Throws InputError when two
/// points share a lattice site, or when a period is smaller than the lattice extent or
/// than 2*floor(m)+1 (a family would then meet the same point twice).
Family build_families(const Points& points, const FamilyOptions& options);

/// Reference bond vector xi = x_j - x_i of bond b = (i -> j), minimum-image on
/// periodic axes (needs the same options as build_families). On a periodic axis xi is
/// d times the minimum-image lattice offset. Cost: O(1) when every periodic axis has
/// an explicit period; a periodic axis with period 0 makes each call scan the lattice
/// extent (O(N)), so per-bond callers should pass resolved_options(points, options).
void bond_vector(const Points& points, const FamilyOptions& options, Index i, Index j, double* xi);

/// Lattice period per axis as build_families uses it: options.period where given, the
/// lattice extent (max - min + 1) on periodic axes with period 0, 0 on open axes.
std::array<std::int64_t, 3> lattice_periods(const Points& points, const FamilyOptions& options);

/// `options` with every periodic axis' period made explicit (lattice_periods): the same
/// families, and O(1) bond_vector calls.
FamilyOptions resolved_options(const Points& points, const FamilyOptions& options);

/// The bonds of `family` no longer than `radius` [m] (|xi| <= radius (1 + 1e-12), xi by
/// bond_vector with `options`), in family order: a family of its own (offsets, neighbors,
/// precut, reverse), and per bond of it the index of the same bond in `family` (`parent`,
/// resized). The bond preconditioner's reduced stencil (linear: pcg_bond, issue 8).
Family sub_family(const Points& points, const Family& family, const FamilyOptions& options,
                  double radius, std::vector<Index>& parent);

/// Points cut off from every support (a fragment, issue 3): the connected components of
/// the graph whose edges are the unbroken bonds (i - j joined where bond i -> j is not
/// broken[b]), and per point 1 where its component holds no anchored point (anchored[i] =
/// 1: a point with a prescribed displacement component). With no anchored point at all
/// the largest component (the one with the smallest point index among equals) counts as
/// anchored, so a body held only by forces keeps its main part. A point with every bond
/// broken is a component of its own. Deterministic, O(N + bonds) (union-find).
/// broken: [num_bonds], anchored: [N]; throws InputError on other lengths.
std::vector<std::uint8_t> detached_points(const Family& family,
                                          std::span<const std::uint8_t> broken,
                                          std::span<const std::uint8_t> anchored);

}  // namespace ppm::discretization
