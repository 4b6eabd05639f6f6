// A permeable sphere in a uniform axial field, axisymmetric (x = r ≥ 0, y = z): the exact
// case field/sphere_axi_exact and the axisymmetric GetDP reference getdp/sphere_axi. A sphere
// of radius a inside a spherical air box of radius R, both centred on the origin; the box
// carries A_φ = B0 r/2 (the uniform field's potential; scene boundary uniform_field_t), so
// the exact solution of this finite problem is A_φ = (C ρ + D/ρ²) sin θ outside and E ρ sin θ
// inside (ρ, θ spherical), with B = 2E ẑ uniform inside (→ 3μr/(μr + 2) B0 as R → ∞).
// Units: metres. Regions: sphere, air; boundary: outer (the half circle ρ = R). The axis
// (r = 0) is the group "axis": the solver fixes A_φ = 0 on every node at r = 0 anyway; the
// GetDP export needs the group to say so.
// Made by (gmsh 4.8.4, from the project root):
//   gmsh -2 -format msh22 gmsh/sphere_axi.geo -o gmsh/sphere_axi.msh
//   gmsh -2 -format msh22 -clscale 2 gmsh/sphere_axi.geo -o gmsh/sphere_axi_coarse.msh
//   gmsh -2 -format msh22 -clscale 0.5 gmsh/sphere_axi.geo -o gmsh/sphere_axi_fine.msh
a = 10e-3;     // sphere radius
R = 50e-3;     // box radius
la = a / 8;    // mesh size on the sphere
lR = R / 10;   // mesh size on the box
Point(1) = {0, 0, 0, la};
Point(2) = {0, -a, 0, la};  Point(3) = {a, 0, 0, la};  Point(4) = {0, a, 0, la};
Point(5) = {0, -R, 0, lR};  Point(6) = {R, 0, 0, lR};  Point(7) = {0, R, 0, lR};
Circle(1) = {2, 1, 3};  Circle(2) = {3, 1, 4};
Circle(3) = {5, 1, 6};  Circle(4) = {6, 1, 7};
Line(5) = {4, 2};       // axis inside the sphere
Line(6) = {7, 4};  Line(7) = {2, 5};   // axis in the air
Curve Loop(1) = {1, 2, 5};
Curve Loop(2) = {3, 4, 6, -2, -1, 7};
Plane Surface(1) = {1};
Plane Surface(2) = {2};
Physical Surface("sphere") = {1};
Physical Surface("air") = {2};
Physical Curve("outer") = {3, 4};
Physical Curve("axis") = {5, 6, 7};
