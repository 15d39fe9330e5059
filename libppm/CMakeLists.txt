# libppm, the solver library: one folder (and target) per layer, each linking only the
# layers below it. Dependencies: Eigen, SuiteSparse, HDF5, yaml-cpp — nothing else.
#   core -> discretization -> material -> linalg -> physics -> solver -> io -> simulation
add_subdirectory(core)
add_subdirectory(discretization)
add_subdirectory(material)
add_subdirectory(linalg)
add_subdirectory(physics)
add_subdirectory(solver)
add_subdirectory(io)
add_subdirectory(simulation)

add_library(ppm INTERFACE)
add_library(ppm::ppm ALIAS ppm)
target_link_libraries(ppm INTERFACE ppm::simulation ppm::io ppm::solver ppm::physics
                                    ppm::linalg ppm::material ppm::discretization ppm::core)
