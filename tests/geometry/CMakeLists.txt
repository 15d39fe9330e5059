# CAD domains (gmsh + CGAL): areas/volumes, equality with libppm's primitives and
# selectors, cracks from physical groups, errors naming the file. Data in data/.
ppm_add_test(test_geometry SOURCES test_cad_domain.cpp test_cad_sets_cracks.cpp
             LIBS ppm::geometry ppm::simulation LABELS unit)
# Sweep of gmsh's tutorials and demos (package gmsh-doc, from tools/install-deps):
# 14-21 s on 2 cores, hence long.
find_package(ZLIB REQUIRED)
ppm_add_test(test_geo_tutorials SOURCES test_geo_tutorials.cpp LIBS ppm::geometry ZLIB::ZLIB
             LABELS long)
