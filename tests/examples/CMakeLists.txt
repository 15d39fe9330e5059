# Issue 7: example smoke runs against golden numbers and the ppm-study Terzaghi sweep.
# They drive the executables (ppm-pre/-solve/-post/-study), so they need gmsh (.geo domains).
# Each test takes 10-20 s of CPU; the timeout (wall, per test) allows a machine loaded 10x.
if(PPM_WITH_GEOMETRY)
  ppm_add_test(test_examples SOURCES test_examples.cpp LIBS nlohmann_json::nlohmann_json
               LABELS regression TIMEOUT 900)
  target_compile_definitions(test_examples PRIVATE PPM_TOOLS_DIR="$<TARGET_FILE_DIR:ppm-solve>")
  add_dependencies(test_examples ppm-pre ppm-solve ppm-post ppm-study)
endif()
