// The box [0, 1]^3 without its top face and no volume: an open surface.
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 1, 1, 1};
e = 1e-6;
top() = Surface In BoundingBox{-e, -e, 1 - e, 1 + e, 1 + e, 1 + e};
Delete { Volume{1}; }
Delete { Surface{top()}; }
