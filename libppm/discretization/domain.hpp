// YAML-primitive domains and the lattice that fills them (the geometry/ library adds
// CAD domains from gmsh on top of the same lattice).
#pragma once

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/types.hpp"
#include "discretization/points.hpp"

namespace ppm::discretization {

struct BoxShape {
  Vec3 min{0, 0, 0};
  Vec3 max{0, 0, 0};
};
/// Closed polygon (2D), vertices in order; holes are separate shapes subtracted.
struct PolygonShape {
  std::vector<Vec3> vertices;
};
/// Disc (2D) or ball (3D).
struct SphereShape {
  Vec3 center{0, 0, 0};
  double radius = 0.0;
};
using Shape = std::variant<BoxShape, PolygonShape, SphereShape>;

/// A domain = union of `shapes` minus union of `holes`.
struct Domain {
  std::vector<Shape> shapes;
  std::vector<Shape> holes;
};

/// Inside test for a primitive. Boundary rule (documented, deterministic): a point
/// counts as inside when it is inside or within 1e-9*d of the boundary of a shape,
/// and as outside when within 1e-9*d of the boundary of a hole (closed shapes, open
/// holes).
bool inside(const Shape& shape, const double* x, int dim, double tol);
bool inside(const Domain& domain, const double* x, int dim, double tol);

/// Axis-aligned bounding box of a domain.
void bounding_box(const Domain& domain, int dim, Vec3& lo, Vec3& hi);

/// Fills a domain with lattice points of spacing d. The lattice is aligned to
/// `origin`: points sit at origin + d*(k + 1/2) per axis (cell centres), so that a
/// box [0, L] with L/d integer holds exactly (L/d)^dim points. Region 0 for all,
/// volume d^dim, lattice index k. The returned Points::origin is the centre of cell
/// k = 0, origin + d/2 per axis, so that x = Points::origin + d*k (points.hpp). Points
/// are numbered with x fastest, then y, then z. Throws InputError on invalid shapes
/// (box max <= min, polygon in 3D or with < 3 vertices, radius <= 0) or spacing.
Points fill_lattice(const Domain& domain, int dim, double spacing, const Vec3& origin);

}  // namespace ppm::discretization

namespace ppm::discretization {

/// Side of a domain's bounding box, for fictitious boundary layers.
enum class Side { x_min, x_max, y_min, y_max, z_min, z_max };

/// Appends a fictitious boundary layer of the given thickness outside `side` of the
/// domain's bounding box: the lattice points in the slab beyond that face (distance
/// to the face in (0, thickness], tolerance 1e-9*d) whose projection onto the face lies
/// inside the domain. The projection is sampled on the lattice: a layer point is added
/// in every lattice column (fixed transverse indices) that holds a point of `points`
/// inside the domain, and inherits the region of that column's outermost such point.
/// Sites already occupied (e.g. by an earlier layer) are skipped, so a layer on x_min
/// and one on y_min leave the corner empty. Points::origin must satisfy
/// x = origin + d*k (as fill_lattice returns). Returns the indices of the new points
/// (their own node set), sorted ascending.
std::vector<Index> add_boundary_layer(Points& points, const Domain& domain, Side side,
                                      double thickness);

}  // namespace ppm::discretization
