# The three executables of the pipeline and their shared command-line plumbing.
add_library(ppm_cli STATIC common/cli.cpp)
target_include_directories(ppm_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ppm_cli PUBLIC ppm::core spdlog::spdlog CLI11::CLI11)

add_executable(ppm-pre ppm_pre.cpp)
target_link_libraries(ppm-pre PRIVATE ppm_cli ppm::ppm)
if(PPM_WITH_GEOMETRY)
  target_link_libraries(ppm-pre PRIVATE ppm::geometry)
endif()

add_executable(ppm-solve ppm_solve.cpp)
target_link_libraries(ppm-solve PRIVATE ppm_cli ppm::ppm OpenMP::OpenMP_CXX)

# Post-processing: text/CSV subcommands always; VTK output and figures with PPM_WITH_VTK.
# Crack paths, aperture and comparison: a library of their own so that tests link them.
add_library(ppm_post_core STATIC post/crack_path.cpp post/aperture.cpp post/compare.cpp)
target_include_directories(ppm_post_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ppm_post_core PUBLIC ppm::io nlohmann_json::nlohmann_json Eigen3::Eigen)

set(PPM_POST_SOURCES post/ppm_post.cpp post/commands.cpp post/history_commands.cpp
                     post/crack_commands.cpp)
if(PPM_WITH_VTK)
  include(${CMAKE_CURRENT_SOURCE_DIR}/post/vtk_sources.cmake OPTIONAL RESULT_VARIABLE _vtk_src)
endif()
add_executable(ppm-post ${PPM_POST_SOURCES})
target_include_directories(ppm-post PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ppm-post PRIVATE ppm_cli ppm_post_core ppm::io nlohmann_json::nlohmann_json)
if(PPM_WITH_VTK AND PPM_POST_VTK_SOURCES)
  target_sources(ppm-post PRIVATE ${PPM_POST_VTK_SOURCES})
  target_link_libraries(ppm-post PRIVATE ${VTK_LIBRARIES})
  vtk_module_autoinit(TARGETS ppm-post MODULES ${VTK_LIBRARIES})
  target_compile_definitions(ppm-post PRIVATE PPM_POST_VTK=1)
endif()
add_subdirectory(study)
