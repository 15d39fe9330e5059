// ppm-study's inputs: a sweep file (which scene, which scene keys take which values, how
// the error of a run is measured) and scene overrides by dotted key path.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

namespace ppm::study {

/// How the error of one run is measured (one column of the study table).
struct ErrorSpec {
  /// terzaghi: pressure against the series solution (oracles.md), max-norm / p0.
  /// field: a field component against an exact expression in t, x, y, z, max-norm
  ///   relative to max |exact| (e.g. the tension bar's displacement).
  /// field_finest: a field component against the finest run of the group at the last
  ///   output step, max_i |f_i - f_ref,i| / max_i |f_ref,i| (same lattice: a sweep of dt
  ///   or solver options; the temporal error without the spatial one).
  /// peak_load: peak |reaction| of a set, relative difference to the finest run.
  /// crack_path: Hausdorff distance [m] of the grown crack path to the finest run's,
  ///   from `ppm-post compare`.
  std::string kind;
  std::string name;  ///< column name (default: kind)
  // terzaghi
  double load = 0.0;        ///< q [Pa], the applied total stress
  std::string drained_set;  ///< the pressure-BC set on top; h = its lowest row - base
  bool has_base = false;    ///< base given (default: the lowest row - d/2)
  double base = 0.0;        ///< z of the impermeable base [m]
  // field
  std::string field;        ///< results field name (displacement, pressure, ...)
  int component = -1;       ///< field column (-1: 0); peak_load: reaction component
  std::string exact;        ///< expression in t, x, y, z
  std::string exclude_set;  ///< points not compared (field, field_finest)
  // peak_load
  std::string set;  ///< reaction set (default: the set that moves most)
  // crack_path
  bool include_precut = false;
};

/// One swept scene key and its values (YAML scalars or nodes, as written).
struct Parameter {
  std::string key;
  std::vector<YAML::Node> values;
};

struct Sweep {
  std::string file;   ///< the sweep file
  std::string scene;  ///< absolute path of the scene
  std::string name;   ///< study name (default: the sweep file's stem)
  std::vector<Parameter> parameters;
  bool zip = false;             ///< vary all parameters together (false: Cartesian product)
  std::string refine;           ///< parameter whose convergence order is reported
  bool finest_largest = false;  ///< the finest run has the largest `refine` value (m at fixed d)
  int threads = 1;              ///< ppm-solve --threads
  double timeout = 0.0;         ///< seconds per run; 0 = none
  std::vector<ErrorSpec> errors;
  std::vector<std::pair<std::string, YAML::Node>> fixed;  ///< `set:` overrides of every run
};

/// One run of the sweep: the value of every parameter (index into Parameter::values).
struct RunPoint {
  std::vector<std::size_t> index;
};

/// Reads and checks a sweep file; InputError naming the file and the key on a mistake.
Sweep load_sweep(const std::string& path);

/// The runs of a sweep, in order (product: the last parameter varies fastest).
std::vector<RunPoint> expand(const Sweep& sweep);

/// Sets `key` (dotted path, list items as `name[2]`: `boundary_conditions[1].pressure`)
/// in a scene document to `value`, creating mappings on the way. InputError when the
/// path runs through a scalar or past the end of a list.
void set_key(YAML::Node& root, const std::string& key, const YAML::Node& value,
             const std::string& file);

/// Loads a scene, makes its gmsh domain path absolute (so the derived scene may live
/// elsewhere), applies the overrides in order and returns the YAML text.
std::string derive_scene(const std::string& scene_path,
                         const std::vector<std::pair<std::string, YAML::Node>>& overrides);

/// A YAML scalar written back as text (numbers keep full precision as written).
std::string value_text(const YAML::Node& v);

}  // namespace ppm::study
