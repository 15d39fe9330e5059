// PETSc/MPI start-up for ppm-solve and the tests (issue 10): PetscInitialize without the
// command line (ppm-solve's own options stay CLI11's; PETSc options come from the
// PETSC_OPTIONS environment variable, docs/parallel.md), PetscFinalize at scope exit.
#pragma once

namespace ppm::parallel {

class Environment {
 public:
  Environment();
  ~Environment();
  Environment(const Environment&) = delete;
  Environment& operator=(const Environment&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }

 private:
  int rank_ = 0;
  int size_ = 1;
};

/// Rank and size of PETSC_COMM_WORLD (0 and 1 before an Environment exists).
int world_rank();
int world_size();

}  // namespace ppm::parallel
