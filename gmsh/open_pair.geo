// Two opposite line currents in a small air disc: the open-boundary (asymptotic boundary
// condition) check of the field solver. Wires of radius a at (±d, 0) carry ±I spread
// uniformly; outside the wires the exact infinite-space field is that of two line currents,
// A = −(μ0 I / 2π) ln(ρ₊/ρ₋), and the flux linkage per metre is exactly
// λ/I = (μ0/π)(1/4 + ln(2d/a)). The air disc has radius R (set with -setnumber R …).
// Made by (gmsh 4.8.4, from the project root):
//   gmsh -2 -format msh22 -setnumber R 0.010 gmsh/open_pair.geo -o gmsh/open_pair_r10.msh
//   gmsh -2 -format msh22 -setnumber R 0.015 gmsh/open_pair.geo -o gmsh/open_pair_r15.msh
//   gmsh -2 -format msh22 -setnumber R 0.020 gmsh/open_pair.geo -o gmsh/open_pair_r20.msh
// Units: metres. Regions: wire_plus, wire_minus, air; boundary: outer (the circle R).
DefineConstant[ R = 0.010 ];
a = 2e-3;      // wire radius
d = 5e-3;      // wire centres at (±d, 0): 2d = 10 mm apart
la = a / 8;    // mesh size on the wires
lR = 0.5e-3;   // mesh size on the outer circle
Point(1) = {0, 0, 0, la};
Point(2) = {d, 0, 0, la};  Point(3) = {d + a, 0, 0, la};  Point(4) = {d, a, 0, la};
Point(5) = {d - a, 0, 0, la};  Point(6) = {d, -a, 0, la};
Point(7) = {-d, 0, 0, la};  Point(8) = {-d + a, 0, 0, la};  Point(9) = {-d, a, 0, la};
Point(10) = {-d - a, 0, 0, la};  Point(11) = {-d, -a, 0, la};
Point(12) = {R, 0, 0, lR};  Point(13) = {0, R, 0, lR};  Point(14) = {-R, 0, 0, lR};  Point(15) = {0, -R, 0, lR};
Circle(1) = {3, 2, 4};  Circle(2) = {4, 2, 5};  Circle(3) = {5, 2, 6};  Circle(4) = {6, 2, 3};
Circle(5) = {8, 7, 9};  Circle(6) = {9, 7, 10};  Circle(7) = {10, 7, 11};  Circle(8) = {11, 7, 8};
Circle(9) = {12, 1, 13};  Circle(10) = {13, 1, 14};  Circle(11) = {14, 1, 15};  Circle(12) = {15, 1, 12};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {5, 6, 7, 8};
Curve Loop(3) = {9, 10, 11, 12};
Plane Surface(1) = {1};
Plane Surface(2) = {2};
Plane Surface(3) = {3, 1, 2};
Point{2} In Surface{1};
Point{7} In Surface{2};
Physical Surface("wire_plus") = {1};
Physical Surface("wire_minus") = {2};
Physical Surface("air") = {3};
Physical Curve("outer") = {9, 10, 11, 12};
