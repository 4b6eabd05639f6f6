// A spherical shell a1 < ρ < a2 carrying J_φ = J0 sin θ inside a small spherical air box of
// radius R, axisymmetric (x = r ≥ 0, y = z): the axisymmetric open-boundary check. Its field
// is exactly uniform inside (B_z = (2/3) μ0 J0 (a2 − a1)) and exactly a dipole outside
// (A_φ = μ0 J0 (a2⁴ − a1⁴) sin θ / (12 ρ²)), so the n = 1 asymptotic condition is exact on
// any sphere outside the shell, while A = 0 there reflects the dipole as a uniform field.
// Units: metres. Regions: core (ρ < a1), shell, air; boundaries: outer (ρ = R), axis.
// Made by (gmsh 4.8.4, from the project root):
//   gmsh -2 -format msh22 gmsh/shell_axi.geo -o gmsh/shell_axi.msh
a1 = 4e-3;
a2 = 6e-3;
R = 8e-3;
h = 0.25e-3;   // mesh size everywhere
Point(1) = {0, 0, 0, h};
Point(2) = {0, -a1, 0, h};  Point(3) = {a1, 0, 0, h};  Point(4) = {0, a1, 0, h};
Point(5) = {0, -a2, 0, h};  Point(6) = {a2, 0, 0, h};  Point(7) = {0, a2, 0, h};
Point(8) = {0, -R, 0, h};   Point(9) = {R, 0, 0, h};   Point(10) = {0, R, 0, h};
Circle(1) = {2, 1, 3};  Circle(2) = {3, 1, 4};
Circle(3) = {5, 1, 6};  Circle(4) = {6, 1, 7};
Circle(5) = {8, 1, 9};  Circle(6) = {9, 1, 10};
Line(7) = {4, 2};  Line(8) = {7, 4};  Line(9) = {2, 5};  Line(10) = {10, 7};  Line(11) = {5, 8};
Curve Loop(1) = {1, 2, 7};
Curve Loop(2) = {3, 4, 8, -2, -1, 9};
Curve Loop(3) = {5, 6, 10, -4, -3, 11};
Plane Surface(1) = {1};
Plane Surface(2) = {2};
Plane Surface(3) = {3};
Physical Surface("core") = {1};
Physical Surface("shell") = {2};
Physical Surface("air") = {3};
Physical Curve("outer") = {5, 6};
Physical Curve("axis") = {7, 8, 9, 10, 11};
