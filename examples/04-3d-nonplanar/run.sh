#!/usr/bin/env bash
# Example 4 (paper §4.4): drying cracks in 3D. See README.md; options in ../common.sh.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../common.sh"
# Smoke: d = 9 mm (10 x 4 x 4 = 160 points + 120 layer points), dt = 5 s to t = 60 s. The
# paper's outflow of 1.5 kg/(m^3 s) takes the layer's water (phi S rho_w = 93 kg/m^3) in
# about a minute: larger steps empty it within one step, and from t = 70 s the drying layer
# compacts to zero porosity (see README.md), so the smoke run stops at 60 s.
smoke_overrides=(geometry.spacing=9.0e-3 "time={end: 60, step: 5, beta3: 1.0}" output.every=4)
paper_overrides=()  # the scene as written: d = 1.8 mm, dt = 1 s, t = 3 h
main "$@"
