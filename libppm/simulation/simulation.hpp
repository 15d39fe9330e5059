// The time loop of ppm-solve for a scene and its model: implicit Newmark (63)-(65) or
// quasi-static equilibrium, Newton with factorization reuse, energy-based bond breakage
// (Algorithm 3, design §6.2), automatic step cut-back, reactions and energy history.
// The library prints nothing: progress goes to an Observer, failures are exceptions
// carrying a report, after the last good state has been written.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/model_file.hpp"
#include "io/results_file.hpp"
#include "io/scene.hpp"
#include "solver/newton.hpp"

namespace ppm::simulation {

/// What one completed (sub)step did.
struct StepReport {
  Index step = 0;  ///< nominal step index (time = step * dt when no cut-back)
  double time = 0.0;
  double dt = 0.0;
  int newton_iterations = 0;       ///< mechanical stage
  int newton_iterations_flow = 0;  ///< flow stage
  int factorizations = 0;          ///< mechanical and flow stages
  int linear_iterations = 0;  ///< GMRES on kept factorizations / iterative solvers, both stages
  int cutbacks = 0;           ///< cut-backs before this step succeeded
  int staggered_solves = 0;
  int coupling_iterations = 0;  ///< extra mechanics + flow passes (fixed_stress split)
  Index new_broken_bonds = 0;
  Index broken_bonds = 0;  ///< bonds broken during the run so far (pre-cut excluded)
  /// Points whose shape tensor is degenerate after this step (too few unbroken or
  /// non-coplanar bonds): bond-based springs replace their correspondence part (design §6.1).
  Index degenerate_points = 0;
  /// The implicit fracture predictor's Newton stagnated and the step was solved with the
  /// fracture load frozen at the explicit predictor (74) (physics.fracture_predictor).
  bool explicit_fracture_load = false;
  /// Points of fragments cut off from every support after this step
  /// (discretization::detached_points): no water force on them; held in place when
  /// quasi-static.
  Index detached_points = 0;
  double residual = 0.0;
  double wall_seconds = 0.0;
  /// time.adaptive: the step's local pressure error estimate over its tolerance
  /// (Simulation::Impl::pressure_error_ratio; 0 without fluid or adaptive steps).
  double error_ratio = 0.0;
  /// time.adaptive: accepted above the tolerance because its shorter retry did not lower
  /// the estimate (the transient it started with, not its own error).
  bool error_held = false;
};

class Observer {
 public:
  virtual ~Observer() = default;
  virtual void on_start(const std::string& /*description*/) {}
  virtual void on_step(const StepReport& /*report*/, double /*end_time*/) {}
  virtual void on_cutback(double /*time*/, double /*new_dt*/, const std::string& /*why*/) {}
  virtual void on_warning(const std::string& /*message*/) {}
  /// time.adaptive: a step longer than the base step was rejected (bonds broke in it, its
  /// pressure error exceeded the tolerance, or a stage failed) and is redone with `new_dt`.
  virtual void on_rejected(double /*time*/, double /*new_dt*/, const std::string& /*why*/) {}
};

struct RunOptions {
  std::string output_path;  ///< results.h5 ("" = keep in memory only)
  int threads = 1;
  Observer* observer = nullptr;
  /// Continue the run checkpointed in output_path (ppm-solve --restart): the state,
  /// history and output steps up to the checkpoint are kept, the rest recomputed.
  bool restart = false;
  /// Polled after every step; when it becomes true the run writes a checkpoint and
  /// throws Interrupted (SIGINT/SIGTERM in ppm-solve).
  const std::atomic<bool>* stop = nullptr;
};

/// Thrown by run() after an interruption was requested and the checkpoint written.
class Interrupted : public Error {
 public:
  explicit Interrupted(const std::string& what) : Error(what) {}
  ExitCode exit_code() const override { return ExitCode::numerical_failure; }
};

struct RunSummary {
  Index steps = 0;  ///< completed (sub)steps
  double end_time = 0.0;
  Index broken_bonds = 0;
  int cutbacks = 0;
  /// time.adaptive: longer steps rejected and redone shorter (not cut-backs).
  int rejected_steps = 0;
  /// time.adaptive: steps accepted with their error estimate held (StepReport::error_held).
  int held_steps = 0;
  /// Steps solved with the explicit fracture load after the implicit predictor stagnated.
  int explicit_fracture_steps = 0;
  /// Points on fragments cut off from every support at the end (StepReport).
  Index detached_points = 0;
  long newton_iterations = 0;
  long factorizations = 0;
  long linear_iterations = 0;
  double wall_seconds = 0.0;
  double external_work = 0.0;
  double stored_energy = 0.0;
  double kinetic_energy = 0.0;
  double dissipated_energy = 0.0;
  /// Where the stages' Newton time went (residuals, tangents, factorizations, solves).
  solver::NewtonTimes mechanics_times, flow_times;
  /// Wall seconds of each part of the accepted and rejected steps (the two stages include
  /// their Newton times above) and of the output: what a step costs around its solves.
  struct Phases {
    double flow_predictor = 0.0;  ///< the undrained predictor's coefficients (begin of step)
    double mechanics = 0.0;       ///< the mechanical stage (Newton, re-solves after breakage)
    double bonds = 0.0;           ///< bond checks, commits, fragments, preconditioner updates
    double flow = 0.0;            ///< the flow stage (p~ at the converged u, Newton, coupling)
    double accept = 0.0;          ///< reactions, energies, water mass of an accepted step
    double output = 0.0;          ///< history rows, results and checkpoints
    std::string describe(double wall) const;
  } phases;
};

/// Unknown counts and active stages (design §7), for the log and the tests.
struct Layout {
  Index points = 0;
  Index displacement_unknowns = 0;
  Index pressure_unknowns = 0;
  Index fracture_pressure_unknowns = 0;
  std::vector<std::string> stages;  ///< e.g. {"mechanics (quasi-static)", "bond breakage"}
};

/// The run log's warning when fragments cut off from every support reach `count` points
/// (StepReport::detached_points); shared by the serial and the distributed runner.
std::string fragment_warning(Index count, bool inertia);

class Simulation {
 public:
  Simulation(const io::Scene& scene, const io::Model& model, int threads = 1);
  ~Simulation();

