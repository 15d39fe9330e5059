ppm_add_layer(simulation SOURCES simulation.cpp scene_physics.cpp model_builder.cpp resources.cpp DEPENDS ppm::io ppm::solver ppm::physics)
