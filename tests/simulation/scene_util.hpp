// Scenes for the simulation tests, written as YAML text (the users' format).
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <string>

#include "io/results_file.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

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

/// A dry 30 x 30 mm plate (d = 1 mm, G_c = 2 J/m^2) with a 10 mm crack cut through its left
/// edge at mid-height, pulled apart at 2 um/s (bonds start to break at t ~ 3 s); `rest` is
/// the scene from `time:` on.
inline std::string precracked_plate(const std::string& rest) {
  return plate_scene(0.03, 0.03, 0.001,
                     "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.01, 0.015]]}\n",
                     elastic_material() + "    fracture: {energy_release_rate: 2.0}\n",
                     "physics: {fluid: none}\nboundary_conditions:\n"
                     "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
                     "  - {set: top, displacement: {x: 0, y: \"2.0e-6*t\"}}\n" +
                         rest);
}

/// tests/parallel/fracture_plate.yaml's saturated plate (30 x 30 mm, d = 1 mm, the crack cut
/// through the left edge, fracture flow on) with physics.fracture_force `force`, the
/// unlimited flow predictor (flow_predictor: paper, whose explicit flux makes the crack run:
/// the scenario of the hanging-point and fragment tests) and time.end `end` (1 s steps). The
/// scenario was recorded at the old default aperture floor, 1e-6 d, which it keeps.
inline std::string shattering_fracture_plate(const std::string& force, int end) {
  return R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.03, 0.03]}}
  spacing: 0.001
  horizon_ratio: 3
  cracks:
    - {name: c, polyline: [[-0.001, 0.015], [0.0145, 0.015]]}
  sets:
    bottom: {box: {min: [-1, -1], max: [2, 0.00101]}}
    top: {box: {min: [-1, 0.02899], max: [2, 2]}}
materials:
  rock:
    model: correspondence_elastic
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    solid_density: 2000
    porosity: 0.3
    fluid: {permeability: 1.0e-14}
    fracture: {energy_release_rate: 2.0}
physics: {fluid: saturated, fracture_flow: true, aperture_floor: 1.0e-6, fracture_force: )" +
         force + R"(, flow_predictor: paper}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}, pressure: 0}
  - {set: top, displacement: {x: 0, y: "2.0e-6*t"}, pressure: 0}
time: {end: )" +
         std::to_string(end) +
         R"(, step: 1}
solver: {newton: {rtol: 1.0e-11, max_iterations: 30}, factorization: {reuse: exact}}
output: {every: 5, fields: [displacement], checkpoint_minutes: 0}
)";
}

/// Raises `flag` (RunOptions::stop) after the first step that ends at or after `time`.
class StopAfter final : public simulation::Observer {
 public:
  StopAfter(double time, std::atomic<bool>& flag) : time_(time), flag_(flag) {}
  void on_step(const simulation::StepReport& r, double) override {
    if (r.time >= time_) flag_.store(true);
  }

 private:
  double time_;
  std::atomic<bool>& flag_;
};

/// Two results files with the same output steps, broken bonds and fields, bit for bit.
inline void expect_same_output(const std::string& file_a, const std::string& file_b) {
  io::ResultsReader a(file_a), b(file_b);
  ASSERT_EQ(a.steps(), b.steps());
  for (Index k : a.steps()) {
    const auto sa = a.read_step(k), sb = b.read_step(k);
    EXPECT_EQ(sa.broken, sb.broken) << "step " << k;
    for (const auto& [name, f] : sa.fields)
      EXPECT_EQ(f.values, sb.fields.at(name).values) << name << " at step " << k;
  }
}

}  // namespace ppm::test
