// Thin interface to the CGAL code (cad_solid_2d.cpp, cad_solid_3d.cpp): inside tests for
// closed boundaries and distance tests to meshed entities. No CGAL type appears here, so
// only those two translation units pay CGAL's compile cost.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace ppm::geometry {

/// The closed region bounded by a boundary mesh: closed polygon loops in 2D (nested loops
/// are holes: even-odd rule), a closed triangle surface in 3D (nested shells are holes).
///
/// Boundary rule (deterministic, documented): a point counts as inside when it lies in
/// the bounded side or within `tol` (Euclidean) of the boundary, so the solid is closed
/// and every boundary point (outer or inner loop/shell) is inside. Away from the
/// boundary the decision is exact (CGAL's exact predicates), never a rounding accident.
class Solid {
 public:
  virtual ~Solid() = default;
  /// inside[i] = 1 when point i (coordinates x[i*dim .. i*dim+dim)) is inside, else 0.
  /// Thread-safe; parallel over points with OpenMP.
  virtual void classify(const double* x, Index n, int dim, std::uint8_t* inside) const = 0;
  /// The same decision for the lattice rows of a fill: point i of row r has coordinates
  /// (xs[i], rows[r*(dim-1) ..]), i.e. x along the row and y (2D) or y, z (3D) per row;
  /// inside[r*nx + i]. xs must be increasing. Solids may answer a whole row at once.
  virtual void classify_rows(const double* xs, Index nx, const double* rows, Index num_rows,
                             int dim, std::uint8_t* inside) const {
    std::vector<double> x(static_cast<std::size_t>(nx * dim));
    for (Index r = 0; r < num_rows; ++r) {
      for (Index i = 0; i < nx; ++i) {
        x[static_cast<std::size_t>(i * dim)] = xs[i];
        for (int c = 1; c < dim; ++c)
          x[static_cast<std::size_t>(i * dim + c)] = rows[r * (dim - 1) + c - 1];
      }
      classify(x.data(), nx, dim, inside + r * nx);
    }
  }
  /// The same decision for points grouped in rows of equal (y, z) (3D) / y (2D): row r
  /// holds the points row_start[r] .. row_start[r+1]-1, with x coordinates xs[k]
  /// non-decreasing along the row, and (y, z) / y at rows[r*(dim-1) ..]; inside[k].
  /// row_start has num_rows + 1 entries.
  virtual void classify_runs(const double* xs, const Index* row_start, const double* rows,
                             Index num_rows, int dim, std::uint8_t* inside) const {
    for (Index r = 0; r < num_rows; ++r)
      classify_rows(xs + row_start[r], row_start[r + 1] - row_start[r], rows + r * (dim - 1), 1,
                    dim, inside + row_start[r]);
  }
  /// Enclosed area (2D) / volume (3D) of the boundary mesh [m^dim].
  virtual double measure() const = 0;
  /// Number of closed loops (2D) / connected surface components (3D).
  virtual int components() const = 0;
  /// Axis-aligned bounding box of the boundary mesh.
  virtual std::array<Vec3, 2> bbox() const = 0;
};

/// Builds the 2D solid from boundary segments (node pairs into `nodes`, z ignored).
/// Assembles the segments into closed loops; throws InputError(file, ...) naming `what`
/// (e.g. "surface 3") when the segments do not form closed loops (an end point used by
/// an odd number of segments) or when there are none.
std::unique_ptr<Solid> make_solid_2d(const std::vector<Vec3>& nodes,
                                     const std::vector<std::array<Index, 2>>& segments, double tol,
                                     const std::string& file, const std::string& what);

/// The same decision as Solid::classify for a 2D solid made by make_solid_2d, computed
/// the slow way (CGAL Polygon_2::bounded_side on every loop, even-odd): for tests.
bool solid_2d_reference_contains(const Solid& solid, double x, double y);

/// Builds the 3D solid from boundary triangles: a CGAL Surface_mesh (orientation made
/// consistent), Side_of_triangle_mesh over an AABB tree. Throws InputError(file, ...)
/// naming `what` when the triangles do not form a closed surface (CGAL::is_closed), with
/// the number of border edges and one of their positions.
std::unique_ptr<Solid> make_solid_3d(const std::vector<Vec3>& nodes,
                                     const std::vector<std::array<Index, 3>>& triangles, double tol,
                                     const std::string& file, const std::string& what);

/// Mesh pieces of lower-dimensional entities (points, segments, triangles), for "points
/// near a physical group": distances through CGAL AABB trees.
class NearSet {
 public:
  virtual ~NearSet() = default;
  /// near[i] = 1 when point i lies within distance r (inclusive) of any piece.
  virtual void within(const double* x, Index n, int dim, double r, std::uint8_t* near) const = 0;
};

std::unique_ptr<NearSet> make_near_set(const std::vector<Vec3>& nodes,
                                       const std::vector<Index>& points,
                                       const std::vector<std::array<Index, 2>>& segments,
                                       const std::vector<std::array<Index, 3>>& triangles);

}  // namespace ppm::geometry
