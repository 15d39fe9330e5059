// Error measures of a run against an exact solution (see measures.hpp).
#include "study/measures.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <variant>

#include "core/error.hpp"
#include "core/expression.hpp"
#include "io/results_file.hpp"
#include "io/scene.hpp"

namespace ppm::study {

namespace {

const std::vector<double>* column(const io::History& h, const std::string& name) {
  auto it = h.scalars.find(name);
  return it == h.scalars.end() ? nullptr : &it->second;
}

io::StepData last_step(const io::ResultsReader& r, const std::string& file) {
  const auto steps = r.steps();
  if (steps.empty()) throw InputError(file, "/steps: no output steps stored");
  return r.read_step(steps.back());
}

const io::FieldData& field(const io::StepData& s, const std::string& name,
                           const std::string& file) {
  auto it = s.fields.find(name);
  if (it == s.fields.end())
    throw InputError(file, "/steps/" + std::to_string(s.step) + "/" + name +
                               ": not stored (add it to output.fields)");
  return it->second;
}

std::vector<char> excluded(const io::Model& m, const std::string& set, const std::string& file) {
  std::vector<char> ex(m.points.size(), 0);
  if (set.empty()) return ex;
  auto it = m.sets.find(set);
  if (it == m.sets.end()) throw InputError(file, "/model/sets/" + set + ": no such set");
  for (Index i : it->second) ex[i] = 1;
  return ex;
}

}  // namespace

RunStats read_stats(const std::string& results, const std::string& set, int component) {
  io::ResultsReader r(results);
  const auto h = r.history();
  RunStats s;
  s.steps = static_cast<long>(h.rows());
  if (const auto* c = column(h, "newton_iterations_mech"))
    for (double v : *c) s.newton_mech += static_cast<long>(v);
  if (const auto* c = column(h, "newton_iterations_flow"))
    for (double v : *c) s.newton_flow += static_cast<long>(v);
  if (const auto* c = column(h, "broken_bonds"); c && !c->empty()) s.broken_bonds = c->back();
  if (const auto* c = column(h, "water_mass_balance_error"))
    for (double v : *c) s.water_balance = std::max(s.water_balance, std::abs(v));
  if (const auto* c = column(h, "dissipated_energy_total"); c && !c->empty())
    s.dissipated_energy = c->back();
  // The time the run reached: the history's last row (every accepted step), not the last
  // output step (a run that failed between outputs reached further).
  if (const auto* c = column(h, "time"); c && !c->empty()) s.end_time = c->back();
  const auto steps = r.steps();
  if (!steps.empty()) {
    const auto last = r.read_step(steps.back());
    s.end_time = std::max(s.end_time, last.time);
    if (auto it = last.fields.find("fracture_pressure"); it != last.fields.end()) {
      s.fracture_points = 0;
      for (double v : it->second.values) {
        if (!std::isfinite(v)) continue;
        ++s.fracture_points;
        s.fracture_pressure_min = std::fmin(s.fracture_pressure_min, v);
        s.fracture_pressure_max = std::fmax(s.fracture_pressure_max, v);
      }
    }
    if (auto it = last.fields.find("aperture"); it != last.fields.end()) {
      s.max_aperture = 0.0;
      for (double v : it->second.values) s.max_aperture = std::max(s.max_aperture, v);
    }
  }
  if (h.reactions.empty()) return s;
  std::string name = set;
  if (name.empty()) {  // the set that moves most (the loaded one, not the support)
    double best = -1.0;
    for (const auto& [n, v] : h.reactions)
      for (int c = 0; c < h.dim; ++c)
        if (const auto* u = column(h, "mean_displacement_" + n + "_" + "xyz"[c]))
          for (double x : *u)
            if (std::abs(x) > best) best = std::abs(x), name = n;
    if (name.empty()) name = h.reactions.begin()->first;
  }
  auto it = h.reactions.find(name);
  if (it == h.reactions.end())
    throw InputError(results, "/history/reaction/" + name + ": no such set");
  double peak = 0.0;
  for (int c = 0; c < h.dim; ++c) {
    if (component >= 0 && c != component) continue;
    for (Index k = 0; k < h.rows(); ++k) peak = std::max(peak, std::abs(it->second[k * h.dim + c]));
  }
  s.peak_load = peak;
  return s;
}

double terzaghi_error(const std::string& results, const ErrorSpec& e) {
  io::ResultsReader r(results);
  const auto& m = r.model();
  const auto scene = io::parse_scene_text(r.resolved_scene(), results + ":/scene");
  if (scene.materials.empty() || !scene.materials.front().fluid)
    throw InputError(results, "terzaghi: the scene has no fluid material");
  const auto& mat = scene.materials.front();
  const auto moduli = std::visit([](const auto& mm) { return mm.moduli; }, mat.model);
  const double Kv = moduli.bulk + 4.0 * moduli.shear / 3.0;
  const double M = mat.fluid->bulk_modulus / mat.porosity;
  const double c = mat.fluid->permeability / mat.fluid->viscosity * Kv * M / (Kv + M);
  const double p0 = e.load * M / (Kv + M);
  const int dim = m.points.dim;
  const Index n = m.points.size();
  const auto drained = excluded(m, e.drained_set, results);
  double zmin = 1e300, top = 1e300;
  for (Index i = 0; i < n; ++i) {
    const double z = m.points.coords(i)[dim - 1];
    zmin = std::min(zmin, z);
    if (drained[i]) top = std::min(top, z);
  }
  if (top > 1e299) throw InputError(results, "terzaghi: the drained set is empty");
  const double base = e.has_base ? e.base : zmin - 0.5 * m.points.spacing;
  const double h = top - base;
  const auto s = last_step(r, results);
  const auto& p = field(s, "pressure", results);
  const double t = s.time;
  auto series = [&](double z) {
    double sum = 0.0;
    for (int k = 1; k < 2000; ++k) {
      const double a = (2 * k - 1) * std::numbers::pi / 2;
      const double decay = std::exp(-a * a * c * t / (h * h));
      sum += (k % 2 ? 1.0 : -1.0) / (2 * k - 1) * std::cos(a * z / h) * decay;
      if (decay < 1e-17) break;
    }
    return 4 * p0 / std::numbers::pi * sum;
  };
  double worst = 0.0;
  for (Index i = 0; i < n; ++i) {
    if (drained[i]) continue;
    const double z = m.points.coords(i)[dim - 1] - base;
    worst = std::max(worst, std::abs(p.values[i] - series(z)));
  }
  return worst / p0;
}

double field_error(const std::string& results, const ErrorSpec& e) {
  io::ResultsReader r(results);
  const auto& m = r.model();
  const auto s = last_step(r, results);
  const auto& f = field(s, e.field, results);
  const int comp = std::max(e.component, 0);
  if (comp >= f.columns)
    throw InputError(results, e.field + ": component " + std::to_string(comp) +
                                  " >= " + std::to_string(f.columns));
  Expression ex;
  try {
    ex = Expression::parse(e.exact);
  } catch (const ExpressionError& err) {
    throw InputError(results, "exact '" + e.exact + "': " + err.what());
  }
  const auto skip = excluded(m, e.exclude_set, results);
  const int dim = m.points.dim;
  double worst = 0.0, scale = 0.0;
  for (Index i = 0; i < m.points.size(); ++i) {
    if (skip[i]) continue;
    const double* x = m.points.coords(i);
    const double v = ex(s.time, x[0], x[1], dim == 3 ? x[2] : 0.0);
    worst = std::max(worst, std::abs(f.values[i * f.columns + comp] - v));
    scale = std::max(scale, std::abs(v));
  }
  if (!(scale > 0)) throw InputError(results, "exact '" + e.exact + "' is zero everywhere");
  return worst / scale;
}

double field_difference(const std::string& results, const std::string& reference,
                        const ErrorSpec& e) {
  io::ResultsReader r(results), ref(reference);
  const auto s = last_step(r, results);
  const auto sr = last_step(ref, reference);
  const auto& f = field(s, e.field, results);
  const auto& g = field(sr, e.field, reference);
  const Index n = r.model().points.size();
  if (ref.model().points.size() != n || f.columns != g.columns)
    throw InputError(results, "field_finest: " + std::to_string(n) + " points against " +
                                  std::to_string(ref.model().points.size()) + " of " + reference +
                                  " (needs the same lattice)");
  if (std::abs(s.time - sr.time) > 1e-9 * std::max(1.0, std::abs(sr.time)))
    throw InputError(results, "field_finest: last output at t = " + std::to_string(s.time) +
                                  ", the reference's at t = " + std::to_string(sr.time));
  const int comp = std::max(e.component, 0);
  if (comp >= f.columns)
    throw InputError(results, e.field + ": component " + std::to_string(comp) +
                                  " >= " + std::to_string(f.columns));
  const auto skip = excluded(r.model(), e.exclude_set, results);
  double worst = 0.0, scale = 0.0;
  for (Index i = 0; i < n; ++i) {
    if (skip[i]) continue;
    const double v = g.values[i * g.columns + comp];
    worst = std::max(worst, std::abs(f.values[i * f.columns + comp] - v));
    scale = std::max(scale, std::abs(v));
  }
  if (!(scale > 0)) throw InputError(reference, e.field + " is zero everywhere");
  return worst / scale;
}

}  // namespace ppm::study
