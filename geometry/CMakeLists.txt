# ppm::geometry: CAD domains for ppm-pre (gmsh C++ API + CGAL). gmsh is confined to
# gmsh_model.cpp and CGAL to cad_solid_2d.cpp / cad_solid_3d.cpp (each CGAL translation
# unit costs ~10 s and ~1 GB to compile). Headers are included as "geometry/...".
add_library(ppm_geometry STATIC cad_backend.cpp gmsh_model.cpp cad_solid_2d.cpp
                                cad_solid_3d.cpp geo_sweep.cpp)
add_library(ppm::geometry ALIAS ppm_geometry)
target_include_directories(ppm_geometry PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ppm_geometry PUBLIC ppm::simulation PRIVATE ppm_gmsh)
target_link_libraries(ppm_geometry PRIVATE CGAL::CGAL)
set_target_properties(ppm_geometry PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(PPM_WITH_OPENMP)
  target_link_libraries(ppm_geometry PUBLIC OpenMP::OpenMP_CXX)
endif()
