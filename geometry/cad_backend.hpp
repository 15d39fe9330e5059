// CAD domains for ppm-pre (design §5): a gmsh file (.geo, .msh, .step/.stp, .brep,
// .iges/.igs) filled with the lattice points of libppm (discretization::fill_lattice's
// lattice: points at origin + d*(k + 1/2), same Points layout and order), node sets from
// gmsh physical groups and pre-cut cracks from physical curves (2D) / surfaces (3D).
//
// How a domain is read. gmsh opens the file headless and meshes its boundary (curves in
// 2D, surfaces in 3D; a .msh is used as it is) with mesh size at most
// kMeshSizeFactor * d. Every top-dimensional entity (a surface in 2D, a volume in 3D) is a
// cell: the closed region bounded by its boundary entities' mesh (2D: closed polygon loops,
// nested loops are holes; 3D: a closed triangle surface, nested shells are holes; CGAL).
// The domain is the union of the cells. A file with no surface (2D) / no volume (3D) is
// read as one cell bounded by all its curves / surfaces, which must then close. A boundary
// that does not close is an InputError naming the file, the cell and where it is open.
//
// Boundary rule: a lattice point inside a cell or within 1e-9*d of its boundary mesh is
// inside (closed cells, like libppm's primitive shapes; unlike their holes, a CAD hole's
// boundary belongs to the domain). Curved boundaries are their meshes: the filled area /
// volume is that of the polygonal / polyhedral boundary.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "discretization/crack.hpp"
#include "discretization/points.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"

namespace ppm::geometry {

/// Boundary mesh size cap, in lattice spacings (Mesh.MeshSizeMax = factor * d): the
/// chord error of a curved boundary of radius R is then at most (factor*d)^2/(8R).
inline constexpr double kMeshSizeFactor = 2.0;

/// Distance within which a point belongs to a lower-dimensional physical group (a curve in
/// 2D, a surface in 3D, or points/curves in 3D), in lattice spacings: half a spacing, so a
/// boundary through the lattice's cell faces picks exactly the adjacent row/layer of
/// points; inclusive, with 1e-9*d slack against rounding.
inline constexpr double kPhysicalSetDistance = 0.5;

/// A gmsh file read and prepared for lattice filling. Immutable after load; its queries
/// are thread-safe.
class CadDomain {
 public:
  /// Opens and meshes the file (see above) for a dim-dimensional scene (dim = 0: the
  /// file's own dimension: 3 when it defines volumes or non-planar surfaces, else 2) at
  /// lattice spacing `spacing` [m]. Throws InputError naming the file.
  static std::shared_ptr<const CadDomain> load(const std::string& path, int dim, double spacing);
  ~CadDomain();
  CadDomain(const CadDomain&) = delete;
  CadDomain& operator=(const CadDomain&) = delete;

  const std::string& file() const;
  int dim() const;
  double spacing() const;
  /// Number of cells (surfaces in 2D, volumes in 3D; 1 for the no-cell fallback).
  int num_cells() const;
  /// Sum of the cells' enclosed areas / volumes [m^dim] (the meshed boundary's).
  double measure() const;
  /// Names of the physical groups ("#tag" for unnamed ones), each with its dimension.
  std::vector<std::pair<std::string, int>> physical_groups() const;

  /// The lattice points inside the domain: origin + d*(k + 1/2) per axis, x fastest, then
  /// y, then z (the order of discretization::fill_lattice); volume d^dim; region 0.
  discretization::Points fill(const Vec3& origin) const;

  /// Sorted indices of the points in the physical group(s) named `physical` (a name, or
  /// a tag written as digits when no group has that name; groups of several dimensions
  /// with one name give the union): for a group of the domain's dimension, the points
  /// inside its cells (same rule as fill); for a lower-dimensional one, the points within
  /// kPhysicalSetDistance * d of its mesh (CGAL AABB distance). Unknown name: InputError
  /// listing the groups the file defines.
  std::vector<Index> physical_points(const discretization::Points& points,
                                     const std::string& physical) const;

  /// A crack from a physical group: in 2D one physical curve (or several joined end to
  /// end) -> the open polyline of its mesh vertices in order, starting at the end with
  /// the smaller (x, y); in 3D a physical surface -> its triangulated mesh, or, for a
  /// planar mesh that tiles its convex hull (a meshed rectangle or disc), the fan of that
  /// hull (the same region in a few triangles: bond cutting is linear in the crack's
  /// triangles). InputError for a
  /// group of the wrong dimension, a branching, closed or disconnected curve, or an
  /// entity without mesh.
  discretization::Crack crack(const std::string& physical) const;

  struct Impl;

 private:
  explicit CadDomain(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// Path of a scene's gmsh domain file: GmshDomain::file relative to the scene file's
/// directory (the working directory for a scene without file); InputError when the
/// scene's domain is not a gmsh domain.
std::string gmsh_domain_path(const io::Scene& scene);

/// The backend that build_model uses for gmsh domains. Loaded files are cached (by path,
/// dimension and spacing) in the returned object's functions, so fill_domain,
/// physical_set and physical_crack of one scene read and mesh the file once.
/// fill_domain assigns regions like build_model: region 0, then each RegionSpec in
/// order (gmsh_physical through physical_points, selectors through
/// discretization::select); a physical surface (2D) / volume (3D) in physical_set gives
/// the points inside it, so region specs work the same through build_model.
simulation::CadBackend cad_backend();

}  // namespace ppm::geometry
