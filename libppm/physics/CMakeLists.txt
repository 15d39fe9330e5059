ppm_add_layer(physics SOURCES mechanics.cpp flow.cpp fracture_flow.cpp bond_stiffness.cpp
              DEPENDS ppm::linalg ppm::material ppm::discretization Eigen3::Eigen)
