// ppm-solve SCENE.yaml [--model model.h5] [-o results.h5] [--threads N] [--check]
// Runs the scene's time loop on its model and writes results.h5 (design §3, §5).
#include <omp.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <spdlog/spdlog.h>

#include "common/cli.hpp"
#include "config.hpp"
#include "core/error.hpp"
#include "io/model_file.hpp"
#include "io/results_file.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/resources.hpp"
#include "simulation/simulation.hpp"
#ifdef PPM_WITH_MPI
#include <cstdlib>
#include <optional>

#include "parallel/environment.hpp"
#include "parallel/parallel_simulation.hpp"
#endif

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop.store(true);
}

class LogObserver final : public ppm::simulation::Observer {
 public:
  void on_start(const std::string& d) override { spdlog::info("{}", d); }
  void on_step(const ppm::simulation::StepReport& r, double end_time) override {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "step %lld  t = %.4g / %.4g s  Newton %d  |R| %.2e  broken %lld (+%lld)  %.3f s",
                  static_cast<long long>(r.step), r.time, end_time, r.newton_iterations, r.residual,
                  static_cast<long long>(r.broken_bonds),
                  static_cast<long long>(r.new_broken_bonds), r.wall_seconds);
    progress_.update(end_time > 0 ? r.time / end_time : 1.0, buf);
    spdlog::debug("{}", buf);
  }
  void on_cutback(double t, double dt, const std::string& why) override {
    progress_.finish();
    spdlog::warn("cut-back at t = {:.6g} s: dt -> {:.4g} s ({})", t, dt, why);
  }
  void on_warning(const std::string& m) override { spdlog::warn("{}", m); }
  void on_rejected(double t, double dt, const std::string& why) override {
    spdlog::debug("adaptive step rejected at t = {:.6g} s: dt -> {:.4g} s ({})", t, dt, why);
  }
  void finish() { progress_.finish(); }

 private:
  ppm::cli::Progress progress_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ppm-solve: runs a periporomechanics scene (pre -> SOLVE -> post) and writes "
      "results.h5.\nExit codes: 0 success, 1 numerical failure (last good state "
      "saved), 2 bad input."};
  std::string scene_path, model_path, output = "results.h5", restart;
  int threads = 0, verbose = 0, quiet = 0;
  bool check = false;
  app.add_option("scene", scene_path, "scene file (YAML, SI units)")->required();
  app.add_option("--model", model_path,
                 "model.h5 from ppm-pre (default: build it from the scene's geometry in memory)");
  app.add_option("-o,--output", output, "results file")->capture_default_str();
  app.add_option("--threads", threads, "threads (default: the scene's solver.threads, else all)");
  app.add_option("--restart", restart,
                 "continue the run checkpointed in this results file (written by a run that was "
                 "interrupted, killed or failed); the file is also the output");
  app.add_flag("--check", check, "validate scene (and model), print the resolved scene, exit");
  app.add_flag("-v,--verbose", verbose, "more log output (-vv for every step)");
  app.add_flag("-q,--quiet", quiet, "warnings and errors only");
  app.set_version_flag("--version", std::string("ppm-solve ") + PPM_VERSION);
  if (const int rc = ppm::cli::parse(app, argc, argv); rc >= 0) return rc;
  ppm::cli::setup_logging("ppm-solve", verbose, quiet);
#ifdef PPM_WITH_MPI
  // Distributed runs (docs/parallel.md): MPI/PETSc start only under mpirun with more than
  // one rank, so the single-process path stays as it is. Rank 0 alone logs.
  std::optional<ppm::parallel::Environment> mpi;
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"})
    if (const char* n = std::getenv(v); n && std::atoi(n) > 1 && !mpi) mpi.emplace();
  if (mpi && mpi->rank() != 0) spdlog::set_level(spdlog::level::off);
