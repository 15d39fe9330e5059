# hostile: a recursive alias (an anchor used inside its own node)
ppm: 1
dimension: 2
geometry: &g {domain: *g}
