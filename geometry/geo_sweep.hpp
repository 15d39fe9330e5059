// Sweeping a directory of .geo files (gmsh's tutorials and demos, package gmsh-doc):
// which files define a closed 2D or 3D domain, and whether each of those discretizes.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/types.hpp"

namespace ppm::geometry {

struct SweepEntry {
  enum class Outcome {
    taken,    ///< defines a closed domain and was filled with lattice points
    skipped,  ///< defines no closed domain, or gmsh itself cannot read it (reason says why)
    failed    ///< defines a domain but discretizing it threw (reason holds the error)
  };
  std::string file;
  Outcome outcome = Outcome::skipped;
  std::string reason;
  int dim = 0;
  double spacing = 0.0;  ///< lattice spacing used [m]
  Index points = 0;
  double measure = 0.0;  ///< meshed area/volume of the domain
  double seconds = 0.0;  ///< wall time of reading, meshing and filling
};

struct SweepOptions {
  Index target_points_2d = 4000;  ///< spacing chosen so the bounding box holds about this many
  Index target_points_3d = 8000;
  /// When > 0, the spacing is instead the bounding box's largest extent divided by this
  /// (40: 40 lattice sites along the longest side), raised where needed so that the box
  /// holds at most max_points lattice sites.
  Index points_along_extent = 0;
  Index max_points = 100000;
  bool recursive = true;
  /// Files skipped without being opened, each (path relative to the directory, reason):
  /// e.g. files whose meshing is too slow for a test.
  std::vector<std::pair<std::string, std::string>> skip;
};

/// Every *.geo file under `directory` (sorted by path), probed with gmsh and, when it
/// defines a domain -- surfaces in the plane z = 0 (2D) or volumes (3D) -- loaded and
/// filled at a spacing giving about the target number of lattice sites in its bounding
/// box (or, with points_along_extent, along its longest side). A file gmsh reports errors for is
/// skipped with gmsh's message (tutorial files may include others, call ONELAB or need plugins); so
/// is one with only curves, or with non-planar surfaces and no volume. Never throws for a file's
/// content.
std::vector<SweepEntry> sweep_geo_files(const std::string& directory, const SweepOptions& options);

/// "taken"/"skipped"/"failed".
const char* to_string(SweepEntry::Outcome outcome);

}  // namespace ppm::geometry
