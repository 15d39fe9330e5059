# ctest driver: each scene with ppm-solve serially and under mpirun -np 2; the two results
# files must agree (test_parallel --compare: same steps, fields, broken bonds and history
# columns, values to 1e-9): the dry cracking plate, its saturated (coupled, undrained split)
# version and that with fracture flow (fracture_plate.yaml, and two variants of it below).
# Refused with exit 2 naming the key, writing nothing: the fixed-stress split under mpirun,
# and a PETSc preconditioner (solver.preconditioner) in a single-process run.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
get_filename_component(dir ${SCENE} DIRECTORY)
# Fracture-flow variants: water injected at the crack mouth (fracture_injection), and the
# explicit fracture predictor with a prescribed fracture pressure there.
file(READ ${dir}/fracture_plate.yaml text)
set(top_set "    top: {box: {min: [-1, 0.02899], max: [2, 2]}}")
set(top_bc "  - {set: top, displacement: {x: 0, y: \"2.0e-6*t\"}, pressure: 0}")
string(REPLACE "${top_set}"
               "${top_set}\n    mouth: {box: {min: [-1, 0.0135], max: [0.0035, 0.0165]}}" text
               "${text}")
string(REPLACE "${top_bc}" "${top_bc}\n  - {set: mouth, fracture_injection: 1.0}" injected
               "${text}")
string(REPLACE "${top_bc}" "${top_bc}\n  - {set: mouth, fracture_pressure: \"2.0e3*t\"}" text
               "${text}")
string(REPLACE "fracture_force: paper}" "fracture_force: paper, fracture_predictor: explicit}"
               text "${text}")
file(WRITE ${WORK}/fracture_injection.yaml "${injected}")
file(WRITE ${WORK}/fracture_explicit.yaml "${text}")
if(NOT injected MATCHES "fracture_injection" OR NOT text MATCHES "fracture_pressure: "
   OR NOT text MATCHES "end: 3")
  message(FATAL_ERROR "fracture_plate.yaml changed: the derived scenes lost their conditions")
endif()

foreach(scene ${dir}/crack_plate.yaml ${dir}/coupled_plate.yaml ${dir}/fracture_plate.yaml
              ${WORK}/fracture_injection.yaml ${WORK}/fracture_explicit.yaml)
  get_filename_component(name ${scene} NAME_WE)
  execute_process(COMMAND ${SOLVE} ${scene} -o ${WORK}/${name}_serial.h5 --threads 1
                          -q RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "serial ppm-solve ${name} failed (${rc})")
  endif()
  execute_process(COMMAND ${MPIEXEC} ${NPFLAG} 2 ${PREFLAGS} ${SOLVE} ${scene}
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
string(REPLACE "physics: {fluid: saturated}" "physics: {fluid: saturated, split: fixed_stress}"
               text "${text}")
file(WRITE ${WORK}/fixed_stress.yaml "${text}")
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
expect_refused(physics.split ${MPIEXEC} ${NPFLAG} 2 ${PREFLAGS} ${SOLVE}
               ${WORK}/fixed_stress.yaml -o ${WORK}/refused.h5)
expect_refused(solver.preconditioner ${SOLVE} ${WORK}/gamg.yaml -o ${WORK}/refused.h5)
