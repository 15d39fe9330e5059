// model.h5 (design §5; schema in docs/file-schema.md): the points, node sets,
// families with pre-cut bonds and crack geometry that ppm-pre writes and ppm-solve reads.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "discretization/crack.hpp"
#include "discretization/family.hpp"
#include "discretization/points.hpp"

namespace ppm::io {

/// Schema version written into every file (root attribute `schema_version`); readers
/// refuse files with a newer version (docs/file-schema.md, "Stability").
inline constexpr int kSchemaVersion = 1;

struct Model {
  discretization::Points points;
  discretization::Family family;
  std::map<std::string, std::vector<Index>> sets;  ///< sorted point indices
  std::vector<discretization::Crack> cracks;
  double horizon = 0.0;  ///< delta [m]
  std::array<bool, 3> periodic{false, false, false};
  std::array<std::int64_t, 3> period{0, 0, 0};
  std::vector<std::string> material_names;  ///< region index -> material name
  std::string scene_text;                   ///< resolved scene that built the model
  std::string ppm_version;
};

/// Writes model.h5 atomically (to `path + ".tmp"`, renamed on success). Checks the
/// model first as read_model checks a file. Throws ppm::InputError (a ppm::Error) on an
/// inconsistent model or an I/O failure, leaving no temporary file and any existing
/// `path` untouched.
void write_model(const std::string& path, const Model& model);

/// Reads and checks model.h5: schema version, every dataset's presence, type and
/// shape, index ranges (neighbors in [0, N), offsets monotone, sets in range). A
/// missing, truncated or foreign file throws ppm::InputError naming the file and the
/// dataset.
Model read_model(const std::string& path);

/// Bond index of the reverse bond (j -> i) of every bond (i -> j), by binary search in
/// the sorted rows. Throws ppm::InputError{file, "/families/neighbors"} when the family
/// is not symmetric.
std::vector<Index> reverse_bonds(const discretization::Family& family, const std::string& file);

namespace h5 {
class File;
}

namespace detail {
// Shared by model_file.cpp and results_file.cpp (results.h5 holds a model under /model).

/// Checks an in-memory model as read_model checks a file (same messages, keys relative
/// to `base`); throws ppm::InputError naming `file`.
void check_model(const Model& model, const std::string& file, const std::string& base);
/// Checks the root attribute schema_version of `object` (present, 1..kSchemaVersion) and,
/// when present, that attribute ppm_file equals `kind` ("model" or "results").
void check_schema(const h5::File& file, const std::string& object, const std::string& kind);
/// Writes the model's datasets and attributes below group `base` ("/" or "/model").
/// `model` must have passed check_model; empty lattice / reverse arrays are derived.
void write_model_group(h5::File& file, const std::string& base, const Model& model);
/// Reads and checks the model stored below `base`.
Model read_model_group(const h5::File& file, const std::string& base);

}  // namespace detail
}  // namespace ppm::io
