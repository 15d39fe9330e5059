#!/usr/bin/env bash
# Example 1 (paper §4.1): mode-I crack. See README.md; options in ../common.sh.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../common.sh"
# Smoke: d = 1 cm (1,250 points), dt = 100 s to t = 4000 s (twice the paper's loading
# time: with G_c = 95 J/m^2 LEFM puts initiation at t = 2,940 s, beyond the paper's 2,000 s;
# the smoke lattice breaks its first bond at 3,100 s; README "Why the crack starts later").
smoke_overrides=(geometry.spacing=1.0e-2 "time={end: 4000, step: 100, beta3: 1.0}"
                 output.every=5)
paper_overrides=()  # the scene as written: d = 2.5 mm, dt = 1 s, t = 2000 s
main "$@"
