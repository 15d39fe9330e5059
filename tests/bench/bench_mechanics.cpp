// Mechanics kernels (issue 3): residual evaluation (internal force) in bonds per second
// and tangent assembly time, small-strain correspondence model with G_s = 1, m = 3,
// 1 and 2 threads (MechanicsOptions::threads, which sets each kernel's OpenMP team).
//   2D: 320 x 320 = 102 400 points (residual and tangent).
//   3D: 47^3 = 103 823 points (residual); tangent at 20^3 = 8 000 points, because the
//       2 delta tangent stencil has about 2 700 entries per row at m = 3 (a 100k-point
//       3D tangent would need about 10 GB).
// Run: build-*/tests/bench/bench_mechanics [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>

#include "io/scene.hpp"
#include "physics/mechanics.hpp"
#include "simulation/model_builder.hpp"

namespace {

using ppm::Index;

struct Lattice {
  ppm::io::Scene scene;
  ppm::io::Model model;
  std::vector<double> u;
};

/// A box of n^dim points (d = 1 mm, m = 3), with a smooth non-affine displacement.
const Lattice& lattice(int dim, int n) {
  static std::map<std::pair<int, int>, std::unique_ptr<Lattice>> cache;
  auto& slot = cache[{dim, n}];
  if (slot) return *slot;
  const double d = 1.0e-3, w = n * d;
  const std::string hi = dim == 2 ? "[" + std::to_string(w) + ", " + std::to_string(w) + "]"
                                  : "[" + std::to_string(w) + ", " + std::to_string(w) + ", " +
                                        std::to_string(w) + "]";
  const std::string yaml =
      "ppm: 1\ndimension: " + std::to_string(dim) +
      "\ngeometry:\n  domain: {box: {min: " + std::string(dim == 2 ? "[0, 0]" : "[0, 0, 0]") +
      ", max: " + hi +
      "}}\n  spacing: 0.001\n  horizon_ratio: 3\nmaterials:\n  rock:\n"
      "    bulk_modulus: 1.0e9\n    shear_modulus: 0.6e9\n"
      "time: {end: 1, step: 1}\n";
  slot = std::make_unique<Lattice>();
  slot->scene = ppm::io::parse_scene_text(yaml, "bench.yaml");
  slot->model = ppm::simulation::build_model(slot->scene);
  const auto& pts = slot->model.points;
  slot->u.resize(pts.size() * dim);
  for (Index i = 0; i < pts.size(); ++i)
    for (int c = 0; c < dim; ++c)
      slot->u[i * dim + c] = 1e-6 * std::sin(300.0 * pts.coords(i)[c] + c);
  return *slot;
}

std::unique_ptr<ppm::physics::Mechanics> make_mechanics(const Lattice& l, int threads) {
  ppm::physics::MechanicsMaterial mat;
  mat.model = l.scene.materials[0].model;
  ppm::physics::MechanicsOptions mo;
  mo.horizon = l.model.horizon;
  mo.family.horizon_ratio = l.scene.geometry.horizon_ratio;
  mo.threads = threads;
  return std::make_unique<ppm::physics::Mechanics>(l.model.points, l.model.family, std::vector{mat},
                                                   l.model.points.region, mo);
}

/// Residual evaluation: state.range(0) = dim, range(1) = n per axis, range(2) = threads.
void BM_Residual(benchmark::State& state) {
  const int dim = static_cast<int>(state.range(0));
  const auto& l = lattice(dim, static_cast<int>(state.range(1)));
  const auto mech = make_mechanics(l, static_cast<int>(state.range(2)));
  std::vector<double> f(l.u.size());
  for (auto _ : state) {
    mech->internal_force(l.u, {}, f);
    benchmark::DoNotOptimize(f.data());
  }
  const double bonds = static_cast<double>(l.model.family.num_bonds());
  state.counters["points"] = static_cast<double>(l.model.points.size());
  state.counters["bonds"] = bonds;
  state.counters["bonds/s"] =
      benchmark::Counter(bonds, benchmark::Counter::kIsIterationInvariantRate);
}

/// Tangent assembly (pattern built once, outside the timing).
void BM_Tangent(benchmark::State& state) {
  const int dim = static_cast<int>(state.range(0));
  const auto& l = lattice(dim, static_cast<int>(state.range(1)));
  const auto mech = make_mechanics(l, static_cast<int>(state.range(2)));
  ppm::linalg::CsrMatrix k = mech->tangent_pattern();
  for (auto _ : state) {
    mech->tangent(l.u, {}, k);
    benchmark::DoNotOptimize(k.val.data());
  }
  state.counters["points"] = static_cast<double>(l.model.points.size());
  state.counters["nnz"] = static_cast<double>(k.val.size());
  state.counters["bonds/s"] = benchmark::Counter(static_cast<double>(l.model.family.num_bonds()),
                                                 benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_Residual)
    ->ArgNames({"dim", "n", "threads"})
    ->Args({2, 320, 1})
    ->Args({2, 320, 2})
    ->Args({3, 47, 1})
    ->Args({3, 47, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Tangent)
    ->ArgNames({"dim", "n", "threads"})
    ->Args({2, 320, 1})
    ->Args({2, 320, 2})
    ->Args({3, 20, 1})
    ->Args({3, 20, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
