#!/usr/bin/env bash
# Example 1 (paper §4.1): mode-I crack. See README.md; options in ../common.sh.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../common.sh"
# Smoke: d = 1 cm (1,250 points), dt = 100 s to t = 4000 s (twice the paper's loading
# time: on this coarse lattice the crack starts late, as in examples/default).
smoke_overrides=(geometry.spacing=1.0e-2 "time={end: 4000, step: 100, beta3: 1.0}"
                 output.every=5)
paper_overrides=()  # the scene as written: d = 2.5 mm, dt = 1 s, t = 2000 s
main "$@"
