// Example 4 (paper §4.4, Figure 33): parallelepiped 90 mm x 36 mm x 36 mm (x, y, z),
// volume 1.1664e-4 m^3 = 20,000 points x (1.8 mm)^3 (50 x 20 x 20). OpenCASCADE kernel.
// Physical volume "specimen"; physical surface "base" (z = 0, held) and "top" (z = H,
// where the drying boundary layer of thickness delta is attached by the scene).
SetFactory("OpenCASCADE");
L = 0.09; B = 0.036; H = 0.036;
Box(1) = {0, 0, 0, L, B, H};
Physical Volume("specimen") = {1};
Physical Surface("base") = {5};
Physical Surface("top") = {6};
