// Rectangle [0, 1] x [0, 0.5] with a kinked edge crack (0, 0.24) -> (0.3, 0.24) ->
// (0.5, 0.3) made of two lines, not part of the surface: physical curve "notch".
lc = 0.1;
Point(1) = {0, 0, 0, lc};
Point(2) = {1, 0, 0, lc};
Point(3) = {1, 0.5, 0, lc};
Point(4) = {0, 0.5, 0, lc};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Point(11) = {0, 0.24, 0, lc};
Point(12) = {0.3, 0.24, 0, lc};
Point(13) = {0.5, 0.3, 0, lc};
Line(11) = {12, 13};
Line(12) = {11, 12};
Physical Curve("notch") = {11, 12};
Physical Surface("plate") = {1};
