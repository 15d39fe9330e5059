#include "simulation/model_builder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "core/error.hpp"
#include "discretization/crack.hpp"
#include "discretization/selector.hpp"

namespace ppm::simulation {

namespace {

InputError scene_error(const io::Scene& scene, const io::SourceLocation& where,
                       const std::string& key, const std::string& message) {
  return InputError({Diagnostic{scene.file, where.line, where.column, key, message}});
}

/// A number for a message: %g (std::to_string prints 1e308 with 309 digits, 1e-30 as 0).
std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

io::Model build_model(const io::Scene& scene, const CadBackend* cad) {
  const auto& g = scene.geometry;
  const int dim = scene.dimension;
  io::Model model;
  model.horizon = g.horizon();
  model.periodic = g.periodic;

  // Points.
  if (const auto* dom = std::get_if<discretization::Domain>(&g.domain)) {
    model.points = discretization::fill_lattice(*dom, dim, g.spacing, g.origin);
  } else {
    if (!cad || !cad->fill_domain)
      throw InputError({Diagnostic{scene.file, 0, 0, "geometry.domain",
                                   "gmsh domains need ppm-pre built with PPM_WITH_GEOMETRY=ON "
                                   "(gmsh + CGAL)"}});
    model.points = cad->fill_domain(scene);
  }
  if (model.points.size() == 0)
    throw InputError(
        {Diagnostic{scene.file, 0, 0, "geometry.domain",
                    "the domain holds no lattice point at spacing " + short_number(g.spacing) +
                        " m"}});

  // Fictitious boundary layers (appended points, their own node sets).
  std::map<std::string, std::vector<Index>> sets;
  const discretization::Domain* prim = std::get_if<discretization::Domain>(&g.domain);
  for (const auto& layer : g.layers) {
    const double thickness = layer.thickness > 0 ? layer.thickness : g.horizon();
    discretization::Domain box_domain;
    if (prim) {
      box_domain = *prim;
    } else {
      Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
      for (Index i = 0; i < model.points.size(); ++i)
        for (int c = 0; c < dim; ++c) {
          lo[c] = std::min(lo[c], model.points.x[i * dim + c] - 0.5 * g.spacing);
          hi[c] = std::max(hi[c], model.points.x[i * dim + c] + 0.5 * g.spacing);
        }
      box_domain.shapes.push_back(discretization::BoxShape{lo, hi});
    }
    sets[layer.set] =
        discretization::add_boundary_layer(model.points, box_domain, layer.side, thickness);
  }

  // Regions: first material by default, then each region spec in order.
  model.material_names.clear();
  for (const auto& m : scene.materials) model.material_names.push_back(m.name);
  std::fill(model.points.region.begin(), model.points.region.end(), 0);
  for (const auto& r : g.regions) {
    std::int32_t idx = 0;
    for (std::size_t k = 0; k < scene.materials.size(); ++k)
      if (scene.materials[k].name == r.material) idx = static_cast<std::int32_t>(k);
    std::vector<Index> members;
    if (r.selector)
      members = discretization::select(model.points, *r.selector);
    else if (!r.gmsh_physical.empty() && cad && cad->physical_set)
      members = cad->physical_set(scene, model.points, r.gmsh_physical);
    for (Index i : members) model.points.region[i] = idx;
  }

  // Node sets, in file order (unions/differences may name earlier sets and layers).
  for (const auto& s : g.sets) {
    std::vector<Index> members;
    if (s.selector) {
      members = discretization::select(model.points, *s.selector);
    } else if (!s.gmsh_physical.empty()) {
      if (!cad || !cad->physical_set)
        throw scene_error(scene, s.where, "geometry.sets." + s.name,
                          "gmsh_physical sets need ppm-pre built with PPM_WITH_GEOMETRY=ON");
      members = cad->physical_set(scene, model.points, s.gmsh_physical);
    }
    for (const auto& u : s.union_of) {
      auto it = sets.find(u);
      if (it == sets.end())
        throw scene_error(scene, s.where, "geometry.sets." + s.name,
                          "union names set '" + u + "', which is not defined before it");
      members = discretization::set_union(members, it->second);
    }
    for (const auto& m : s.minus) {
      auto it = sets.find(m);
      if (it == sets.end())
        throw scene_error(scene, s.where, "geometry.sets." + s.name,
                          "difference names set '" + m + "', which is not defined before it");
      members = discretization::set_difference(members, it->second);
    }
    if (members.empty())
      throw scene_error(scene, s.where, "geometry.sets." + s.name,
                        "node set '" + s.name + "' selects no point");
    sets[s.name] = std::move(members);
  }
  for (const auto& [name, members] : sets)
    if (members.empty())
      throw InputError({Diagnostic{scene.file, 0, 0, "geometry.layers",
                                   "layer set '" + name + "' holds no point"}});
  model.sets = std::move(sets);

  // Families and pre-cut cracks.
  discretization::FamilyOptions fo;
  fo.horizon_ratio = g.horizon_ratio;
  fo.periodic = g.periodic;
  model.family = discretization::build_families(model.points, fo);
  model.period = discretization::lattice_periods(model.points, fo);
  for (std::size_t k = 0; k < g.cracks.size(); ++k) {
    const auto& cs = g.cracks[k];
    const std::string name = cs.name.empty() ? "crack" + std::to_string(k) : cs.name;
    if (!cs.polyline.empty()) {
      model.cracks.push_back(discretization::crack_from_polyline(name, cs.polyline));
    } else if (!cs.polygon.empty()) {
      model.cracks.push_back(discretization::crack_from_polygon(name, cs.polygon));
    } else {
      if (!cad || !cad->physical_crack)
        throw InputError({Diagnostic{scene.file, 0, 0, "geometry.cracks",
                                     "gmsh_physical cracks need PPM_WITH_GEOMETRY=ON"}});
      model.cracks.push_back(cad->physical_crack(scene, cs.gmsh_physical));
      model.cracks.back().name = name;
    }
    model.cracks.back().dim = dim;
  }
  if (!model.cracks.empty())
    discretization::cut_bonds(model.points, fo, model.cracks, model.family);
  model.scene_text = io::resolved_scene_yaml(scene);
  return model;
}

ModelSummary summarize(const io::Model& model) {
  ModelSummary s;
  const auto& f = model.family;
  s.points = f.num_points();
  s.bonds = f.num_bonds();
  s.min_neighbors = s.points ? f.end(0) - f.begin(0) : 0;
  for (Index i = 0; i < s.points; ++i) {
    const Index n = f.end(i) - f.begin(i);
    s.min_neighbors = std::min(s.min_neighbors, n);
    s.max_neighbors = std::max(s.max_neighbors, n);
  }
  s.mean_neighbors = s.points ? static_cast<double>(s.bonds) / static_cast<double>(s.points) : 0;
  if (!model.cracks.empty()) {
    discretization::FamilyOptions fo;
    fo.horizon_ratio = model.horizon / model.points.spacing;
    fo.periodic = model.periodic;
    fo.period = model.period;
    for (const auto& c : model.cracks) {
      discretization::Family copy = model.family;
      std::fill(copy.precut.begin(), copy.precut.end(), 0);
      const auto cut = discretization::cut_bonds(model.points, fo, {c}, copy);
      s.cut_per_crack.emplace_back(c.name, cut.empty() ? 0 : cut[0]);
    }
  }
  for (const auto& [name, members] : model.sets)
    s.set_sizes.emplace_back(name, static_cast<Index>(members.size()));
  return s;
}

void check_model_against_scene(const io::Model& model, const io::Scene& scene,
                               const std::string& model_path) {
  std::vector<Diagnostic> errors;
  const auto& p = model.points;
  if (p.dim != scene.dimension)
    errors.push_back({model_path, 0, 0, "dimension",
                      "model has dimension " + std::to_string(p.dim) + ", scene " +
                          std::to_string(scene.dimension)});
  const double d = scene.geometry.spacing;
  if (std::abs(p.spacing - d) > 1e-9 * d)
    errors.push_back({model_path, 0, 0, "spacing",
                      "model spacing " + short_number(p.spacing) + " differs from the scene's " +
                          short_number(d) + " (rebuild it with ppm-pre)"});
  const double delta = scene.geometry.horizon();
  if (std::abs(model.horizon - delta) > 1e-9 * delta)
    errors.push_back({model_path, 0, 0, "horizon",
                      "model horizon " + short_number(model.horizon) +
                          " differs from the scene's " + short_number(delta)});
  for (const auto& bc : scene.boundary_conditions)
    if (!model.sets.count(bc.set))
      errors.push_back({scene.file, bc.where.line, bc.where.column, "boundary_conditions.set",
                        "set '" + bc.set + "' is not in the model " + model_path});
  for (Index i = 0; i < p.size(); ++i)
    if (p.region[i] < 0 || p.region[i] >= static_cast<std::int32_t>(scene.materials.size())) {
      errors.push_back({model_path, 0, 0, "/points/region",
                        "point " + std::to_string(i) + " has region " +
                            std::to_string(p.region[i]) + " but the scene defines " +
                            std::to_string(scene.materials.size()) + " materials"});
      break;
    }
  if (!errors.empty()) throw InputError(std::move(errors));
}

}  // namespace ppm::simulation
