# Scene parser tests (owned with libppm/io/scene*.cpp) and HDF5 file tests.
ppm_add_test(test_scene SOURCES test_scene.cpp test_scene_malformed.cpp LIBS ppm::io LABELS unit)
ppm_add_test(test_files SOURCES test_model_file.cpp test_results_file.cpp test_hdf5_screen.cpp
             LIBS ppm::io LABELS unit)