  const Layout& layout() const;

  /// Advances one step of size dt from the current state. Returns false (state
  /// unchanged) when Newton fails; `why` says what failed.
  bool advance(double dt, std::string* why = nullptr);

  /// Runs from the current time to time.end with cut-back on failure and output as
  /// the scene asks. Throws NumericalError after writing the last good state when a
  /// step fails even at the smallest cut-back.
  RunSummary run(const RunOptions& options);

  // State access (read-only views; length N*dim or N or nnz).
  double time() const;
  std::span<const double> displacement() const;
  std::span<const double> velocity() const;
  std::span<const std::uint8_t> broken() const;
  /// Per point, 1 on a fragment cut off from every support (no water force; held in
  /// place when quasi-static), as of the last accepted step.
  std::span<const std::uint8_t> detached() const;
  std::span<const double> bond_energy() const;
  std::vector<double> damage() const;                 ///< (38), pre-cut bonds counted
  std::span<const double> dissipated_energy() const;  ///< J/m^3 per point
  std::span<const double> pressure() const;           ///< p_w per point [Pa] (empty if dry)
  std::vector<double> saturation() const;             ///< S_r per point (empty if dry)
  /// Effective stress per point [Pa], row-major dim x dim, tension positive
  /// (Mechanics::stress: the correspondence P with the initial effective stress, the
  /// ordinary model's at its nonlocal F, 0 at degenerate points); empty for a rigid
  /// skeleton. The total stress is this minus S_r p_w on the diagonal.
  std::vector<double> effective_stress() const;
  /// Fracture pressure p_f per point [Pa]: NaN where a point is not a fracture point;
  /// empty without fracture flow.
  std::vector<double> fracture_pressure() const;
  /// Flow aperture a_f per point [m] (floored, design §6.2): 0 where a point is not a
  /// fracture point; empty without fracture flow.
  std::vector<double> aperture() const;
  /// P_f: fracture-pressure unknowns now (0 without fracture flow).
  Index fracture_pressure_unknowns() const;
  /// Last step, relative to the water mass (bulk + fracture water with fracture flow).
  double water_balance_error() const;
  /// Sum of the residual (the force the constraints apply) over a set's points.
  std::vector<double> reaction(const std::string& set) const;
  double external_work() const;
  double stored_energy() const;
  double kinetic_energy() const;
  double dissipated_energy_total() const;          ///< J (per unit thickness in 2D)
  Index broken_bond_count() const;                 ///< broken during the run (pairs)
  double critical_bond_energy(Index point) const;  ///< w_cr of the point's material
  const StepReport& last_step() const;

  /// Test hook: called with (step about to be solved, residual) after every residual
  /// evaluation, so tests can inject NaN or divergence. Empty by default.
  void set_residual_hook(std::function<void(Index, std::span<double>)> hook);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ppm::simulation
