# ctest driver: each scene with ppm-solve serially and under mpirun -np 2; the two results
# files must agree (test_parallel --compare: same steps, fields, broken bonds and history
# columns, values to 1e-9): the dry cracking plate and its saturated (coupled, undrained
# split) version. Refused with exit 2 naming the key, writing nothing: fracture flow under
# mpirun, and a PETSc preconditioner (solver.preconditioner) in a single-process run.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
get_filename_component(dir ${SCENE} DIRECTORY)
foreach(name crack_plate coupled_plate)
  execute_process(COMMAND ${SOLVE} ${dir}/${name}.yaml -o ${WORK}/${name}_serial.h5 --threads 1
                          -q RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "serial ppm-solve ${name} failed (${rc})")
  endif()
  execute_process(COMMAND ${MPIEXEC} ${NPFLAG} 2 ${PREFLAGS} ${SOLVE} ${dir}/${name}.yaml
                          -o ${WORK}/${name}_mpi.h5 -q
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${name}: ${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "mpirun -np 2 ppm-solve ${name} failed (${rc})")
  endif()
  execute_process(COMMAND ${CHECK} --compare ${WORK}/${name}_serial.h5 ${WORK}/${name}_mpi.h5
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name}: serial and distributed results differ")
  endif()
endforeach()

# Scenes derived from the two above.
file(READ ${dir}/coupled_plate.yaml text)
string(REPLACE "physics: {fluid: saturated}" "physics: {fluid: saturated, fracture_flow: true}"
               text "${text}")
file(WRITE ${WORK}/fracture_flow.yaml "${text}")
file(READ ${dir}/crack_plate.yaml text)
string(REPLACE "solver: {" "solver: {linear: cg, preconditioner: gamg, " text "${text}")
file(WRITE ${WORK}/gamg.yaml "${text}")

function(expect_refused key)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 2 OR NOT "${out}${err}" MATCHES "${key}")
    message(FATAL_ERROR "expected exit 2 naming ${key} from ${ARGN}; got ${rc}: ${out}${err}")
  endif()
  if(EXISTS ${WORK}/refused.h5)
    message(FATAL_ERROR "a refused run must write nothing")
  endif()
endfunction()
expect_refused(physics.fracture_flow ${MPIEXEC} ${NPFLAG} 2 ${PREFLAGS} ${SOLVE}
               ${WORK}/fracture_flow.yaml -o ${WORK}/refused.h5)
expect_refused(solver.preconditioner ${SOLVE} ${WORK}/gamg.yaml -o ${WORK}/refused.h5)
