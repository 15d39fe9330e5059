// Example 3 (paper §4.3, Figure 23): specimen 100 mm x 200 mm (x by y), area 0.02 m^2 =
// 20,000 points x (1 mm)^2, with a central flaw of length 2c = 20 mm inclined at 45
// degrees (physical curve "flaw"). Built-in kernel.
// Physical surfaces: "specimen", "bottom_grip" and "top_grip" (strips of height `grip`).
W = 0.1; H = 0.2; c = 0.01; grip = 0.003; lc = 0.01;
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
s = c / Sqrt(2);
Point(11) = {W / 2 - s, H / 2 - s, 0, lc};
Point(12) = {W / 2 + s, H / 2 + s, 0, lc};
Line(11) = {11, 12};
Physical Curve("flaw") = {11};
Physical Surface("specimen") = {1, 2, 3};
Physical Surface("bottom_grip") = {1};
Physical Surface("top_grip") = {3};
