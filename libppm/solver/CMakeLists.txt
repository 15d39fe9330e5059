ppm_add_layer(solver SOURCES newton.cpp predictor.cpp DEPENDS ppm::linalg)
