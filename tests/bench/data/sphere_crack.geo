// Ball of radius 0.2 m about the origin with a planar edge crack: the square
// x in [-0.25, 0], y in [-0.25, 0.25] at z = 0 (half way between two lattice layers for
// the origin 0), a separate surface: physical surface "notch". OpenCASCADE. At
// d = 5 mm: about 268 000 points.
SetFactory("OpenCASCADE");
Sphere(1) = {0, 0, 0, 0.2};
Rectangle(100) = {-0.25, -0.25, 0, 0.25, 0.5};
Physical Volume("ball") = {1};
Physical Surface("notch") = {100};
