ppm_add_test(test_material SOURCES test_elastic.cpp test_retention.cpp LIBS ppm::material LABELS unit)
