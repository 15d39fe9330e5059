# ppm-post's crack paths, apertures and comparisons on synthetic broken-bond sets of known
# geometry, and the command line on a synthetic results.h5.
ppm_add_test(test_post SOURCES test_crack_path.cpp test_aperture.cpp test_compare.cpp
             test_post_cli.cpp LIBS ppm_post_core ppm::io LABELS unit)
add_dependencies(test_post ppm-post)
target_compile_definitions(test_post PRIVATE PPM_POST_EXE="$<TARGET_FILE:ppm-post>")
