// Deterministic results across thread counts (issue 9, item 2). Two scenes, a dry
// pre-cracked plate and a saturated one (undrained split, flow stage, UMFPACK picked by
// `auto`), both pulled until bonds break, each run with 1 and 2 threads:
//  * BLAS pinned to one thread (OPENBLAS_NUM_THREADS=1, which the direct solvers obey):
//    our kernels sum per point in CSR order with fixed-order reductions, so the whole
//    run (Newton, bond breakage, energies, output, history) is bitwise identical;
//  * BLAS following the thread count (the default): OpenBLAS's multithreaded blocks in
//    the factorization round differently, so fields agree to 1e-9 (relative to each
//    field's largest value) and the broken-bond sets, step counts and Newton counts
//    are identical. (The mechanical GMRES's matrix-free product differences the residual
//    at sqrt(eps) steps, which turns the preconditioner's rounding into 1e-10-level field
//    differences, 2.2e-10 measured; the Jacobian assembled, 1e-10 held.)
#include <gtest/gtest.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "io/results_file.hpp"
#include "scene_util.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

/// A 30 x 30 mm plate with an edge crack, pulled at the top by 2 um/s for 10 s.
std::string cracking_plate(bool saturated) {
  std::string material = test::elastic_material() + "    fracture: {energy_release_rate: 2.0}\n";
  std::string physics = "physics: {fluid: none}\n";
  std::string fields = "[displacement, damage, dissipated_energy, broken]";
  if (saturated) {
    // porosity 0 in elastic_material(); the storage needs a pore space.
    material.replace(material.find("porosity: 0.0"), 13, "porosity: 0.3");
    material += "    fluid: {permeability: 1.0e-15, viscosity: 1.0e-3, bulk_modulus: 2.2e9}\n";
    physics = "physics: {fluid: saturated, inertia: false}\n";
    fields = "[displacement, pressure, damage, dissipated_energy, broken]";
  }
  return test::plate_scene(
      0.03, 0.03, 0.001, "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.01, 0.015]]}\n",
      material,
      physics +
          "boundary_conditions:\n"
          "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
          "  - {set: top, displacement: {x: 0, y: \"2.0e-6*t\"}}\n" +
          (saturated ? "  - {set: top, pressure: 0}\n" : "") +
          "time: {end: " + std::string(saturated ? "8" : "10") +
          ", step: 1}\n"
          "output: {every: 1, fields: " +
          fields + ", checkpoint_minutes: 0}\n");
}

RunSummary run_with_threads(const io::Scene& scene, const io::Model& model, int threads,
                            const std::string& path) {
#ifdef _OPENMP
  omp_set_num_threads(threads);  // as ppm-solve does
#endif
  Simulation sim(scene, model, threads);
  RunOptions ro;
  ro.output_path = path;
  ro.threads = threads;
  return sim.run(ro);
}

/// Sets (or, with nullopt, unsets) OPENBLAS_NUM_THREADS for its lifetime.
class ScopedBlasThreads {
 public:
  explicit ScopedBlasThreads(std::optional<std::string> value) {
    if (const char* old = std::getenv("OPENBLAS_NUM_THREADS")) saved_ = old;
    if (value)
      setenv("OPENBLAS_NUM_THREADS", value->c_str(), 1);
    else
      unsetenv("OPENBLAS_NUM_THREADS");
  }
  ~ScopedBlasThreads() {
    if (saved_)
      setenv("OPENBLAS_NUM_THREADS", saved_->c_str(), 1);
    else
      unsetenv("OPENBLAS_NUM_THREADS");
  }
  ScopedBlasThreads(const ScopedBlasThreads&) = delete;
  ScopedBlasThreads& operator=(const ScopedBlasThreads&) = delete;

 private:
  std::optional<std::string> saved_;
};

/// Largest |a_k - b_k| relative to max(max |a|, tiny).
double relative_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double scale = 1e-300, diff = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    scale = std::max(scale, std::abs(a[k]));
    diff = std::max(diff, std::abs(a[k] - b[k]));
  }
  return diff / scale;
}

