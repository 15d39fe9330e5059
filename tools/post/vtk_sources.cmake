# VTK part of ppm-post (included by tools/CMakeLists.txt when PPM_WITH_VTK is ON).
# The sources form an object library so that tests/post_vtk links the same objects as
# ppm-post; ppm-post picks them up through PPM_POST_VTK_SOURCES.
set(_ppm_post_vtk_dir ${CMAKE_CURRENT_LIST_DIR})
add_library(ppm_post_vtk OBJECT
  ${_ppm_post_vtk_dir}/vtk_commands.cpp
  ${_ppm_post_vtk_dir}/vtk_export.cpp
  ${_ppm_post_vtk_dir}/render_display.cpp
  ${_ppm_post_vtk_dir}/render_fields.cpp
  ${_ppm_post_vtk_dir}/render_figure.cpp
  ${_ppm_post_vtk_dir}/render_plot.cpp
  ${_ppm_post_vtk_dir}/report.cpp)
target_include_directories(ppm_post_vtk PUBLIC ${_ppm_post_vtk_dir}/..)
target_link_libraries(ppm_post_vtk PUBLIC ppm_cli ppm_post_core ppm::io spdlog::spdlog CLI11::CLI11
                                          ${VTK_LIBRARIES} X11::X11)
# Object factories (OpenGL render window, FreeType text, GL2PS) are registered in the
# translation units that include VTK headers: autoinit goes on the object library.
vtk_module_autoinit(TARGETS ppm_post_vtk MODULES ${VTK_LIBRARIES})
set(PPM_POST_VTK_SOURCES $<TARGET_OBJECTS:ppm_post_vtk>)
