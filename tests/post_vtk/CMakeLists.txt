# ppm-post's VTK output, off-screen figures, plots and reports (tools/post/vtk_*,
# render_*, report.*); the compare and ppm-pre --preview images through the executables.
find_package(ZLIB REQUIRED)
ppm_add_test(test_post_vtk SOURCES test_post_vtk.cpp
             LIBS ppm_post_vtk ppm_post_core ppm::io ppm::discretization ${VTK_LIBRARIES}
                  ZLIB::ZLIB nlohmann_json::nlohmann_json
             LABELS unit TIMEOUT 240 RUN_SERIAL)
vtk_module_autoinit(TARGETS test_post_vtk MODULES ${VTK_LIBRARIES})
add_dependencies(test_post_vtk ppm-post ppm-pre)
target_compile_definitions(test_post_vtk PRIVATE PPM_POST_EXE="$<TARGET_FILE:ppm-post>"
                                                 PPM_PRE_EXE="$<TARGET_FILE:ppm-pre>")
