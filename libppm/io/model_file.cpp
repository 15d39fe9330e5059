// model.h5 writer and checked reader (design §5; the schema is docs/file-schema.md).
// The same checks guard both directions: write_model refuses an inconsistent model
// before it creates anything, and read_model refuses any file that does not hold one.
#include "io/model_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <system_error>

#include "config.hpp"
#include "core/error.hpp"
#include "io/hdf5_file.hpp"

namespace ppm::io {
namespace {

using h5::join;

/// Throws InputError{file, key, message}: the single exit of every check below.
[[noreturn]] void fail(const std::string& file, const std::string& key,
                       const std::string& message) {
  throw InputError(std::vector<Diagnostic>{Diagnostic{file, 0, 0, key, message}});
}

std::string str(Index v) {
  return std::to_string(v);
}

/// Set and field names become HDF5 link names: non-empty, no '/', not "." or "..".
bool valid_link_name(const std::string& name) {
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
         name.find('\0') == std::string::npos;
}

/// Checks of one model's arrays, with keys relative to `base`.
class ModelChecker {
 public:
  ModelChecker(const std::string& file, const std::string& base) : file_(file), base_(base) {}

  [[noreturn]] void fail(const std::string& rel, const std::string& message) const {
    io::fail(file_, join(base_, rel), message);
  }

  void require_length(const std::string& rel, Index found, Index want,
                      const std::string& what) const {
    if (found != want) {
      fail(rel, "expected " + str(want) + " " + what + ", found " + str(found));
    }
  }

  void header(const Model& m) const {
    const auto& p = m.points;
    if (!valid_dimension(p.dim)) fail("", "dimension must be 2 or 3, found " + str(p.dim));
    if (!(std::isfinite(p.spacing) && p.spacing > 0)) {
      fail("", "spacing must be positive and finite, found " + std::to_string(p.spacing));
    }
    if (!(std::isfinite(m.horizon) && m.horizon > 0)) {
      fail("", "horizon must be positive and finite, found " + std::to_string(m.horizon));
    }
    for (double o : p.origin) {
      if (!std::isfinite(o)) fail("", "origin must be finite");
    }
    for (int a = 0; a < 3; ++a) {
      if (m.period[a] < 0) fail("", "period must be >= 0, found " + str(m.period[a]));
    }
  }

  void points(const Model& m) const {
    const auto& p = m.points;
    const Index n = p.size();
    const Index dim = p.dim;
    require_length("points/x", static_cast<Index>(p.x.size()), n * dim,
                   "values (N x dimension, N = " + str(n) + " from points/volume)");
    if (!p.lattice.empty()) {
      require_length("points/lattice", static_cast<Index>(p.lattice.size()), n * dim,
                     "values (N x dimension)");
    }
    require_length("points/region", static_cast<Index>(p.region.size()), n, "values (N)");
    for (Index i = 0; i < n; ++i) {
      if (!(std::isfinite(p.volume[i]) && p.volume[i] > 0)) {
        fail("points/volume", "volume of point " + str(i) + " must be positive and finite, found " +
                                  std::to_string(p.volume[i]));
      }
    }
    for (Index k = 0; k < n * dim; ++k) {
      if (!std::isfinite(p.x[k])) {
        fail("points/x",
             "coordinate " + str(k % dim) + " of point " + str(k / dim) + " is not finite");
      }
    }
    const auto materials = static_cast<Index>(m.material_names.size());
    for (Index i = 0; i < n; ++i) {
      const Index r = p.region[i];
      if (r < 0 || (materials > 0 && r >= materials)) {
        fail("points/region", "region " + str(r) + " of point " + str(i) +
                                  " is not a material index in [0, " + str(materials) +
                                  ") (material_names)");
      }
    }
  }

