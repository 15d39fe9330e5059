// Partitioning of the points for distributed runs (issue 10, docs/parallel.md) and the
// local sub-model of one rank: its owned points plus the ghost points out to the
// tangent's stencil. Pure C++ (no MPI): every rank computes the same partition from the
// replicated model, so the partition needs no communication.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/types.hpp"
#include "discretization/family.hpp"
#include "discretization/points.hpp"

namespace ppm::parallel {

/// owner[g] = rank owning global point g, in [0, parts).
struct Partition {
  int parts = 1;
  std::vector<int> owner;
};

/// Recursive coordinate bisection: the point set is split across the longest axis of its
/// bounding box (ties: x before y before z) at the point count proportional to the number
/// of parts on each side (so any number of parts works), points ordered by (coordinate,
/// global index). Deterministic, a function of the coordinates only. parts >= 1.
Partition partition_rcb(const discretization::Points& points, int parts);

/// One rank's sub-model. Local points are the owned points and every point within
/// `ghost_hops` family hops of an owned point (2 hops = the 2 delta stencil of the
/// correspondence and flow tangents, all bonds, broken and pre-cut included), sorted by
/// global index, so local families keep the global neighbour order. The local family is
/// the global one restricted to local points: complete for owned points and ghosts within
/// ghost_hops - 1 hops (what owned rows of the residual and tangent read), truncated for
/// the outermost ghost layer (whose rows are never used).
struct LocalModel {
  discretization::Points points;
  discretization::Family family;       ///< local indices; precut copied from the global family
  std::vector<Index> global_point;     ///< [n_local] local -> global point
  std::vector<Index> global_bond;      ///< [local nnz] local bond -> global bond
  std::vector<std::uint8_t> owned;     ///< [n_local] 1 = owned by this rank
  std::vector<Index> owned_points;     ///< local indices of the owned points, ascending
  std::vector<Index> local_of_global;  ///< [N] global -> local point, -1 when not local
  Index num_local() const { return static_cast<Index>(global_point.size()); }
  Index num_owned() const { return static_cast<Index>(owned_points.size()); }
  Index num_ghosts() const { return num_local() - num_owned(); }
};

/// The sub-model of `rank` (see LocalModel). ghost_hops >= 1.
LocalModel build_local_model(const discretization::Points& points,
                             const discretization::Family& family, const Partition& partition,
                             int rank, int ghost_hops = 2);

/// PETSc numbering: ranks in order, each rank's owned points by ascending global index.
/// petsc_of_global[g] is that index; first[r] the first index of rank r (first[parts] = N);
/// global_of_petsc the inverse permutation.
struct Numbering {
  std::vector<Index> petsc_of_global;
  std::vector<Index> global_of_petsc;
  std::vector<Index> first;
};
Numbering make_numbering(const Partition& partition);

}  // namespace ppm::parallel
