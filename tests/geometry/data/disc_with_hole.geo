// Disc of radius 0.5 about the origin with an off-centre circular hole of radius 0.2
// about (0.1, 0.05) (built-in kernel, circle arcs).
R = 0.5; r = 0.2; cx = 0.1; cy = 0.05; lc = 0.1;
Point(1) = {0, 0, 0, lc};
Point(2) = {R, 0, 0, lc};
Point(3) = {0, R, 0, lc};
Point(4) = {-R, 0, 0, lc};
Point(5) = {0, -R, 0, lc};
Circle(1) = {2, 1, 3};
Circle(2) = {3, 1, 4};
Circle(3) = {4, 1, 5};
Circle(4) = {5, 1, 2};
Point(11) = {cx, cy, 0, lc};
Point(12) = {cx + r, cy, 0, lc};
Point(13) = {cx, cy + r, 0, lc};
Point(14) = {cx - r, cy, 0, lc};
Point(15) = {cx, cy - r, 0, lc};
Circle(11) = {12, 11, 13};
Circle(12) = {13, 11, 14};
Circle(13) = {14, 11, 15};
Circle(14) = {15, 11, 12};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {11, 12, 13, 14};
Plane Surface(1) = {1, 2};
Physical Curve("outer") = {1, 2, 3, 4};
Physical Curve("inner") = {11, 12, 13, 14};
Physical Surface("ring") = {1};
