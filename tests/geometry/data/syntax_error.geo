// A missing comma on line 3 and an unclosed brace on line 4.
Point(1) = {0, 0, 0, 0.1};
Point(2) = {1, 0, 0 0.1};
Line(1) = {1, 2;
