// Distributed runs of ppm-solve over MPI with PETSc (issue 10, docs/parallel.md).
//
// Every rank reads (or builds) the whole model, partitions the points by recursive
// coordinate bisection (partition.hpp) and builds its sub-model: owned points plus ghosts
// out to two family hops (the tangent's 2 delta stencil). The existing kernels
// (physics::Mechanics, physics::Flow) run unchanged on the sub-model; the owned rows of
// their residuals and tangents are kept and assembled into PETSc objects; ghosts are
// refreshed by VecScatter after every Newton update. Bond breakage is decided on the
// rank that owns the bond's smaller global end (the serial loop's side) and the newly
// broken bonds are exchanged, so a bond is broken on every rank that holds it. Output is
// gathered on rank 0 and written with io::ResultsWriter: the results file has the serial
// schema.
//
// Supported subset (check_supported refuses the rest with an InputError naming the key):
// dry mechanics (quasi-static or implicit Newmark, correspondence or ordinary, bond
// breakage with either rule, staggered re-solves, gravity, displacement and force
// conditions), flow on a rigid skeleton (saturated or unsaturated, pressure and flux
// conditions) and coupled flow-deformation with the undrained (default) or drained split,
// with fracture flow (a global fracture numbering in the serial order, the flow unknown
// [p; p_f] over one PETSc matrix), checkpoints and --restart (the serial /checkpoint
// schema, gathered to rank 0 in the serial order: a checkpoint restarts on any number of
// ranks, serially too). Not supported: the fixed_stress split, pcg_bond.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "io/model_file.hpp"
#include "io/scene.hpp"
#include "simulation/simulation.hpp"

namespace ppm::parallel {

/// Throws InputError (exit 2) naming the scene key of the first feature the distributed
/// path does not support (`restart` is accepted: --restart is supported).
void check_supported(const io::Scene& scene, bool restart);

/// What this rank holds and exchanges.
struct CommStats {
  int rank = 0, size = 1;
  Index owned_points = 0;
  Index ghost_points = 0;
  Index local_bonds = 0;
  long halo_updates = 0;             ///< ghost refreshes so far (all fields)
  double halo_bytes = 0.0;           ///< bytes received by ghost refreshes so far
  double bytes_per_update = 0.0;     ///< bytes received per refresh of the main field
  long bond_exchange_bytes = 0;      ///< bytes of broken-bond lists received so far
  long fracture_exchange_bytes = 0;  ///< bytes of new-fracture-point lists received so far
  Index fracture_unknowns = 0;       ///< local fracture unknowns (owned and ghost)
};

class ParallelSimulation {
 public:
  /// Collective over PETSC_COMM_WORLD; an Environment must exist. Throws as
  /// check_supported does for unsupported scenes.
  ParallelSimulation(const io::Scene& scene, const io::Model& model, int threads = 1);
  ~ParallelSimulation();

  const simulation::Layout& layout() const;
  /// One step (collective); false with `why` when Newton failed (state unchanged).
  bool advance(double dt, std::string* why = nullptr);
  /// The time loop of simulation::Simulation::run (same cut-back controller, history and
  /// output steps); rank 0 writes options.output_path. Checkpoints as the serial run
  /// (output.checkpoint_every, output.checkpoint_minutes on rank 0's clock, a stop request,
  /// the last good state of a failed step) in the serial schema; options.restart continues
  /// from the checkpoint in options.output_path (written by any number of ranks).
  simulation::RunSummary run(const simulation::RunOptions& options);

  // Gathered state in the serial numbering, on every rank (collective calls).
  double time() const;
  std::vector<double> displacement() const;
  std::vector<double> velocity() const;
  std::vector<std::uint8_t> broken() const;  ///< [nnz] of the global family
  std::vector<double> damage() const;
  std::vector<double> dissipated_energy() const;
  std::vector<double> pressure() const;    ///< empty without fluid
  std::vector<double> saturation() const;  ///< empty without fluid
  /// Simulation::effective_stress, gathered (collective); empty for a rigid skeleton.
  std::vector<double> effective_stress() const;
  /// p_f per point (NaN where not a fracture point), a_f per point (0 there); empty
  /// without fracture flow. P_f: the global number of fracture unknowns.
  std::vector<double> fracture_pressure() const;
  std::vector<double> aperture() const;
  Index fracture_pressure_unknowns() const;
  std::vector<double> reaction(const std::string& set) const;
  double external_work() const;
  double stored_energy() const;
  double dissipated_energy_total() const;
  double water_balance_error() const;
  Index broken_bond_count() const;
  const simulation::StepReport& last_step() const;
  CommStats comm_stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ppm::parallel
