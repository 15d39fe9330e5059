// Two lines that do not close a loop and no surface: not a domain.
Point(1) = {0, 0, 0, 0.1};
Point(2) = {1, 0, 0, 0.1};
Point(3) = {1, 1, 0, 0.1};
Line(1) = {1, 2};
Line(2) = {2, 3};
