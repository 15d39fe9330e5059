// CAD domains end to end (issue 5): where the time of building a model from a gmsh file
// goes, against writing the same lattice with no geometry test.
//   example1: the paper's example 1 (§4.1), plate 0.25 m x 0.5 m at d = 2.5 mm
//             (20 000 points), pre-crack from the physical curve "precrack"
//             (tests/bench/data/example1.geo), m = 3.05, sets from physical curves.
//   ball3d:   ball of radius 0.2 m at d = 5 mm (about 268 000 points), planar edge crack
//             from the physical surface "notch", region from the physical volume "ball"
//             (tests/bench/data/sphere_crack.geo), m = 3.05.
// Per case:
//   BM_FillLatticeBox   discretization::fill_lattice of the domain's bounding box (the
//                       baseline: lattice points written, no inside test)
//   BM_CadLoad          CadDomain::load: gmsh reads and meshes the boundary, CGAL
//                       structures built
//   BM_CadFill          CadDomain::fill: the inside test over the bounding box's lattice
//   BM_CadVolumeSet     physical_points of the top-dimensional group (3D: row parity)
//   BM_BuildModelGmsh   simulation::build_model through geometry::cad_backend (load +
//                       fill + sets/regions + families + crack cut), a fresh backend per
//                       iteration so the file is read every time
//   BM_BuildModelPrimitive  the same scene with a primitive domain (box / sphere) and an
//                       explicit crack: families and crack cut without gmsh or CGAL
// Counters: points, bonds (build_model), ratio = time / baseline time and per_point_ratio
// = (time / points) / (baseline time / baseline points) (the bounding box of the ball
// holds 6/pi times its points), from the fastest iteration and the fastest of 20
// baseline runs.
// Run: build-*/tests/bench/bench_geometry [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "discretization/domain.hpp"
#include "geometry/cad_backend.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"