/// Compares run a (1 thread) with run b (2 threads). bitwise: every number equal;
/// otherwise fields, energies and history agree to 1e-9 relative, broken flags and
/// step/Newton counts exactly.
void expect_equal_runs(const std::string& name, bool saturated, const RunSummary& s1,
                       const std::string& path1, const RunSummary& s2, const std::string& path2,
                       bool bitwise) {
  SCOPED_TRACE(name + (bitwise ? ": BLAS pinned, bitwise" : ": threaded BLAS, 1e-9"));
  constexpr double tol = 1e-9;
  // The scene must exercise breakage, or the comparison proves little.
  ASSERT_GT(s1.broken_bonds, 50) << "the plate must crack";
  EXPECT_EQ(s1.broken_bonds, s2.broken_bonds);
  EXPECT_EQ(s1.steps, s2.steps);
  EXPECT_EQ(s1.cutbacks, s2.cutbacks);
  EXPECT_EQ(s1.newton_iterations, s2.newton_iterations);
  EXPECT_EQ(s1.factorizations, s2.factorizations);
  auto expect_close = [&](double a, double b, const std::string& what) {
    if (bitwise)
      EXPECT_EQ(a, b) << what;  // bitwise, not near
    else
      EXPECT_LE(std::abs(a - b), tol * std::abs(a)) << what;
  };
  expect_close(s1.stored_energy, s2.stored_energy, "stored energy");
  expect_close(s1.dissipated_energy, s2.dissipated_energy, "dissipated energy");
  expect_close(s1.external_work, s2.external_work, "external work");

  io::ResultsReader a(path1), b(path2);
  ASSERT_EQ(a.steps(), b.steps());
  ASSERT_EQ(a.steps().size(), saturated ? 9u : 11u);  // step 0 and one per time step
  double worst = 0.0;
  for (Index k : a.steps()) {
    const auto sa = a.read_step(k), sb = b.read_step(k);
    EXPECT_EQ(sa.broken, sb.broken) << "broken flags at step " << k;
    ASSERT_EQ(sa.fields.size(), sb.fields.size());
    for (const auto& [field, f] : sa.fields) {
      const auto& g = sb.fields.at(field).values;
      ASSERT_EQ(f.values.size(), g.size()) << field;
      if (bitwise) {
        EXPECT_EQ(f.values, g) << field << " at step " << k;
      } else {
        const double d = relative_difference(f.values, g);
        worst = std::max(worst, d);
        EXPECT_LE(d, tol) << field << " at step " << k;
      }
    }
  }
  if (!bitwise) {
    ::testing::Test::RecordProperty(name + "_worst_relative_field_difference",
                                    std::to_string(worst));
    std::printf("%s: worst relative field difference, 1 vs 2 threads with threaded BLAS: %.3e\n",
                name.c_str(), worst);
  }
  if (saturated) {
    EXPECT_TRUE(a.read_step(a.steps().back()).fields.count("pressure"));
  }
  const auto ha = a.history(), hb = b.history();
  ASSERT_EQ(ha.rows(), hb.rows());
  for (const auto& [col, v] : ha.scalars) {
    if (col.find("wall") != std::string::npos) continue;  // wall-clock time differs
    if (bitwise) {
      EXPECT_EQ(v, hb.scalars.at(col)) << "/history/" << col;
    } else {
      // Newton residuals and balance errors are round-off sized differences.
      if (col.find("residual") != std::string::npos || col.find("error") != std::string::npos)
        continue;
      EXPECT_LE(relative_difference(v, hb.scalars.at(col)), tol) << "/history/" << col;
    }
  }
  if (bitwise) {
    EXPECT_EQ(ha.reactions, hb.reactions);
  }
}

/// One run with 1 thread (one BLAS thread either way), then 2 threads with BLAS pinned
/// to one thread (bitwise) and 2 threads with BLAS following the thread count (1e-10).
void check_scene(bool saturated) {
#ifndef _OPENMP
  GTEST_SKIP() << "built without OpenMP: one thread only";
#endif
  const std::string name = saturated ? "threads_saturated" : "threads_dry";
  const std::string base = std::string(PPM_BINARY_DIR) + "/tests/simulation/" + name;
  const auto scene = io::parse_scene_text(cracking_plate(saturated), name + ".yaml");
  const auto model = build_model(scene);
  RunSummary s1, s2p, s2b;
  {
    const ScopedBlasThreads blas("1");
    s1 = run_with_threads(scene, model, 1, base + "_1.h5");
    s2p = run_with_threads(scene, model, 2, base + "_2_pinned.h5");
  }
  {
    const ScopedBlasThreads blas(std::nullopt);
    s2b = run_with_threads(scene, model, 2, base + "_2_blas.h5");
  }
#ifdef _OPENMP
  omp_set_num_threads(1);
#endif
  expect_equal_runs(name, saturated, s1, base + "_1.h5", s2p, base + "_2_pinned.h5", true);
  expect_equal_runs(name, saturated, s1, base + "_1.h5", s2b, base + "_2_blas.h5", false);
}

TEST(Threads, DryCrackingRunIsBitwiseIdenticalForOneAndTwoThreads) {
  check_scene(false);
}

TEST(Threads, SaturatedCrackingRunIsBitwiseIdenticalForOneAndTwoThreads) {
  check_scene(true);
}

}  // namespace
}  // namespace ppm::simulation
