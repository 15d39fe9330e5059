#!/usr/bin/env bash
# Example 2 (paper §4.2): mode-II crack. See README.md; options in ../common.sh.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../common.sh"
# Smoke: d = 2 mm (1,200 points), dt = 1 s to t = 40 s (u_x = 4e-2 mm).
smoke_overrides=(geometry.spacing=2.0e-3 "time={end: 40, step: 1, beta3: 1.0}" output.every=5)
paper_overrides=()  # the scene as written: d = 0.5 mm, dt = 0.02 s, t = 30 s
main "$@"
