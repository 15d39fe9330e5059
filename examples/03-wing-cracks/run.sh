#!/usr/bin/env bash
# Example 3 (paper §4.3): wing cracks. See README.md; options in ../common.sh. The
# suction study: --set initial.suction=1.0e5 (and 2.0e5); the permeability study:
# --set materials.soil.fluid.permeability=1.0e-13 (1e-14, 1e-15); both rules: --rule.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../common.sh"
# Smoke: d = 2.5 mm (3,200 points), dt = 100 s to t = 3000 s, and vertical compression
# with both grips clamped (top grip u_x = 0, u_y = -7.75e-7 t: 2.325 mm at the end), so
# that wing cracks grow from the flaw tips (README.md: why not the scene's diagonal load,
# why not d = 5 mm, and the scene's displacement being far below the cracking load).
smoke_overrides=(geometry.spacing=2.5e-3 "time={end: 3000, step: 100, beta3: 1.0}" output.every=10
  'boundary_conditions=[{set: bottom, displacement: {x: 0, y: 0}},
    {set: top, displacement: {x: 0, y: "-7.75e-7*t"}}]')
paper_overrides=()  # the scene as written: d = 1 mm, dt = 1 s, t = 3000 s
main "$@"
