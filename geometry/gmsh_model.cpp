// The only translation unit that talks to gmsh. gmsh keeps one global state, so every
// read runs under one mutex between gmsh::initialize and gmsh::finalize. Errors are not
// thrown by gmsh (General.AbortOnError = 0: an exception thrown from inside gmsh's .geo
// parser leaves the parser broken for every later file in the process); they are
// collected from gmsh's logger instead and turned into one InputError naming the file.
#include "geometry/gmsh_model.hpp"

#include <gmsh.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <unordered_map>

#include "core/error.hpp"

namespace ppm::geometry {

const MeshEntity* GmshModel::find(int d, int tag) const {
  if (d < 0 || d > 3) return nullptr;
  for (const auto& e : entities[static_cast<std::size_t>(d)])
    if (e.tag == tag) return &e;
  return nullptr;
}

namespace {

std::mutex& gmsh_mutex() {
  static std::mutex m;
  return m;
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

/// gmsh::initialize .. gmsh::finalize, with the logger capturing every message.
class GmshSession {
 public:
  explicit GmshSession(double mesh_size_max) {
    // No command-line arguments (gmsh's argument parser prints its usage and exits on
    // options it does not know) and no configuration files (gmshrc, gmsh-options).
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.AbortOnError", 0);
    gmsh::option::setNumber("General.NoPopup", 1);
    gmsh::option::setNumber("General.Verbosity", 2);  // errors and warnings only
    if (mesh_size_max > 0.0) gmsh::option::setNumber("Mesh.MeshSizeMax", mesh_size_max);
    gmsh::logger::start();
  }
  ~GmshSession() {
    try {
      gmsh::logger::stop();
      gmsh::finalize();
    } catch (...) {  // nothing sensible to do in a destructor
    }
  }
  GmshSession(const GmshSession&) = delete;
  GmshSession& operator=(const GmshSession&) = delete;

  /// Error messages logged since the last call.
  std::vector<std::string> new_errors() {
    std::vector<std::string> log;
    gmsh::logger::get(log);
    std::vector<std::string> errors;
    for (std::size_t k = seen_; k < log.size(); ++k)
      if (log[k].rfind("Error", 0) == 0) errors.push_back(log[k]);
    seen_ = log.size();
    return errors;
  }

 private:
  std::size_t seen_ = 0;
};

[[noreturn]] void fail(const std::string& file, const std::string& what,
                       const std::vector<std::string>& errors) {
  std::string msg = what;
  const std::size_t shown = std::min<std::size_t>(errors.size(), 5);
  for (std::size_t k = 0; k < shown; ++k) msg += (k == 0 ? ": " : "; ") + errors[k];
  if (errors.size() > shown)
    msg += "; ... (" + std::to_string(errors.size() - shown) + " more errors)";
  throw InputError(file, msg);
}

void check(GmshSession& session, const std::string& file, const std::string& what) {
  const auto errors = session.new_errors();
  if (!errors.empty()) fail(file, what, errors);
}

struct CoordKey {
  std::size_t operator()(const Vec3& v) const {
    std::size_t h = 1469598103934665603ull;
    for (double c : v) h = (h ^ std::hash<double>{}(c)) * 1099511628211ull;
    return h;
  }
};

GmshModel extract(GmshSession& session, const std::string& file, int dim) {
  GmshModel model;
  model.file = file;
  model.dim = dim;

  // Nodes, merged by exact coordinates (a .msh written by another tool may repeat them).
  std::vector<std::size_t> tags;
  std::vector<double> coord, param;
  gmsh::model::mesh::getNodes(tags, coord, param, -1, -1, false, false);
  std::unordered_map<std::size_t, Index> node_of_tag;
  std::unordered_map<Vec3, Index, CoordKey> node_of_coord;
  node_of_tag.reserve(tags.size());
  for (std::size_t k = 0; k < tags.size(); ++k) {
    const Vec3 x{coord[3 * k], coord[3 * k + 1], dim == 2 ? 0.0 : coord[3 * k + 2]};
    auto [it, fresh] = node_of_coord.emplace(x, static_cast<Index>(model.nodes.size()));
    if (fresh) model.nodes.push_back(x);
    node_of_tag[tags[k]] = it->second;
  }
  const auto node = [&](std::size_t tag) {
    const auto it = node_of_tag.find(tag);
    if (it == node_of_tag.end())
      throw InputError(file, "mesh element refers to missing node " + std::to_string(tag));
    return it->second;
  };

  for (int d = 0; d <= dim; ++d) {
    gmsh::vectorpair dim_tags;
    gmsh::model::getEntities(dim_tags, d);
    for (const auto& [ed, et] : dim_tags) {
      MeshEntity e;
      e.dim = ed;
      e.tag = et;
      std::vector<int> types;
      std::vector<std::vector<std::size_t>> elem_tags, elem_nodes;
      gmsh::model::mesh::getElements(types, elem_tags, elem_nodes, ed, et);
      for (std::size_t t = 0; t < types.size(); ++t) {
        std::string name;
        int edim = 0, order = 0, num_nodes = 0, num_primary = 0;
        std::vector<double> local;
        gmsh::model::mesh::getElementProperties(types[t], name, edim, order, num_nodes, local,
                                                num_primary);
        const auto& en = elem_nodes[t];
        for (std::size_t b = 0; b + static_cast<std::size_t>(num_nodes) <= en.size();
             b += static_cast<std::size_t>(num_nodes)) {
          if (edim == 0) {
            e.nodes.push_back(node(en[b]));
          } else if (edim == 1) {
            e.segments.push_back({node(en[b]), node(en[b + 1])});
          } else if (edim == 2 && num_primary == 3) {
            e.triangles.push_back({node(en[b]), node(en[b + 1]), node(en[b + 2])});
          } else if (edim == 2 && num_primary == 4) {
            const Index q[4] = {node(en[b]), node(en[b + 1]), node(en[b + 2]), node(en[b + 3])};
            e.triangles.push_back({q[0], q[1], q[2]});
            e.triangles.push_back({q[0], q[2], q[3]});
          }
          // Volume elements are not needed: cells are described by their boundary.
        }
      }
      if (d >= 1) {
        gmsh::vectorpair bnd;
        gmsh::model::getBoundary({{ed, et}}, bnd, false, false, false);
        for (const auto& [bd, bt] : bnd)
          if (bd == ed - 1) e.boundary.push_back(std::abs(bt));
      }
      model.entities[static_cast<std::size_t>(d)].push_back(std::move(e));
    }
  }

  gmsh::vectorpair groups;
  gmsh::model::getPhysicalGroups(groups, -1);
  for (const auto& [gd, gt] : groups) {
    PhysicalGroup g;
    g.dim = gd;
    g.tag = gt;
    gmsh::model::getPhysicalName(gd, gt, g.name);
    gmsh::model::getEntitiesForPhysicalGroup(gd, gt, g.entities);
    model.physicals.push_back(std::move(g));
  }
  check(session, file, "gmsh failed while extracting the mesh");
  return model;
}

/// The .geo text without comments and with string literals blanked (kept in `strings`
/// in order of appearance).
std::string strip_geo(const std::string& text, std::vector<std::string>& strings) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 2, "//") == 0) {
      while (i < text.size() && text[i] != '\n') ++i;
      out += '\n';
    } else if (text.compare(i, 2, "/*") == 0) {
      const std::size_t end = text.find("*/", i + 2);
      i = end == std::string::npos ? text.size() : end + 1;
      out += ' ';
    } else if (text[i] == '"') {
      std::string lit;
      for (++i; i < text.size() && text[i] != '"'; ++i) {
        if (text[i] == '\\' && i + 1 < text.size()) ++i;
        lit += text[i];
      }
      strings.push_back(lit);
      out += "\"\"";
    } else {
      out += text[i];
    }
  }
  return out;
}

