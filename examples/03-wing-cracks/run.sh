#!/usr/bin/env bash
# Example 3 (paper §4.3): wing cracks. See README.md; options in ../common.sh. The
# suction study: --set initial.suction=1.0e5 (and 2.0e5); the permeability study:
# --set materials.soil.fluid.permeability=1.0e-13 (1e-14, 1e-15); both rules: --rule.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../common.sh"
# Smoke: d = 5 mm (800 points), dt = 50 s to t = 3000 s.
smoke_overrides=(geometry.spacing=5.0e-3 "time={end: 3000, step: 50, beta3: 1.0}" output.every=10)
paper_overrides=()  # the scene as written: d = 1 mm, dt = 1 s, t = 3000 s
main "$@"
