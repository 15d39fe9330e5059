#include "post/render_fields.hpp"

#include <cmath>
#include <map>

#include "core/error.hpp"

namespace ppm::post {

namespace {

std::string stored_names(const io::StepData& s) {
  std::string out;
  for (const auto& [name, f] : s.fields)
    out += (out.empty() ? "" : ", ") + name +
           (f.columns > 1 ? "[" + std::to_string(f.columns) + "]" : "");
  return out.empty() ? std::string("none") : out;
}

[[noreturn]] void missing(const io::StepData& s, const std::string& field,
                          const std::string& file) {
  throw InputError(file, "/steps/" + std::to_string(s.step) + ": field '" + field +
                             "' not stored (stored: " + stored_names(s) +
                             "; derived: suction, u_x, u_y, u_z, u_mag, name:k, name:mag)");
}

}  // namespace

std::string field_unit(const std::string& field) {
  static const std::map<std::string, std::string> units = {
      {"displacement", "m"},
      {"u_x", "m"},
      {"u_y", "m"},
      {"u_z", "m"},
      {"u_mag", "m"},
      {"pressure", "Pa"},
      {"suction", "Pa"},
      {"fracture_pressure", "Pa"},
      {"damage", "-"},
      {"saturation", "-"},
      {"dissipated_energy", "J/m^3"},
      {"aperture", "m"},
      {"velocity", "m/s"},
      {"porosity", "-"},
  };
  const std::string base = field.substr(0, field.find(':'));
  auto it = units.find(base);
  return it == units.end() ? "" : it->second;
}

double unit_factor(const std::string& si, const std::string& target, const std::string& file) {
  if (target.empty() || target == si) return 1.0;
  static const std::map<std::string, std::map<std::string, double>> table = {
      {"Pa", {{"kPa", 1e-3}, {"MPa", 1e-6}, {"GPa", 1e-9}}},
      {"m", {{"mm", 1e3}, {"um", 1e6}, {"cm", 1e2}}},
      {"J/m^3", {{"kJ/m^3", 1e-3}, {"MJ/m^3", 1e-6}}},
      {"N", {{"kN", 1e-3}, {"MN", 1e-6}}},
      {"N/m", {{"kN/m", 1e-3}, {"MN/m", 1e-6}}},
      {"J", {{"kJ", 1e-3}, {"MJ", 1e-6}}},
      {"s", {{"ms", 1e3}, {"min", 1.0 / 60.0}, {"h", 1.0 / 3600.0}}},
  };
  auto it = table.find(si);
  if (it != table.end()) {
    auto jt = it->second.find(target);
    if (jt != it->second.end()) return jt->second;
  }
  throw InputError(
      file, "--units: cannot express a quantity in " + (si.empty() ? "?" : si) + " as " + target);
}

ScalarField scalar_field(const io::StepData& step, const std::string& field, int dim,
                         const std::string& units, const std::string& file) {
  ScalarField out;
  out.name = field;
  auto get = [&](const std::string& name) -> const io::FieldData& {
    auto it = step.fields.find(name);
    if (it == step.fields.end()) missing(step, field, file);
    return it->second;
  };
  auto component = [&](const io::FieldData& f, int c) {
    const Index n = static_cast<Index>(f.values.size()) / f.columns;
    std::vector<double> v(n);
    for (Index i = 0; i < n; ++i) v[i] = f.values[i * f.columns + c];
    return v;
  };
  auto magnitude = [&](const io::FieldData& f) {
    const Index n = static_cast<Index>(f.values.size()) / f.columns;
    std::vector<double> v(n);
    for (Index i = 0; i < n; ++i) {
      double s = 0.0;
      for (int c = 0; c < f.columns; ++c)
        s += f.values[i * f.columns + c] * f.values[i * f.columns + c];
      v[i] = std::sqrt(s);
    }
    return v;
  };
  std::string si = field_unit(field);
  if (field == "u_x" || field == "u_y" || field == "u_z") {
    const int c = field[2] - 'x';
    if (c >= dim)
      throw InputError(file, "--field " + field + ": the model is " + std::to_string(dim) + "D");
    out.values = component(get("displacement"), c);
  } else if (field == "u_mag") {
    out.values = magnitude(get("displacement"));
  } else if (field == "suction") {
    out.values = get("pressure").values;
    for (double& v : out.values) v = -v;
  } else if (auto colon = field.find(':'); colon != std::string::npos) {
    const std::string base = field.substr(0, colon), sel = field.substr(colon + 1);
    const auto& f = get(base);
    if (sel == "mag") {
      out.values = magnitude(f);
    } else {
      int c = -1;
      if (sel.size() == 1 && sel[0] >= 'x' && sel[0] <= 'z')
        c = sel[0] - 'x';
      else if (sel.size() == 1 && sel[0] >= '0' && sel[0] <= '9')
        c = sel[0] - '0';
      if (c < 0 || c >= f.columns)
        throw InputError(file, "--field " + field + ": component must be 0.." +
                                   std::to_string(f.columns - 1) + ", x/y/z or mag");
      out.values = component(f, c);
    }
  } else {
    const auto& f = get(field);
    if (f.columns != 1)
      throw InputError(file, "--field " + field + ": has " + std::to_string(f.columns) +
                                 " columns; pick one as " + field + ":0 or " + field + ":mag");
    out.values = f.values;
  }
  out.unit = si.empty() ? "-" : si;
  if (!units.empty()) {
    const double factor = unit_factor(si, units, file);
    for (double& v : out.values) v *= factor;
    out.unit = units;
  }
  return out;
}

std::string history_unit(const std::string& column, int dim) {
  if (column.rfind("reaction/", 0) == 0) return dim == 2 ? "N/m" : "N";
  if (column.rfind("mean_displacement", 0) == 0) return "m";
  static const std::map<std::string, std::string> units = {
      {"time", "s"},
      {"step_wall_time", "s"},
      {"newton_iterations_mech", "-"},
      {"newton_iterations_flow", "-"},
      {"dissipated_energy_total", "J"},
      {"external_work", "J"},
      {"stored_energy", "J"},
      {"water_mass_balance_error", "kg"},
      {"broken_bonds", "-"},
  };
  auto it = units.find(column);
  if (it == units.end()) return "";
  // Energies of a 2D (plane strain, unit thickness) run are per metre of thickness.
  return dim == 2 && it->second == "J" ? std::string("J/m") : it->second;
}

}  // namespace ppm::post