  void family(const Model& m) const {
    const Index n = m.points.size();
    const auto& f = m.family;
    const auto& off = f.offsets;
    const Index nnz = f.num_bonds();
    require_length("families/offsets", static_cast<Index>(off.size()), n + 1, "values (N + 1)");
    if (off[0] != 0) fail("families/offsets", "offsets[0] must be 0, found " + str(off[0]));
    for (Index i = 0; i < n; ++i) {
      if (off[i + 1] < off[i]) {
        fail("families/offsets", "offsets must be non-decreasing: offsets[" + str(i + 1) +
                                     "] = " + str(off[i + 1]) + " < offsets[" + str(i) +
                                     "] = " + str(off[i]));
      }
    }
    if (off[n] != nnz) {
      fail("families/offsets", "offsets[N] = " + str(off[n]) +
                                   " must equal the number of bonds (length of "
                                   "families/neighbors) " +
                                   str(nnz));
    }
    for (Index i = 0; i < n; ++i) {
      for (Index b = off[i]; b < off[i + 1]; ++b) {
        const Index j = f.neighbors[b];
        if (j < 0 || j >= n) {
          fail("families/neighbors", "neighbor " + str(j) + " of bond " + str(b) + " (point " +
                                         str(i) + ") is out of range [0, " + str(n) + ")");
        }
        if (j == i) fail("families/neighbors", "point " + str(i) + " is its own neighbor");
        if (b > off[i] && f.neighbors[b - 1] >= j) {
          fail("families/neighbors", "neighbors of point " + str(i) +
                                         " are not sorted ascending and unique at bond " + str(b));
        }
      }
    }
    require_length("families/precut", static_cast<Index>(f.precut.size()), nnz,
                   "values (one per bond)");
    for (Index b = 0; b < nnz; ++b) {
      if (f.precut[b] > 1) {
        fail("families/precut",
             "flag of bond " + str(b) + " must be 0 or 1, found " + str(f.precut[b]));
      }
    }
    if (f.reverse.empty()) return;  // derived on write / read
    require_length("families/reverse", static_cast<Index>(f.reverse.size()), nnz,
                   "values (one per bond)");
    for (Index i = 0; i < n; ++i) {
      for (Index b = off[i]; b < off[i + 1]; ++b) {
        const Index j = f.neighbors[b];
        const Index r = f.reverse[b];
        if (r < off[j] || r >= off[j + 1] || f.neighbors[r] != i) {
          fail("families/reverse", "reverse[" + str(b) + "] = " + str(r) + " is not the bond " +
                                       str(j) + " -> " + str(i));
        }
      }
    }
  }

  void sets(const Model& m) const {
    const Index n = m.points.size();
    for (const auto& [name, indices] : m.sets) {
      if (!valid_link_name(name)) fail("sets", "invalid set name '" + name + "'");
      const std::string key = "sets/" + name;
      for (std::size_t k = 0; k < indices.size(); ++k) {
        if (indices[k] < 0 || indices[k] >= n) {
          fail(key, "point index " + str(indices[k]) + " is out of range [0, " + str(n) + ")");
        }
        if (k > 0 && indices[k - 1] >= indices[k]) {
          fail(key, "point indices must be sorted ascending and unique (entry " + str(k) + ")");
        }
      }
    }
  }

  void cracks(const Model& m) const {
    for (std::size_t k = 0; k < m.cracks.size(); ++k) {
      const auto& c = m.cracks[k];
      const std::string key = "cracks/" + std::to_string(k);
      if (!valid_dimension(c.dim)) fail(key, "crack dim must be 2 or 3, found " + str(c.dim));
      const auto nv = static_cast<Index>(c.vertices.size());
      for (const auto& v : c.vertices) {
        for (double x : v) {
          if (!std::isfinite(x)) fail(key + "/vertices", "vertex coordinates must be finite");
        }
      }
      if (c.dim == 2) {
        if (nv < 2) fail(key + "/vertices", "a 2-D crack (polyline) needs at least 2 vertices");
        if (!c.triangles.empty()) fail(key + "/triangles", "a 2-D crack has no triangles");
      } else {
        if (c.triangles.empty()) fail(key + "/triangles", "a 3-D crack needs triangles");
      }
      for (std::size_t t = 0; t < c.triangles.size(); ++t) {
        for (Index v : c.triangles[t]) {
          if (v < 0 || v >= nv) {
            fail(key + "/triangles", "vertex index " + str(v) + " of triangle " +
                                         std::to_string(t) + " is out of range [0, " + str(nv) +
                                         ")");
          }
        }
      }
    }
  }

