# hostile: an alias to an undefined anchor
ppm: 1
dimension: 2
geometry: *nowhere
