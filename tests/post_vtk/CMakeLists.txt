# ppm-post's VTK output, off-screen figures and plots (tools/post/vtk_*, render_*).
find_package(ZLIB REQUIRED)
ppm_add_test(test_post_vtk SOURCES test_post_vtk.cpp
             LIBS ppm_post_vtk ppm::io ppm::discretization ${VTK_LIBRARIES} ZLIB::ZLIB LABELS unit
             TIMEOUT 120 RUN_SERIAL)
vtk_module_autoinit(TARGETS test_post_vtk MODULES ${VTK_LIBRARIES})