 private:
  const std::string& file_;
  const std::string& base_;
};

/// Lattice indices round((x - origin) / d), for files without /points/lattice.
std::vector<std::int64_t> derive_lattice(const discretization::Points& p) {
  std::vector<std::int64_t> lattice(p.x.size());
  const auto dim = static_cast<std::size_t>(p.dim);
  for (std::size_t k = 0; k < p.x.size(); ++k) {
    lattice[k] = std::llround((p.x[k] - p.origin[k % dim]) / p.spacing);
  }
  return lattice;
}

std::int64_t as_flag(bool b) {
  return b ? 1 : 0;
}

}  // namespace

std::vector<Index> reverse_bonds(const discretization::Family& family, const std::string& file) {
  const Index n = family.num_points();
  const Index nnz = family.num_bonds();
  std::vector<Index> reverse(static_cast<std::size_t>(nnz), -1);
  // Rows are sorted, so the reverse bond of (i -> j) is found by binary search in row j.
  // The first asymmetric bond (smallest index) is reported, the same with any threads.
  Index bad = nnz;
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic, 256) reduction(min : bad)
#endif
  for (Index i = 0; i < n; ++i) {
    for (Index b = family.offsets[i]; b < family.offsets[i + 1]; ++b) {
      const Index j = family.neighbors[b];
      const auto first = family.neighbors.begin() + family.offsets[j];
      const auto last = family.neighbors.begin() + family.offsets[j + 1];
      const auto it = std::lower_bound(first, last, i);
      if (it == last || *it != i) {
        bad = std::min(bad, b);
      } else {
        reverse[b] = static_cast<Index>(it - family.neighbors.begin());
      }
    }
  }
  if (bad < nnz) {
    const auto row = std::upper_bound(family.offsets.begin(), family.offsets.end(), bad) -
                     family.offsets.begin() - 1;
    fail(file, "/families/neighbors",
         "family is not symmetric: bond " + str(bad) + " (" + str(row) + " -> " +
             str(family.neighbors[bad]) + ") has no reverse bond");
  }
  return reverse;
}

