# Hostile-file corpus (tests/hostile/README.md): every corrupted or hostile input listed
# in manifest.txt must make its tool exit 2 with a message naming the file and the
# problem, and leave every output file untouched. make_hostile_h5 derives the HDF5
# variants from a valid model and results file that the driver builds first.
add_executable(make_hostile_h5 make_hostile_h5.cpp)
target_link_libraries(make_hostile_h5 PRIVATE ppm::io hdf5::hdf5)

if(PPM_WITH_GEOMETRY)
  set(_ppm_hostile_geometry ON)
else()
  set(_ppm_hostile_geometry OFF)
endif()
add_test(NAME hostile.files
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/hostile_test.sh $<TARGET_FILE_DIR:ppm-solve>
                 ${PROJECT_SOURCE_DIR} $<TARGET_FILE:make_hostile_h5> ${_ppm_hostile_geometry})
set_tests_properties(hostile.files PROPERTIES LABELS "regression" TIMEOUT 600)
