ppm_add_layer(solver SOURCES newton.cpp DEPENDS ppm::linalg)
