ppm_add_layer(physics SOURCES mechanics.cpp flow.cpp
              DEPENDS ppm::linalg ppm::material ppm::discretization Eigen3::Eigen)
