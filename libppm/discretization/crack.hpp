// Pre-cut crack geometry and the bond-crossing test (design §5, §6.2).
#pragma once

#include <string>
#include <vector>

#include "core/types.hpp"
#include "discretization/family.hpp"

namespace ppm::discretization {

/// A pre-cut crack. 2D: an open polyline (vertices). 3D: a triangulated surface
/// (vertices + triangles); a planar polygon is triangulated as a fan on input.
struct Crack {
  std::string name;
  int dim = 2;
  std::vector<Vec3> vertices;
  std::vector<std::array<Index, 3>> triangles;  ///< 3D only
};

/// Crack from a 2D polyline (>= 2 vertices, z ignored) or a 3D planar polygon
/// (>= 3 vertices, fan-triangulated from vertex 0, so it must be convex or star-shaped
/// from vertex 0). Throw InputError on too few vertices.
Crack crack_from_polyline(std::string name, std::vector<Vec3> vertices);
Crack crack_from_polygon(std::string name, std::vector<Vec3> vertices);

/// True when the segment [a, b] (dim coordinates each) crosses the crack. The test is
/// exact (adaptive exact orientation predicates, no tolerance), design §5. Touching
/// rule: 2D, a bond that meets a polyline segment in one point counts, whether that
/// point is an end point of the bond, an end point (tip) of the crack or a polyline
/// vertex; a bond collinear with a segment does not cut that segment (overlapping or
/// not). 3D, a bond that meets a closed crack triangle (edges and vertices included)
/// in one point counts; a bond lying in a triangle's plane does not cut it. Points
/// never lie on cracks in practice (cracks are placed between lattice rows).
bool segment_crosses(const Crack& crack, const double* a, const double* b, int dim);

/// Sets family.precut[b] = 1 for every bond crossing any crack (both directed bonds
/// i->j and j->i) and returns the number of cut bonds per crack, counted as undirected
/// bonds (pairs i < j; the family holds twice as many flagged entries). A bond crossing
/// two cracks counts for both. On periodic axes a bond is cut when either of its two
/// minimum-image segments (from x_i and from x_j) crosses. Precut flags already set
/// are kept (the call only adds cuts). Throws InputError on a crack whose dimension
/// differs from the points'.
std::vector<Index> cut_bonds(const Points& points, const FamilyOptions& options,
                             const std::vector<Crack>& cracks, Family& family);

}  // namespace ppm::discretization
