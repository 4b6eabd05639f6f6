// A C-core with one narrow air gap g: the magnetic-circuit exact case of the field solver
// (check case field/c_core_exact). Planar; every dimension stated here (metres).
// Core: 50 × (50 + g) mm outside, legs and yokes t = 10 mm thick (the window is 30 × (30 + g)
// mm), the gap in the right leg between pole faces y = 0 and y = g, 10 mm wide (x 15…25 mm).
// The core is two regions of one material: core_lower (bottom yoke, right leg below the
// gap, left leg up to y = g) and core_upper (the rest); they meet on the line y = g across
// the left leg, so that core_upper moved up by δ is the same core with the gap g + δ: the
// force on core_upper is the force that pulls the pole faces together.
// Coil: sides coil_in (window side) and coil_out, 4 × 9 mm each, 1 mm from the left leg,
// y −12…−3 mm (3 mm below the cut, so that the layer of elements around core_upper is
// current-free). Mean iron path 160 mm + g (through the leg centres).
// Air out to a circle of radius 75 mm about the origin (boundary "outer", open boundary).
// Mesh sizes: g/3 at the pole corners, 1.5 mm on the core and coil, 8 mm on the circle.
// Made by (gmsh 4.8.4, from the project root; g in metres):
//   gmsh -2 -format msh22 gmsh/c_core.geo -o gmsh/c_core.msh                      (g = 1 mm)
//   gmsh -2 -format msh22 -clscale 2 gmsh/c_core.geo -o gmsh/c_core_coarse.msh
//   gmsh -2 -format msh22 -clscale 0.5 gmsh/c_core.geo -o gmsh/c_core_fine.msh
//   gmsh -2 -format msh22 -setnumber g 0.5e-3 gmsh/c_core.geo -o gmsh/c_core_g05.msh
//   gmsh -2 -format msh22 -setnumber g 2e-3 gmsh/c_core.geo -o gmsh/c_core_g2.msh
//   gmsh -2 -format msh22 -setnumber g 0.9e-3 gmsh/c_core.geo -o gmsh/c_core_g09.msh
//   gmsh -2 -format msh22 -setnumber g 1.1e-3 gmsh/c_core.geo -o gmsh/c_core_g11.msh
DefineConstant[ g = 1e-3 ];
mm = 1e-3;
lg = g / 3;       // at the pole corners
lc = 1.5 * mm;    // core and coil
lb = 8 * mm;      // outer circle
Rb = 75 * mm;
// core_lower
Point(1) = {-25 * mm, -25 * mm, 0, lc};
Point(2) = {25 * mm, -25 * mm, 0, lc};
Point(3) = {25 * mm, 0, 0, lg};
Point(4) = {15 * mm, 0, 0, lg};
Point(5) = {15 * mm, -15 * mm, 0, lc};
Point(6) = {-15 * mm, -15 * mm, 0, lc};
Point(7) = {-15 * mm, g, 0, lc};
Point(8) = {-25 * mm, g, 0, lc};
// core_upper
Point(9) = {-15 * mm, 15 * mm + g, 0, lc};
Point(10) = {15 * mm, 15 * mm + g, 0, lc};
Point(11) = {15 * mm, g, 0, lg};
Point(12) = {25 * mm, g, 0, lg};
Point(13) = {25 * mm, 25 * mm + g, 0, lc};
Point(14) = {-25 * mm, 25 * mm + g, 0, lc};
Line(1) = {1, 2};  Line(2) = {2, 3};  Line(3) = {3, 4};  Line(4) = {4, 5};
Line(5) = {5, 6};  Line(6) = {6, 7};  Line(7) = {7, 8};  Line(8) = {8, 1};
Line(9) = {7, 9};  Line(10) = {9, 10};  Line(11) = {10, 11};  Line(12) = {11, 12};
Line(13) = {12, 13};  Line(14) = {13, 14};  Line(15) = {14, 8};
Curve Loop(1) = {1, 2, 3, 4, 5, 6, 7, 8};
Curve Loop(2) = {-7, 9, 10, 11, 12, 13, 14, 15};
Plane Surface(1) = {1};
Plane Surface(2) = {2};
// coil sides
Point(21) = {-14 * mm, -12 * mm, 0, lc};  Point(22) = {-10 * mm, -12 * mm, 0, lc};
Point(23) = {-10 * mm, -3 * mm, 0, lc};   Point(24) = {-14 * mm, -3 * mm, 0, lc};
Point(25) = {-30 * mm, -12 * mm, 0, lc};  Point(26) = {-26 * mm, -12 * mm, 0, lc};
Point(27) = {-26 * mm, -3 * mm, 0, lc};   Point(28) = {-30 * mm, -3 * mm, 0, lc};
Line(21) = {21, 22};  Line(22) = {22, 23};  Line(23) = {23, 24};  Line(24) = {24, 21};
Line(25) = {25, 26};  Line(26) = {26, 27};  Line(27) = {27, 28};  Line(28) = {28, 25};
Curve Loop(3) = {21, 22, 23, 24};
Curve Loop(4) = {25, 26, 27, 28};
Plane Surface(3) = {3};
Plane Surface(4) = {4};
// air
Point(30) = {0, 0, 0, lb};
Point(31) = {Rb, 0, 0, lb};  Point(32) = {0, Rb, 0, lb};  Point(33) = {-Rb, 0, 0, lb};  Point(34) = {0, -Rb, 0, lb};
Circle(31) = {31, 30, 32};  Circle(32) = {32, 30, 33};  Circle(33) = {33, 30, 34};  Circle(34) = {34, 30, 31};
Curve Loop(5) = {31, 32, 33, 34};
Curve Loop(6) = {1, 2, 3, 4, 5, 6, 9, 10, 11, 12, 13, 14, 15, 8};
Plane Surface(5) = {5, 6, 3, 4};
Physical Surface("core_lower") = {1};
Physical Surface("core_upper") = {2};
Physical Surface("coil_in") = {3};
Physical Surface("coil_out") = {4};
Physical Surface("air") = {5};
Physical Curve("outer") = {31, 32, 33, 34};
