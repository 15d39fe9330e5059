ppm_add_layer(material SOURCES elastic.cpp DEPENDS ppm::core)