namespace {

using ppm::Index;
using ppm::Vec3;

std::string data(const std::string& name) {
  return std::string(PPM_SOURCE_DIR) + "/tests/bench/data/" + name;
}

struct Case {
  const char* name;
  int dim;
  const char* geo;
  double spacing;
  Vec3 lo, hi;  ///< bounding box of the domain
  std::string gmsh_yaml, primitive_yaml;
};

const std::string kMaterial =
    "materials:\n  rock:\n    bulk_modulus: 13.46e9\n    shear_modulus: 10.95e9\n"
    "time: {end: 1, step: 1}\n";

const std::vector<Case>& cases() {
  static const std::vector<Case> all = {
      {"example1",
       2,
       "example1.geo",
       2.5e-3,
       {0, 0, 0},
       {0.25, 0.5, 0},
       "ppm: 1\ndimension: 2\ngeometry:\n  domain: {gmsh: example1.geo}\n"
       "  spacing: 2.5e-3\n  horizon_ratio: 3.05\n"
       "  cracks: [{name: precrack, gmsh_physical: precrack}]\n"
       "  sets: {top: {gmsh_physical: top}, bottom: {gmsh_physical: bottom}}\n"
       "  regions: [{material: rock, gmsh_physical: plate}]\n" +
           kMaterial,
       "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [0.25, 0.5]}}\n"
       "  spacing: 2.5e-3\n  horizon_ratio: 3.05\n"
       "  cracks: [{name: precrack, polyline: [[0, 0.25], [0.05, 0.25]]}]\n"
       "  sets:\n    top: {box: {min: [-1, 0.49875], max: [1, 1]}}\n"
       "    bottom: {box: {min: [-1, -1], max: [1, 0.00125]}}\n" +
           kMaterial},
      {"ball3d",
       3,
       "sphere_crack.geo",
       5e-3,
       {-0.2, -0.2, -0.2},
       {0.2, 0.2, 0.2},
       "ppm: 1\ndimension: 3\ngeometry:\n  domain: {gmsh: sphere_crack.geo}\n"
       "  spacing: 5.0e-3\n  horizon_ratio: 3.05\n"
       "  cracks: [{name: notch, gmsh_physical: notch}]\n"
       "  regions: [{material: rock, gmsh_physical: ball}]\n" +
           kMaterial,
       "ppm: 1\ndimension: 3\ngeometry:\n"
       "  domain: {sphere: {center: [0, 0, 0], radius: 0.2}}\n"
       "  spacing: 5.0e-3\n  horizon_ratio: 3.05\n"
       "  cracks: [{name: notch, polygon: [[-0.25, -0.25, 0], [0, -0.25, 0], [0, 0.25, 0], "
       "[-0.25, 0.25, 0]]}]\n" +
           kMaterial},
  };
  return all;
}

const Case& case_of(const benchmark::State& state) {
  return cases()[static_cast<std::size_t>(state.range(0))];
}

ppm::discretization::Points fill_box(const Case& c) {
  ppm::discretization::Domain box;
  box.shapes.push_back(ppm::discretization::BoxShape{c.lo, c.hi});
  return ppm::discretization::fill_lattice(box, c.dim, c.spacing, {0, 0, 0});
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Baseline {
  double seconds = 0.0;
  Index points = 0;
};

/// fill_lattice of the bounding box: the fastest of 20 runs.
const Baseline& baseline(const Case& c) {
  static std::map<std::string, Baseline> cache;
  auto& b = cache[c.name];
  if (b.points > 0) return b;
  b.seconds = 1e300;
  for (int k = 0; k < 20; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto p = fill_box(c);
    b.seconds = std::min(b.seconds, seconds_since(t0));
    b.points = p.size();
  }
  return b;
}

std::shared_ptr<const ppm::geometry::CadDomain> cad_of(const Case& c) {
  static std::map<std::string, std::shared_ptr<const ppm::geometry::CadDomain>> cache;
  auto& slot = cache[c.name];
  if (!slot) slot = ppm::geometry::CadDomain::load(data(c.geo), c.dim, c.spacing);
  return slot;
}

/// Runs `body` per iteration; sets the counters from the fastest iteration's wall time
/// (the machine may be shared: the minimum is the stable estimate).
template <class Body>
void timed(benchmark::State& state, const Case& c, Body body) {
  const Baseline& base = baseline(c);
  double t = 1e300;
  Index points = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    points = body();
    t = std::min(t, seconds_since(t0));
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["ratio"] = t / base.seconds;
  if (points > 0)
    state.counters["per_point_ratio"] =
        (t / static_cast<double>(points)) / (base.seconds / static_cast<double>(base.points));
  state.SetLabel(c.name);
}

void BM_FillLatticeBox(benchmark::State& state) {
  const Case& c = case_of(state);
  timed(state, c, [&] {
    auto p = fill_box(c);
    benchmark::DoNotOptimize(p.x.data());
    return p.size();
  });
}

void BM_CadLoad(benchmark::State& state) {
  const Case& c = case_of(state);
  timed(state, c, [&] {
    const auto cad = ppm::geometry::CadDomain::load(data(c.geo), c.dim, c.spacing);
    benchmark::DoNotOptimize(cad.get());
    return Index{0};
  });
}

void BM_CadFill(benchmark::State& state) {
  const Case& c = case_of(state);
  const auto cad = cad_of(c);
  timed(state, c, [&] {
    auto p = cad->fill({0, 0, 0});
    benchmark::DoNotOptimize(p.x.data());
    return p.size();
  });
}

void BM_CadVolumeSet(benchmark::State& state) {
  const Case& c = case_of(state);
  const auto cad = cad_of(c);
  const auto points = cad->fill({0, 0, 0});
  const std::string group = c.dim == 2 ? "plate" : "ball";
  timed(state, c, [&] {
    const auto set = cad->physical_points(points, group);
    benchmark::DoNotOptimize(set.data());
    return static_cast<Index>(set.size());
  });
}

void build(benchmark::State& state, bool gmsh) {
  const Case& c = case_of(state);
  const auto scene =
      ppm::io::parse_scene_text(gmsh ? c.gmsh_yaml : c.primitive_yaml, data("scene.yaml"));
  Index bonds = 0, cut = 0;
  timed(state, c, [&] {
    const auto backend = ppm::geometry::cad_backend();
    const auto model = ppm::simulation::build_model(scene, gmsh ? &backend : nullptr);
    const auto summary = ppm::simulation::summarize(model);
    bonds = summary.bonds;
    cut = summary.cut_per_crack.empty() ? 0 : summary.cut_per_crack[0].second;
    return summary.points;
  });
  state.counters["bonds"] = static_cast<double>(bonds);
  state.counters["bonds_cut"] = static_cast<double>(cut);
}

void BM_BuildModelGmsh(benchmark::State& state) {
  build(state, true);
}
void BM_BuildModelPrimitive(benchmark::State& state) {
  build(state, false);
}

void cases_arg(benchmark::internal::Benchmark* b) {
  b->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(BM_FillLatticeBox)->Apply(cases_arg);
BENCHMARK(BM_CadLoad)->Apply(cases_arg);
BENCHMARK(BM_CadFill)->Apply(cases_arg);
BENCHMARK(BM_CadVolumeSet)->Apply(cases_arg);
BENCHMARK(BM_BuildModelGmsh)->Apply(cases_arg);
BENCHMARK(BM_BuildModelPrimitive)->Apply(cases_arg);

}  // namespace

BENCHMARK_MAIN();
