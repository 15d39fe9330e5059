# CAD domains (gmsh + CGAL): areas/volumes, equality with libppm's primitives and
# selectors, cracks from physical groups, errors naming the file. Data in data/.
ppm_add_test(test_geometry SOURCES test_cad_domain.cpp test_cad_sets_cracks.cpp
             LIBS ppm::geometry ppm::simulation LABELS unit)
