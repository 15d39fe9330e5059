# Tests mirror libppm's folders. Labels: unit (seconds, exact or brute-force oracles),
# regression (golden files), verification (known solutions, convergence rates),
# long (verification that takes tens of seconds; still run by CI).
add_subdirectory(core)
add_subdirectory(discretization)
add_subdirectory(material)
add_subdirectory(linalg)
add_subdirectory(physics)
add_subdirectory(solver)
add_subdirectory(io)
add_subdirectory(simulation)
if(PPM_WITH_GEOMETRY)
  add_subdirectory(geometry)
endif()
add_subdirectory(tools)
if(PPM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