/// gmsh executes `Exit;` in a .geo file by ending the whole process (exit status 0), so
/// such files are refused before gmsh sees them; the check follows `Include "file";`.
void refuse_exit(const std::string& path, int depth) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return;  // gmsh reports unreadable includes itself
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> strings;
  const std::string code = strip_geo(text, strings);
  const auto is_word = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  };
  std::size_t line = 1, literal = 0;
  for (std::size_t i = 0; i < code.size(); ++i) {
    if (code[i] == '\n') ++line;
    if (code[i] == '"' && i + 1 < code.size() && code[i + 1] == '"') {
      ++i;
      ++literal;
      continue;
    }
    if (i > 0 && is_word(code[i - 1])) continue;
    if (code.compare(i, 4, "Exit") == 0 && (i + 4 >= code.size() || !is_word(code[i + 4])))
      throw InputError({Diagnostic{path, static_cast<int>(line), 0, "",
                                   "the file calls Exit, which would end the program inside "
                                   "gmsh; remove it"}});
    if (code.compare(i, 7, "Include") == 0 && (i + 7 >= code.size() || !is_word(code[i + 7])) &&
        depth < 8) {
      const std::size_t q = code.find("\"\"", i + 7);
      const std::size_t semi = code.find(';', i + 7);
      // The first literal after the keyword is the next one not yet counted.
      if (q != std::string::npos && q < semi && literal < strings.size()) {
        std::filesystem::path inc(strings[literal]);
        if (inc.is_relative()) inc = std::filesystem::path(path).parent_path() / inc;
        refuse_exit(inc.string(), depth + 1);
      }
    }
  }
}

