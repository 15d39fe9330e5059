// Example 2 (paper §4.2, Figure 14): shear plate 80 mm x 60 mm (x by y), area
// 4.8e-3 m^2 = 19,200 points x (0.5 mm)^2. Built-in kernel.
// Physical surfaces: "plate", "bottom_grip", "top_grip" (strips of height `grip`).
// Physical curve "notch": the pre-crack from the left edge along y = H/2 to x = a.
W = 0.08; H = 0.06; a = 0.04; grip = 0.0015; lc = 0.005;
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
Point(11) = {-0.0005, H / 2, 0, lc};
Point(12) = {a, H / 2, 0, lc};
Line(11) = {11, 12};
Physical Curve("notch") = {11};
Physical Surface("plate") = {1, 2, 3};
Physical Surface("bottom_grip") = {1};
Physical Surface("top_grip") = {3};
