#!/usr/bin/env bash
# Example 4 (paper §4.4): drying cracks in 3D. See README.md; options in ../common.sh.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../common.sh"
# Smoke: d = 9 mm (10 x 4 x 4 = 160 points + 120 layer points), dt = 5 s to t = 60 s. The
# paper's outflow of 1.5 kg/(m^3 s) takes the layer's water (phi S rho_w = 93 kg/m^3) in
# about a minute: larger steps empty it within one step, and from t = 70 s the drying layer
# compacts to zero porosity (see README.md), so the smoke run stops at 60 s.
smoke_overrides=(geometry.spacing=9.0e-3 "time={end: 60, step: 5, beta3: 1.0}" output.every=4)
# Paper: the scene's d = 1.8 mm, dt = 1 s, t = 3 h, with the outflow at 1/100 of the stated
# rate (cracks from about 1.7 h instead of a layer emptied in a minute: README.md), adaptive
# steps of up to 300 s (bonds break in 1-s steps; local pressure error <= 500 Pa) and the
# matrix-free pcg_bond mechanics (the 3D tangent is too dense to factorize at this size).
paper_overrides=("boundary_conditions[1].water_flux=-0.015" solver.linear=pcg_bond
  "time={end: 10800, step: 1.0, beta3: 1.0, adaptive: {max_step: 300, pressure_tolerance: 500}}")
main "$@"
