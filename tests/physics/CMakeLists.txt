ppm_add_test(test_physics SOURCES test_mechanics.cpp test_flow.cpp LIBS ppm::physics LABELS unit verification)
ppm_add_test(test_bond_stiffness SOURCES test_bond_stiffness.cpp LIBS ppm::physics LABELS unit)
ppm_add_test(test_fracture_flow SOURCES test_fracture_flow.cpp LIBS ppm::physics LABELS unit verification)
