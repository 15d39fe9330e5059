// Scalar fields for figures and units for axis and colour-bar titles (docs/file-schema.md).
#pragma once

#include <string>
#include <vector>

#include "io/results_file.hpp"

namespace ppm::post {

/// One scalar value per point, in display units, with its colour-bar title.
struct ScalarField {
  std::vector<double> values;  ///< [N], already multiplied by the unit factor
  std::string name;            ///< e.g. "damage", "u_x", "pressure"
  std::string unit;            ///< display unit, e.g. "-", "kPa", "m"
  std::string title() const { return name + " [" + unit + "]"; }
};

/// Resolves `field` for one step. Names: any stored field with one column ("damage",
/// "pressure", "saturation", "dissipated_energy", "aperture", "fracture_pressure", ...);
/// "suction" = -pressure (pressure is positive in compression; pore-air pressure 0);
/// "u_x", "u_y", "u_z" (displacement components) and "u_mag" (its length); any
/// multi-column field as "name:k" (component k, 0-based) or "name:mag". `units` converts
/// from the SI unit of the field: Pa -> kPa/MPa/GPa, m -> mm/um, J/m^3 -> kJ/m^3/MJ/m^3;
/// empty = SI. Throws ppm::InputError naming `file` and the stored fields when the field
/// is missing or the unit does not fit.
ScalarField scalar_field(const io::StepData& step, const std::string& field, int dim,
                         const std::string& units, const std::string& file);

/// SI unit of a step field by name ("-" for dimensionless, "" when unknown).
std::string field_unit(const std::string& field);

/// Factor from SI unit `si` to `target` (e.g. "Pa" -> "kPa" = 1e-3); throws
/// ppm::InputError when the two do not measure the same quantity.
double unit_factor(const std::string& si, const std::string& target, const std::string& file);

/// Unit of a /history column ("time" -> "s", "reaction/<set>" -> "N" in 3D, "N/m" in 2D,
/// "mean_displacement_*" -> "m", energies "J" in 3D, "J/m" in 2D, counts -> "-"), "" when
/// unknown.
std::string history_unit(const std::string& column, int dim);

}  // namespace ppm::post
