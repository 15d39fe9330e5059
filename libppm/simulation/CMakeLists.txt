ppm_add_layer(simulation SOURCES simulation.cpp model_builder.cpp DEPENDS ppm::io ppm::solver ppm::physics)
