ppm_add_layer(discretization SOURCES family.cpp crack.cpp domain.cpp selector.cpp
              DEPENDS ppm::core)
