#include "parallel/environment.hpp"

#include <petscsys.h>

#include "core/error.hpp"

namespace ppm::parallel {

Environment::Environment() {
  PetscBool up = PETSC_FALSE;
  PetscInitialized(&up);
  if (!up && PetscInitializeNoArguments() != 0) throw Error("PetscInitialize failed");
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank_);
  MPI_Comm_size(PETSC_COMM_WORLD, &size_);
}

Environment::~Environment() {
  PetscBool up = PETSC_FALSE;
  PetscInitialized(&up);
  if (up) PetscFinalize();
}

int world_rank() {
  PetscBool up = PETSC_FALSE;
  PetscInitialized(&up);
  if (!up) return 0;
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}

int world_size() {
  PetscBool up = PETSC_FALSE;
  PetscInitialized(&up);
  if (!up) return 1;
  int s = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &s);
  return s;
}

}  // namespace ppm::parallel