void check_path(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "gmsh file not found");
  const std::string ext = lower_extension(path);
  static const char* const known[] = {".geo", ".msh", ".step", ".stp", ".brep", ".iges", ".igs"};
  if (std::find(std::begin(known), std::end(known), ext) == std::end(known))
    throw InputError(path, "unsupported geometry file extension '" + ext +
                               "' (expected .geo, .msh, .step, .stp, .brep, .iges or .igs)");
  if (ext == ".geo") refuse_exit(path, 0);
}

/// "as a STEP file (OpenCASCADE)" etc.: which reader gmsh used, for messages.
std::string reader_of(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".step" || ext == ".stp") return "as a STEP file (OpenCASCADE)";
  if (ext == ".brep") return "as a BREP file (OpenCASCADE)";
  if (ext == ".iges" || ext == ".igs") return "as an IGES file (OpenCASCADE)";
  if (ext == ".msh") return "as a gmsh mesh file";
  return "as a gmsh .geo script";
}

/// Opens the file in the session and reports what it defines.
GmshProbe open_file(GmshSession& session, const std::string& path) {
  gmsh::open(path);
  check(session, path, "gmsh could not read the file " + reader_of(path));
  GmshProbe probe;
  gmsh::vectorpair dim_tags;
  gmsh::model::getEntities(dim_tags, 3);
  probe.volumes = dim_tags.size();
  gmsh::model::getEntities(dim_tags, 2);
  probe.surfaces = dim_tags.size();
  gmsh::model::getEntities(dim_tags, 1);
  probe.curves = dim_tags.size();
  if (probe.volumes + probe.surfaces + probe.curves == 0) {
    const std::string ext = lower_extension(path);
    const bool occ = ext != ".geo" && ext != ".msh";
    const std::string format = ext == ".brep"                    ? "BREP"
                               : ext == ".iges" || ext == ".igs" ? "IGES"
                                                                 : "STEP";
    throw InputError(path, occ ? "OpenCASCADE read no shape from the file: it is empty or not a "
                                 "valid " +
                                     format + " file"
                               : std::string("the file defines no curve, surface or volume"));
  }
  gmsh::model::getBoundingBox(-1, -1, probe.lo[0], probe.lo[1], probe.lo[2], probe.hi[0],
                              probe.hi[1], probe.hi[2]);
  const double extent = std::max(
      {probe.hi[0] - probe.lo[0], probe.hi[1] - probe.lo[1], probe.hi[2] - probe.lo[2], 0.0});
  const double flat_tol = 1e-6 * extent;
  probe.planar = std::abs(probe.lo[2]) <= flat_tol && std::abs(probe.hi[2]) <= flat_tol;
  return probe;
}

/// Runs `body` in a fresh gmsh session under the global mutex, turning whatever gmsh
/// throws into an InputError naming the file.
template <class Body>
auto in_session(const std::string& path, double mesh_size_max, Body body) {
  std::lock_guard<std::mutex> lock(gmsh_mutex());
  try {
    GmshSession session(mesh_size_max);
    return body(session);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, std::string("gmsh failed: ") + e.what());
  } catch (const std::string& s) {
    throw InputError(path, "gmsh failed: " + s);
  } catch (...) {
    throw InputError(path, "gmsh failed with an unknown error");
  }
}

}  // namespace

GmshProbe probe_gmsh_file(const std::string& path) {
  check_path(path);
  return in_session(path, 0.0, [&](GmshSession& session) { return open_file(session, path); });
}

GmshModel read_gmsh_model(const std::string& path, const GmshReadOptions& options) {
  check_path(path);
  if (options.dim != 0 && options.dim != 2 && options.dim != 3)
    throw InputError(path, "domain dimension must be 2 or 3");
  return in_session(path, options.mesh_size_max, [&](GmshSession& session) {
    const GmshProbe probe = open_file(session, path);
    int dim = options.dim;
    if (dim == 0) dim = probe.volumes > 0 || !probe.planar ? 3 : 2;
    if (dim == 2 && probe.volumes > 0)
      throw InputError(path, "the scene is 2D but the file defines " +
                                 std::to_string(probe.volumes) + " volume(s)");
    if (dim == 2 && !probe.planar)
      throw InputError(path,
                       "a 2D domain must lie in the plane z = 0, but the geometry spans "
                       "z = [" +
                           std::to_string(probe.lo[2]) + ", " + std::to_string(probe.hi[2]) + "]");
    if (lower_extension(path) != ".msh") {
      gmsh::model::mesh::generate(dim - 1);
      check(session, path, "gmsh could not mesh the boundary");
    }
    return extract(session, path, dim);
  });
}

}  // namespace ppm::geometry
