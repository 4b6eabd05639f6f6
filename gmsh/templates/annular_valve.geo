// Template body of the annular valve designs (`mrbench valve --design`, family "annular"):
// gmsh/annular_valve.geo's geometry from its parameters on. mrbench writes the parameters
// (metres) above this body; at the defaults of src/valve/design/annular.rs they are
// annular_valve.geo's, and the mesh is gmsh/annular_valve.msh node for node.
// piston outline (with the groove), from the axis
Point(1) = {0, -zp, 0, lc};   Point(2) = {rp, -zp, 0, lg};  Point(3) = {rp, -zg, 0, lg};
Point(4) = {rg, -zg, 0, lc};  Point(5) = {rg, zg, 0, lc};   Point(6) = {rp, zg, 0, lg};
Point(7) = {rp, zp, 0, lg};   Point(8) = {0, zp, 0, lc};
Line(1) = {1, 2};  Line(2) = {2, 3};  Line(3) = {3, 4};  Line(4) = {4, 5};  Line(5) = {5, 6};
Line(6) = {6, 7};  Line(7) = {7, 8};  Line(8) = {8, 1};
Line(9) = {3, 6};   // the coil's outer face, flush with the piston
// gap outer face and housing
Point(11) = {rh, -zp, 0, lg};  Point(12) = {rh, zp, 0, lg};
Point(13) = {rh, -zh, 0, lc};  Point(14) = {rw, -zh, 0, lc};  Point(15) = {rw, zh, 0, lc};  Point(16) = {rh, zh, 0, lc};
Point(17) = {0, -zh, 0, lc};   Point(18) = {0, zh, 0, lc};
Line(10) = {2, 11};  Line(11) = {11, 12};  Line(12) = {12, 7};
Line(13) = {13, 14};  Line(14) = {14, 15};  Line(15) = {15, 16};  Line(16) = {16, 12};  Line(17) = {11, 13};
Line(18) = {17, 13};  Line(19) = {16, 18};  Line(20) = {18, 8};  Line(21) = {1, 17};
// outer sphere
Point(20) = {0, 0, 0, lb};  Point(21) = {0, -Rb, 0, lb};  Point(22) = {Rb, 0, 0, lb};  Point(23) = {0, Rb, 0, lb};
Circle(22) = {21, 20, 22};  Circle(23) = {22, 20, 23};
Line(24) = {23, 18};  Line(25) = {17, 21};
Curve Loop(1) = {1, 2, 3, 4, 5, 6, 7, 8};        // piston (its outline runs round the groove)
Curve Loop(2) = {-3, 9, -5, -4};                 // coil: 3 → 4 → 5 → 6 → 3
Curve Loop(3) = {10, 11, 12, -6, -9, -2};        // mr_gap
Curve Loop(4) = {-1, 21, 18, -17, -10};          // lower chamber
Curve Loop(5) = {-7, -12, -16, 19, 20};          // upper chamber
Curve Loop(6) = {13, 14, 15, 16, -11, 17};       // housing
Curve Loop(7) = {22, 23, 24, -19, -15, -14, -13, -18, 25};   // air
Plane Surface(1) = {1};
Plane Surface(2) = {2};
Plane Surface(3) = {3};
Plane Surface(4) = {4};
Plane Surface(5) = {5};
Plane Surface(6) = {6};
Plane Surface(7) = {7};
Physical Surface("piston") = {1};
Physical Surface("coil") = {2};
Physical Surface("mr_gap") = {3};
Physical Surface("mr_chambers") = {4, 5};
Physical Surface("housing") = {6};
Physical Surface("air") = {7};
Physical Curve("outer") = {22, 23};
Physical Curve("axis") = {8, 20, 21, 24, 25};
