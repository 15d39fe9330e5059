// Scenes for the simulation tests, written as YAML text (the users' format).
#pragma once

#include <string>

#include "io/scene.hpp"
#include "simulation/model_builder.hpp"

namespace ppm::test {

/// A 2D plate [0, w] x [0, h] with `bottom` and `top` node sets one lattice row thick.
inline std::string plate_scene(double w, double h, double d, const std::string& extra_geometry,
                               const std::string& material, const std::string& rest) {
  const std::string hd = std::to_string(1.01 * d);
  return "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" +
         std::to_string(w) + ", " + std::to_string(h) + "]}}\n  spacing: " + std::to_string(d) +
         "\n  horizon_ratio: 3\n" + extra_geometry +
         "  sets:\n    bottom: {box: {min: [-1, -1], max: [2, " + hd +
         "]}}\n    top: {box: {min: [-1, " + std::to_string(h - 1.01 * d) +
         "], max: [2, 2]}}\nmaterials:\n  rock:\n" + material + rest;
}

inline std::string elastic_material(const std::string& model = "correspondence_elastic") {
  return "    model: " + model +
         "\n    bulk_modulus: 1.0e9\n    shear_modulus: 0.6e9\n    solid_density: 2000\n    "
         "porosity: 0.0\n";
}

}  // namespace ppm::test
