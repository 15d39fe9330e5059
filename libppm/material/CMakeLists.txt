ppm_add_layer(material SOURCES elastic.cpp retention.cpp DEPENDS ppm::core)
