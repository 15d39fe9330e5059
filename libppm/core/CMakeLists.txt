ppm_add_layer(core SOURCES error.cpp expression.cpp)