#endif

  return ppm::cli::guarded_main("ppm-solve", [&]() {
    const auto scene = ppm::io::load_scene(scene_path);
    for (const auto& w : scene.warnings) spdlog::warn("{}", w);
    // Refuse a scene that cannot fit before allocating anything.
    if (const auto n = ppm::simulation::estimate_point_count(scene); n > 0) {
      const auto e = ppm::simulation::estimate_memory(scene, n);
      if (check)
        spdlog::info("memory estimate (upper bound): {}", e.describe());
      else
        ppm::simulation::check_memory(scene, e);
    }
    ppm::io::Model model;
    if (!restart.empty() && !check) {
      model = ppm::io::ResultsReader(restart).model();  // the run's own model
      ppm::simulation::check_model_against_scene(model, scene, restart);
    } else if (!model_path.empty()) {
      model = ppm::io::read_model(model_path);
      ppm::simulation::check_model_against_scene(model, scene, model_path);
    } else if (!check) {
      spdlog::info("no --model given: building the model from the scene's geometry");
      model = ppm::simulation::build_model(scene);
    }
    if (check) {
      std::cout << ppm::io::resolved_scene_yaml(scene);
      spdlog::info("{}: valid{}", scene_path,
                   model_path.empty() ? "" : " (model " + model_path + " matches)");
      return 0;
    }
    const auto estimate = ppm::simulation::estimate_memory(scene, model.points.size());
    ppm::simulation::check_memory(scene, estimate);
    spdlog::info("memory estimate: {}", estimate.describe());
#ifdef PPM_WITH_MPI
    if (mpi && mpi->size() > 1) {
      if (scene.time.adaptive_max_step > 0.0)
        throw ppm::InputError({ppm::Diagnostic{
            scene.file, 0, 0, "time.adaptive",
            "adaptive steps are not in distributed runs yet: run on one process or use fixed "
            "steps"}});
      ppm::parallel::check_supported(scene, !restart.empty());
      ppm::parallel::ParallelSimulation psim(scene, model, threads > 0 ? threads : 1);
      LogObserver observer;
      ppm::simulation::RunOptions ro;
      ro.output_path = restart.empty() ? output : restart;
      ro.restart = !restart.empty();
      ro.stop = &g_stop;
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      ro.observer = &observer;
      spdlog::info("{}: {} points on {} MPI ranks, t_end = {} s, dt = {} s", scene_path,
                   model.points.size(), mpi->size(), scene.time.end, scene.time.step);
      const auto summary = psim.run(ro);
      observer.finish();
      spdlog::info(
          "done: {} steps in {:.2f} s ({} Newton iterations, {} cut-backs), {} bonds "
          "broken",
          summary.steps, summary.wall_seconds, summary.newton_iterations, summary.cutbacks,
          summary.broken_bonds);
      spdlog::info("results: {}", std::filesystem::absolute(ro.output_path).string());
      return 0;
    }
#endif
    // solver.preconditioner chooses among PETSc's preconditioners (distributed runs);
    // the single-process cg/gmres use ILUT and honour only auto.
    if (scene.solver.preconditioner != ppm::io::PreconditionerChoice::automatic)
      throw ppm::InputError(
          {ppm::Diagnostic{scene.file, 0, 0, "solver.preconditioner",
                           "only auto is available in a single-process run (cg/gmres use "
                           "ILUT); gamg, hypre, jacobi and none are PETSc's, for mpirun -np N "
                           "ppm-solve with N > 1 (docs/parallel.md)"}});
    if (threads <= 0)
      threads = scene.solver.threads > 0 ? scene.solver.threads : omp_get_num_procs();
    omp_set_num_threads(threads);
    ppm::simulation::Simulation sim(scene, model, threads);
    LogObserver observer;
    ppm::simulation::RunOptions ro;
    ro.output_path = restart.empty() ? output : restart;
    ro.restart = !restart.empty();
    ro.stop = &g_stop;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    ro.threads = threads;
    ro.observer = &observer;
    spdlog::info("{}: {} points, {} threads, t_end = {} s, dt = {} s", scene_path,
                 model.points.size(), threads, scene.time.end, scene.time.step);
    const auto summary = sim.run(ro);
    observer.finish();
    spdlog::info(
        "done: {} steps in {:.2f} s ({} Newton iterations, {} factorizations, {} GMRES iterations, "
        "{} cut-backs{}), "
        "{} bonds broken, dissipated {:.4g} J, external work {:.4g} J",
        summary.steps, summary.wall_seconds, summary.newton_iterations, summary.factorizations,
        summary.linear_iterations, summary.cutbacks,
        scene.time.adaptive_max_step > 0.0
            ? ", " + std::to_string(summary.rejected_steps) + " adaptive steps rejected" +
                  (summary.held_steps > 0
                       ? ", " + std::to_string(summary.held_steps) + " held at their estimate"
                       : std::string())
            : std::string(),
        summary.broken_bonds, summary.dissipated_energy, summary.external_work);
    if (summary.mechanics_times.total() > 0.0)
      spdlog::info("time in mechanics: {}", summary.mechanics_times.describe());
    if (summary.flow_times.total() > 0.0)
      spdlog::info("time in flow: {}", summary.flow_times.describe());
    spdlog::info("time per phase: {}", summary.phases.describe(summary.wall_seconds));
    spdlog::info("results: {}", std::filesystem::absolute(ro.output_path).string());
    return 0;
  });
}
