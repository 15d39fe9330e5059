# Verification against known solutions (issue 3): similarity, manufactured solution,
# energy audit, Newton order (verification, ~1 min); fracture energy and LEFM (long).
ppm_add_test(test_verification_mechanics SOURCES test_manufactured.cpp test_similarity_energy.cpp
             test_terzaghi.cpp
             LIBS ppm::simulation LABELS verification)
ppm_add_test(test_verification_long SOURCES test_manufactured_3d.cpp test_fracture_energy.cpp
             LIBS ppm::simulation LABELS long TIMEOUT 1200)
ppm_add_test(test_verification_lefm SOURCES test_lefm.cpp LIBS ppm::simulation
             LABELS verification long TIMEOUT 600)
# Gardner infiltration on a rigid skeleton (issue 4; long: ~7,000 unknowns, ~200 steps).
ppm_add_test(test_verification_infiltration SOURCES test_infiltration.cpp LIBS ppm::simulation
             LABELS verification long TIMEOUT 900)
