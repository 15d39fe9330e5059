ppm_add_layer(io SOURCES scene.cpp scene_schema.cpp model_file.cpp results_file.cpp hdf5_file.cpp
              DEPENDS ppm::material ppm::discretization ppm::core
              PRIVATE_DEPENDS yaml-cpp hdf5::hdf5)
