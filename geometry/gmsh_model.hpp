// A gmsh model read into plain data (no gmsh or CGAL types): the boundary mesh of every
// entity, the bounding entities of every top-dimensional cell and the physical groups.
// Only gmsh_model.cpp includes <gmsh.h>.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace ppm::geometry {

/// One gmsh model entity (point, curve, surface or volume) and its mesh, with node
/// indices into GmshModel::nodes. Quadrangles are split into two triangles and
/// high-order elements keep only their corner nodes.
struct MeshEntity {
  int dim = 0;
  int tag = 0;
  std::vector<Index> nodes;                     ///< dim 0: the point's node(s)
  std::vector<std::array<Index, 2>> segments;   ///< dim 1: line elements
  std::vector<std::array<Index, 3>> triangles;  ///< dim 2: surface elements
  std::vector<int> boundary;  ///< tags of the bounding entities of dimension dim - 1
};

/// A gmsh physical group: name ("" when unnamed), dimension, tag, member entity tags.
struct PhysicalGroup {
  int dim = 0;
  int tag = 0;
  std::string name;
  std::vector<int> entities;
};

struct GmshModel {
  std::string file;         ///< the path as opened (for messages)
  int dim = 0;              ///< dimension of the domain: 2 (cells are surfaces) or 3 (volumes)
  std::vector<Vec3> nodes;  ///< mesh nodes, duplicates (equal coordinates) merged
  std::array<std::vector<MeshEntity>, 4> entities;  ///< by dimension, in gmsh's order
  std::vector<PhysicalGroup> physicals;

  /// The entity of this dimension and tag, or nullptr.
  const MeshEntity* find(int dim, int tag) const;
};

struct GmshReadOptions {
  int dim = 0;                 ///< 2, 3, or 0 = from the model (3 if it has volumes)
  double mesh_size_max = 0.0;  ///< Mesh.MeshSizeMax for meshing the boundary; 0 = gmsh's
};

/// Opens a .geo, .msh, .step/.stp, .brep or .iges/.igs file with the gmsh API (headless,
/// silent, without reading gmsh's configuration files) and meshes the boundary of the
/// domain (curves in 2D, surfaces in 3D) unless the file is a mesh (.msh). Serialized
/// by a process-wide mutex (gmsh is one global state). Throws InputError naming the
/// file for a missing file, an unknown extension, any error gmsh reports while reading
/// or meshing (the messages are quoted), a file without geometry, and a 2D domain that
/// does not lie in the plane z = 0.
GmshModel read_gmsh_model(const std::string& path, const GmshReadOptions& options);

/// What a gmsh file defines, without meshing it (for sweeping a directory of files).
struct GmshProbe {
  std::size_t volumes = 0, surfaces = 0, curves = 0;
  bool planar = false;            ///< the geometry lies in the plane z = 0
  Vec3 lo{0, 0, 0}, hi{0, 0, 0};  ///< gmsh's bounding box of the model
};

/// Opens the file like read_gmsh_model and reports its entities; same errors.
GmshProbe probe_gmsh_file(const std::string& path);

}  // namespace ppm::geometry
