// Weak-scaling driver for weak_scaling.sh (docs/parallel.md): a 2D plate of
// `columns_per_rank` x `rows` points per rank (the plate widens with the ranks), pulled
// at the top for `steps` quasi-static steps through ParallelSimulation. Rank 0 prints one
// line of key=value: ranks, points, owned and ghost points per rank (max), time per step,
// ghost-refresh bytes received per step per rank (max) and per refresh.
// Usage: bench_weak COLUMNS_PER_RANK ROWS STEPS [direct|cg]
#include <petscsys.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "io/scene.hpp"
#include "parallel/environment.hpp"
#include "parallel/parallel_simulation.hpp"
#include "simulation/model_builder.hpp"

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: bench_weak COLUMNS_PER_RANK ROWS STEPS [direct|cg]\n");
    return 2;
  }
  ppm::parallel::Environment env;
  const int cols = std::stoi(argv[1]) * env.size(), rows = std::stoi(argv[2]);
  const int steps = std::stoi(argv[3]);
  const std::string linear = argc > 4 && std::string(argv[4]) == "cg" ? "cg" : "auto";
  const double d = 0.001, w = cols * d, h = rows * d;
  const std::string text =
      "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" + std::to_string(w) +
      ", " + std::to_string(h) + "]}}\n  spacing: 0.001\n  horizon_ratio: 3\n" +
      "  sets:\n    bottom: {box: {min: [-1, -1], max: [1000, 0.00101]}}\n" +
      "    top: {box: {min: [-1, " + std::to_string(h - 0.00101) + "], max: [1000, 1000]}}\n" +
      "materials:\n  rock:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e9\n" +
      "    shear_modulus: 0.6e9\n" + "physics: {fluid: none}\nboundary_conditions:\n" +
      "  - {set: bottom, displacement: {x: 0, y: 0}}\n" +
      "  - {set: top, displacement: {x: 0, y: \"1.0e-6*t\"}}\n" +
      "time: {end: " + std::to_string(steps) + ", step: 1}\n" + "solver: {linear: " + linear +
      ", linear_rtol: 1.0e-10}\n";
  try {
    const auto scene = ppm::io::parse_scene_text(text, "weak.yaml");
    const auto model = ppm::simulation::build_model(scene);
    ppm::parallel::ParallelSimulation sim(scene, model, 1);
    const auto before = sim.comm_stats();
    MPI_Barrier(PETSC_COMM_WORLD);
    const auto t0 = std::chrono::steady_clock::now();
    long newton = 0;
    for (int k = 0; k < steps; ++k) {
      std::string why;
      if (!sim.advance(1.0, &why)) {
        std::fprintf(stderr, "step failed: %s\n", why.c_str());
        return 1;
      }
      newton += sim.last_step().newton_iterations;
    }
    MPI_Barrier(PETSC_COMM_WORLD);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto cs = sim.comm_stats();
    double mine[4] = {static_cast<double>(cs.owned_points), static_cast<double>(cs.ghost_points),
                      (cs.halo_bytes - before.halo_bytes) / steps +
                          static_cast<double>(cs.bond_exchange_bytes) / steps,
                      cs.bytes_per_update};
    double worst[4];
    MPI_Reduce(mine, worst, 4, MPI_DOUBLE, MPI_MAX, 0, PETSC_COMM_WORLD);
    if (env.rank() == 0)
      std::printf(
          "ranks=%d points=%lld linear=%s owned_max=%.0f ghosts_max=%.0f "
          "time_per_step_s=%.4f newton_per_step=%.2f halo_bytes_per_step_rank=%.0f "
          "halo_bytes_per_refresh=%.0f\n",
          env.size(), static_cast<long long>(model.points.size()), linear.c_str(), worst[0],
          worst[1], wall / steps, static_cast<double>(newton) / steps, worst[2], worst[3]);
    // linear=auto is MUMPS (direct), linear=cg is CG + GAMG.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
