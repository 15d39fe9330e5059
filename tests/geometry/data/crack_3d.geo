// Box [0, 1] x [0, 1] x [0, 0.5] (OpenCASCADE) with a planar edge crack: the rectangle
// x in [0, 0.5], y in [0, 1] at z = 0.24, a separate surface: physical surface "notch".
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 1, 1, 0.5};
Rectangle(100) = {0, 0, 0.24, 0.5, 1};
Physical Volume("block") = {1};
Physical Surface("notch") = {100};
