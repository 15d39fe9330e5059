# hostile: billion laughs in known keys only (no unknown top-level key to stop at)
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [1, 1]}}
  spacing: 0.1
  cracks: &c1 [&c0 {name: a, polyline: [[0, 0], [1, 1]]}, *c0, *c0, *c0, *c0, *c0, *c0, *c0, *c0, *c0]
  sets: &s1
    s0: &s0 {union: [*c1, *c1, *c1, *c1, *c1, *c1, *c1, *c1, *c1, *c1]}
    s1: &s2 {union: [*s0, *s0, *s0, *s0, *s0, *s0, *s0, *s0, *s0, *s0]}
    s2: &s3 {union: [*s2, *s2, *s2, *s2, *s2, *s2, *s2, *s2, *s2, *s2]}
    s3: &s4 {union: [*s3, *s3, *s3, *s3, *s3, *s3, *s3, *s3, *s3, *s3]}
    s4: &s5 {union: [*s4, *s4, *s4, *s4, *s4, *s4, *s4, *s4, *s4, *s4]}
    s5: &s6 {union: [*s5, *s5, *s5, *s5, *s5, *s5, *s5, *s5, *s5, *s5]}
    s6: &s7 {union: [*s6, *s6, *s6, *s6, *s6, *s6, *s6, *s6, *s6, *s6]}
    s7: &s8 {union: [*s7, *s7, *s7, *s7, *s7, *s7, *s7, *s7, *s7, *s7]}
    s8: {union: [*s8, *s8, *s8, *s8, *s8, *s8, *s8, *s8, *s8, *s8]}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1}
physics: {fluid: none}
time: {end: 1, step: 1}
