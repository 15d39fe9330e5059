# ppm-study sweep (issue 7, error against run time): example 1 at four lattice spacings at
# fixed m = 3 (d = 10, 7.07, 5, 3.54 mm: 1,250 to 10,000 points), fracture flow on, loaded
# to t = 4,000 s (u_y = 9.4e-2 mm) so that the crack runs at every resolution (it starts
# near t = 2,600-3,100 s, README "Why the crack starts later than in the paper"). Errors
# against the finest run: peak load and crack path (Hausdorff distance of the grown paths).
# Run: build/release/tools/ppm-study run examples/01-mode-i/sweep-d.yaml -o out/ex1-sweep-d
scene: scene.yaml
name: ex1-spacing
parameters:
  geometry.spacing: [1.0e-2, 7.07e-3, 5.0e-3, 3.54e-3]
refine: geometry.spacing
threads: 1
timeout: 1800
set:
  time.end: 4000
  time.step: 50
  output.every: 10
error:
  - {kind: peak_load, set: top, component: 1}
  - {kind: crack_path, include_precut: false}
