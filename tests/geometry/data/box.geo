// Box [0, 1] x [0, 0.5] x [0, 0.25] (OpenCASCADE) with its bottom and top faces and the
// volume as physical groups.
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 1, 0.5, 0.25};
e = 1e-6;
bottom() = Surface In BoundingBox{-e, -e, -e, 1 + e, 0.5 + e, e};
top() = Surface In BoundingBox{-e, -e, 0.25 - e, 1 + e, 0.5 + e, 0.25 + e};
Physical Surface("bottom") = {bottom()};
Physical Surface("top") = {top()};
Physical Volume("block") = {1};
