# ctest driver: the same scene with ppm-solve serially and under mpirun -np 2; the two
# results files must agree (test_parallel --compare: same steps, fields, broken bonds and
# history columns, values to 1e-9). A coupled scene must be refused with exit code 2.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
execute_process(COMMAND ${SOLVE} ${SCENE} -o ${WORK}/serial.h5 --threads 1 -q
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "serial ppm-solve failed (${rc})")
endif()
execute_process(COMMAND ${MPIEXEC} ${NPFLAG} 2 ${PREFLAGS} ${SOLVE} ${SCENE} -o ${WORK}/mpi.h5
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mpirun -np 2 ppm-solve failed (${rc})")
endif()
execute_process(COMMAND ${CHECK} --compare ${WORK}/serial.h5 ${WORK}/mpi.h5 RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "serial and distributed results differ")
endif()
get_filename_component(dir ${SCENE} DIRECTORY)
execute_process(COMMAND ${MPIEXEC} ${NPFLAG} 2 ${PREFLAGS} ${SOLVE} ${dir}/coupled_plate.yaml
                        -o ${WORK}/coupled.h5
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT "${out}${err}" MATCHES "physics.fluid")
  message(FATAL_ERROR "a coupled scene must be refused with exit 2 naming physics.fluid; got "
                      "${rc}: ${out}${err}")
endif()
if(EXISTS ${WORK}/coupled.h5)
  message(FATAL_ERROR "a refused run must write nothing")
endif()