namespace detail {

void check_model(const Model& model, const std::string& file, const std::string& base) {
  ModelChecker check(file, base);
  check.header(model);
  check.points(model);
  check.family(model);
  check.sets(model);
  check.cracks(model);
}

void check_schema(const h5::File& file, const std::string& object, const std::string& kind) {
  if (!file.has_attribute(object, "schema_version")) {
    file.fail(object, "not a ppm " + kind +
                          " file: attribute 'schema_version' missing (a foreign HDF5 file?)");
  }
  const std::int64_t version = file.read_attribute_i64(object, "schema_version");
  if (version > kSchemaVersion) {
    file.fail(object, "written with schema version " + std::to_string(version) +
                          ", newer than this build of ppm reads (" +
                          std::to_string(kSchemaVersion) + "): update ppm");
  }
  if (version < 1) file.fail(object, "invalid schema_version " + std::to_string(version));
  if (file.has_attribute(object, "ppm_file")) {
    const std::string found = file.read_attribute_string(object, "ppm_file");
    if (found != kind) {
      file.fail(object, "this is a ppm " + found + " file, expected a " + kind + " file");
    }
  }
}

void write_model_group(h5::File& file, const std::string& base, const Model& model) {
  const auto& p = model.points;
  const auto& f = model.family;
  file.create_group(base);
  file.write_attribute(base, "schema_version", static_cast<std::int64_t>(kSchemaVersion));
  file.write_attribute(base, "ppm_file", std::string("model"));
  file.write_attribute(base, "ppm_version",
                       model.ppm_version.empty() ? std::string(PPM_VERSION) : model.ppm_version);
  file.write_attribute(base, "dimension", static_cast<std::int64_t>(p.dim));
  file.write_attribute(base, "spacing", p.spacing);
  file.write_attribute(base, "horizon", model.horizon);
  file.write_attribute(base, "origin", std::span<const double>(p.origin));
  const std::array<std::int64_t, 3> periodic{as_flag(model.periodic[0]), as_flag(model.periodic[1]),
                                             as_flag(model.periodic[2])};
  file.write_attribute(base, "periodic", std::span<const std::int64_t>(periodic));
  file.write_attribute(base, "period", std::span<const std::int64_t>(model.period));
  file.write_attribute(base, "num_points", static_cast<std::int64_t>(p.size()));
  file.write_attribute(base, "num_bonds", static_cast<std::int64_t>(f.num_bonds()));
  file.write_attribute(base, "material_names", model.material_names);
  file.write_attribute(base, "scene", model.scene_text);

  const Index dim = p.dim;
  file.write(join(base, "points/x"), std::span<const double>(p.x), dim);
  file.write(join(base, "points/volume"), std::span<const double>(p.volume));
  file.write(join(base, "points/region"), std::span<const std::int32_t>(p.region));
  if (p.lattice.empty()) {
    const auto lattice = derive_lattice(p);
    file.write(join(base, "points/lattice"), std::span<const std::int64_t>(lattice), dim);
  } else {
    file.write(join(base, "points/lattice"), std::span<const std::int64_t>(p.lattice), dim);
  }

  file.write(join(base, "families/offsets"), std::span<const Index>(f.offsets));
  file.write(join(base, "families/neighbors"), std::span<const Index>(f.neighbors));
  file.write(join(base, "families/precut"), std::span<const std::uint8_t>(f.precut));
  if (f.reverse.empty()) {
    const auto reverse = reverse_bonds(f, file.path());
    file.write(join(base, "families/reverse"), std::span<const Index>(reverse));
  } else {
    file.write(join(base, "families/reverse"), std::span<const Index>(f.reverse));
  }

  file.create_group(join(base, "sets"));
  for (const auto& [name, indices] : model.sets) {
    file.write(join(base, "sets/" + name), std::span<const Index>(indices));
  }

  file.create_group(join(base, "cracks"));
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  static_assert(sizeof(std::array<Index, 3>) == 3 * sizeof(Index));
  for (std::size_t k = 0; k < model.cracks.size(); ++k) {
    const auto& c = model.cracks[k];
    const std::string group = join(base, "cracks/" + std::to_string(k));
    file.create_group(group);
    file.write_attribute(group, "name", c.name);
    file.write_attribute(group, "dim", static_cast<std::int64_t>(c.dim));
    file.write(join(group, "vertices"),
               std::span<const double>(c.vertices.empty() ? nullptr : c.vertices[0].data(),
                                       3 * c.vertices.size()),
               3);
    file.write(join(group, "triangles"),
               std::span<const Index>(c.triangles.empty() ? nullptr : c.triangles[0].data(),
                                      3 * c.triangles.size()),
               3);
  }
}

Model read_model_group(const h5::File& file, const std::string& base) {
  const std::string& name = file.path();
  ModelChecker check(name, base);
  file.require_group(base);
  check_schema(file, base, "model");

  Model m;
  auto& p = m.points;
  const std::int64_t dim = file.read_attribute_i64(base, "dimension");
  if (!valid_dimension(static_cast<int>(dim))) {
    file.fail(base, "attribute 'dimension' must be 2 or 3, found " + std::to_string(dim));
  }
  p.dim = static_cast<int>(dim);
  p.spacing = file.read_attribute_f64(base, "spacing");
  m.horizon = file.read_attribute_f64(base, "horizon");
  const auto origin = file.read_attribute_f64s(base, "origin", 3);
  std::copy(origin.begin(), origin.end(), p.origin.begin());
  const auto periodic = file.read_attribute_i64s(base, "periodic", 3);
  for (int a = 0; a < 3; ++a) {
    if (periodic[a] != 0 && periodic[a] != 1) {
      file.fail(base, "attribute 'periodic' must hold 0 or 1 per axis");
    }
    m.periodic[a] = periodic[a] == 1;
  }
  const auto period = file.read_attribute_i64s(base, "period", 3);
  std::copy(period.begin(), period.end(), m.period.begin());
  m.ppm_version = file.read_attribute_string(base, "ppm_version");
  m.material_names = file.read_attribute_strings(base, "material_names");
  m.scene_text = file.read_attribute_string(base, "scene");
  check.header(m);

  // N is the length of /points/volume; every per-point dataset must have N rows.
  p.volume = file.read_1d<double>(join(base, "points/volume"));
  const Index n = p.size();
  const auto require_rows = [&](const std::string& rel, Index rows, Index want,
                                const std::string& what) {
    if (rows != want) {
      file.fail(join(base, rel),
                "expected " + str(want) + " rows (" + what + "), found " + str(rows));
    }
  };
  auto x = file.read<double>(join(base, "points/x"), 2, dim);
  require_rows("points/x", x.rows, n, "N, from points/volume");
  p.x = std::move(x.values);
  p.region = file.read_1d<std::int32_t>(join(base, "points/region"));
  require_rows("points/region", static_cast<Index>(p.region.size()), n, "N, from points/volume");
  if (file.exists(join(base, "points/lattice"))) {
    auto lattice = file.read<std::int64_t>(join(base, "points/lattice"), 2, dim);
    require_rows("points/lattice", lattice.rows, n, "N, from points/volume");
    p.lattice = std::move(lattice.values);
  }
  check.points(m);
  if (p.lattice.empty()) p.lattice = derive_lattice(p);

  auto& f = m.family;
  f.offsets = file.read_1d<Index>(join(base, "families/offsets"));
  require_rows("families/offsets", static_cast<Index>(f.offsets.size()), n + 1, "N + 1");
  f.neighbors = file.read_1d<Index>(join(base, "families/neighbors"));
  f.precut = file.read_1d<std::uint8_t>(join(base, "families/precut"));
  if (file.exists(join(base, "families/reverse"))) {
    f.reverse = file.read_1d<Index>(join(base, "families/reverse"));
  }
  check.family(m);
  if (f.reverse.empty()) f.reverse = reverse_bonds(f, name);
  // Informative counts (for h5ls/h5py users); when present they must agree.
  const std::pair<const char*, Index> counts[] = {{"num_points", n}, {"num_bonds", f.num_bonds()}};
  for (const auto& [attr, want] : counts) {
    if (file.has_attribute(base, attr) && file.read_attribute_i64(base, attr) != want) {
      file.fail(base, std::string("attribute '") + attr +
                          "' = " + str(file.read_attribute_i64(base, attr)) +
                          " disagrees with the data (" + str(want) + ")");
    }
  }

  const std::string sets = join(base, "sets");
  for (const auto& set : file.children(sets)) {
    m.sets[set] = file.read_1d<Index>(join(sets, set));
  }
  check.sets(m);

  const std::string cracks = join(base, "cracks");
  const auto crack_names = file.children(cracks);
  m.cracks.resize(crack_names.size());
  for (std::size_t k = 0; k < crack_names.size(); ++k) {
    const std::string group = join(cracks, std::to_string(k));
    if (!file.is_group(group)) {
      file.fail(cracks, "cracks must be groups named 0 .. " +
                            std::to_string(crack_names.size() - 1) + "; missing " + group);
    }
    auto& c = m.cracks[k];
    c.name = file.read_attribute_string(group, "name");
    c.dim = static_cast<int>(file.read_attribute_i64(group, "dim"));
    const auto vertices = file.read<double>(join(group, "vertices"), 2, 3);
    c.vertices.resize(static_cast<std::size_t>(vertices.rows));
    std::copy(vertices.values.begin(), vertices.values.end(),
              c.vertices.empty() ? nullptr : c.vertices[0].data());
    const auto triangles = file.read<Index>(join(group, "triangles"), 2, 3);
    c.triangles.resize(static_cast<std::size_t>(triangles.rows));
    std::copy(triangles.values.begin(), triangles.values.end(),
              c.triangles.empty() ? nullptr : c.triangles[0].data());
  }
  check.cracks(m);
  return m;
}

}  // namespace detail

void write_model(const std::string& path, const Model& model) {
  detail::check_model(model, path, "/");
  const std::string tmp = path + ".tmp";
  bool created = false;
  try {
    h5::File file(tmp, h5::File::Mode::create);
    created = true;
    detail::write_model_group(file, "/", model);
    file.close();
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) fail(path, "/", "cannot rename " + tmp + " to " + path + ": " + ec.message());
  } catch (...) {
    if (created) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
    }
    throw;
  }
}

Model read_model(const std::string& path) {
  const h5::File file(path, h5::File::Mode::read);
  return detail::read_model_group(file, "/");
}

}  // namespace ppm::io
