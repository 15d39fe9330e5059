// Ball of radius 0.5 about (0.1, -0.2, 0.3) (OpenCASCADE).
SetFactory("OpenCASCADE");
Sphere(1) = {0.1, -0.2, 0.3, 0.5};
Physical Volume("ball") = {1};
