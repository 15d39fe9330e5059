ppm_add_test(test_discretization SOURCES test_family.cpp test_crack.cpp test_domain.cpp
             test_selector.cpp LIBS ppm::discretization LABELS unit)
