// The paper's example 1 (§4.1, Figure 7): plate 0.25 m x 0.5 m (x by y) with a
// pre-crack from the left edge along y = 0.25 m to x = 0.05 m (a separate curve, not
// part of the surface: physical curve "precrack"). At d = 2.5 mm: 100 x 200 = 20 000
// points. Built-in kernel.
lc = 0.01;
Point(1) = {0, 0, 0, lc};
Point(2) = {0.25, 0, 0, lc};
Point(3) = {0.25, 0.5, 0, lc};
Point(4) = {0, 0.5, 0, lc};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Point(11) = {0, 0.25, 0, lc};
Point(12) = {0.05, 0.25, 0, lc};
Line(11) = {11, 12};
Physical Curve("bottom") = {1};
Physical Curve("top") = {3};
Physical Curve("precrack") = {11};
Physical Surface("plate") = {1};
