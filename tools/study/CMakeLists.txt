# ppm-study: error against run time over sweeps of scene keys (issue 7), and scene
# overrides for the example drivers. Runs ppm-pre/ppm-solve/ppm-post as child processes.
add_executable(ppm-study ppm_study.cpp sweep.cpp runner.cpp measures.cpp report.cpp)
target_include_directories(ppm-study PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(ppm-study PRIVATE ppm_cli ppm::io yaml-cpp nlohmann_json::nlohmann_json)
add_dependencies(ppm-study ppm-pre ppm-solve ppm-post)
# Beside ppm-pre, ppm-solve and ppm-post, where `run` looks for them by default.
get_filename_component(_ppm_tools_bin ${CMAKE_CURRENT_BINARY_DIR} DIRECTORY)
set_target_properties(ppm-study PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${_ppm_tools_bin})
