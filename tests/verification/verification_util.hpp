// Helpers for the verification tests: a scene parsed from YAML text, its model and a
// Simulation kept alive together (Simulation holds references to both).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>

#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::test {

/// Owns scene, model and simulation (in that order, so the references stay valid).
struct SceneRun {
  io::Scene scene;
  io::Model model;
  std::unique_ptr<simulation::Simulation> sim;

  /// Threads: PPM_TEST_THREADS (the benchmarks' scripts set it), else 1 (the suite runs
  /// tests side by side).
  explicit SceneRun(const std::string& yaml, const std::string& name = "verification.yaml")
      : scene(io::parse_scene_text(yaml, name)), model(simulation::build_model(scene)) {
    const char* t = std::getenv("PPM_TEST_THREADS");
    const int threads = t ? std::max(1, std::atoi(t)) : 1;
    sim = std::make_unique<simulation::Simulation>(scene, model, threads);
  }
  simulation::Simulation& operator*() { return *sim; }
  simulation::Simulation* operator->() { return sim.get(); }
};

/// A number written so that it reads back to the same double.
inline std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// "[a, b]" or "[a, b, c]".
inline std::string point(double a, double b) {
  return "[" + num(a) + ", " + num(b) + "]";
}
inline std::string point(double a, double b, double c) {
  return "[" + num(a) + ", " + num(b) + ", " + num(c) + "]";
}

/// Observed convergence rate between two (h, error) pairs.
inline double rate(double h0, double e0, double h1, double e1) {
  return std::log(e0 / e1) / std::log(h0 / h1);
}

}  // namespace ppm::test
