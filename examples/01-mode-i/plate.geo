// Example 1 (paper §4.1, Figure 7): plate 0.25 m x 0.5 m (x by y) in the plane z = 0,
// area 0.125 m^2 = 20,000 points x (2.5 mm)^2. Built-in kernel.
// Physical surfaces: "plate" (all), "bottom_grip" and "top_grip" (strips of height
// `grip` along the bottom and top edges, where the displacement is prescribed).
// Physical curve "notch": the pre-crack from the left edge along y = H/2 to x = a
// (not part of the surface; its crossing bonds are cut by ppm-pre).
W = 0.25; H = 0.5; a = 0.05; grip = 0.0075; lc = 0.02;
Point(1) = {0, 0, 0, lc};
Point(2) = {W, 0, 0, lc};
Point(3) = {W, grip, 0, lc};
Point(4) = {0, grip, 0, lc};
Point(5) = {W, H - grip, 0, lc};
Point(6) = {0, H - grip, 0, lc};
Point(7) = {W, H, 0, lc};
Point(8) = {0, H, 0, lc};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Line(5) = {3, 5};
Line(6) = {5, 6};
Line(7) = {6, 4};
Line(8) = {5, 7};
Line(9) = {7, 8};
Line(10) = {8, 6};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {-3, 5, 6, 7};
Curve Loop(3) = {-6, 8, 9, 10};
Plane Surface(1) = {1};
Plane Surface(2) = {2};
Plane Surface(3) = {3};
// The notch starts 1 mm outside the left edge so that the first column is cut as well.
Point(11) = {-0.001, H / 2, 0, lc};
Point(12) = {a, H / 2, 0, lc};
Line(11) = {11, 12};
Physical Curve("notch") = {11};
Physical Surface("plate") = {1, 2, 3};
Physical Surface("bottom_grip") = {1};
Physical Surface("top_grip") = {3};
