// A permeable cylinder (disc of radius a) inside a circular boundary of radius R: the exact
// solution check of the field solver. With A = B0·y on the outer circle the exact field is
// A = (C r + D/r) sin θ outside and E r sin θ inside (uniform B = E x̂ in the disc); the same
// disc carrying a current I is the coaxial-conductor check (B_φ = μ0 I r / 2π a² inside).
// Made by `mrbench reference regen gmsh/cylinder`, which runs (gmsh 4.8.4, from the project root):
//   gmsh -2 -format msh22 gmsh/cylinder.geo -o gmsh/cylinder.msh
//   gmsh -2 -format msh22 -clscale 2 gmsh/cylinder.geo -o gmsh/cylinder_coarse.msh
//   gmsh -2 -format msh22 -clscale 0.5 gmsh/cylinder.geo -o gmsh/cylinder_fine.msh
//   (and the _bin, _41, _41_bin, _p2 variants, as for every reference mesh)
// Units: metres. Exact areas: disc π a², air π (R² − a²), outer 2π R (as straight segments:
// slightly less, converging with the mesh).
a = 5e-3;     // disc radius
R = 50e-3;    // outer boundary radius
la = a / 10;  // mesh size on the disc
lR = R / 10;  // mesh size on the outer circle
Point(1) = {0, 0, 0, la};
Point(2) = {a, 0, 0, la};  Point(3) = {0, a, 0, la};  Point(4) = {-a, 0, 0, la};  Point(5) = {0, -a, 0, la};
Point(6) = {R, 0, 0, lR};  Point(7) = {0, R, 0, lR};  Point(8) = {-R, 0, 0, lR};  Point(9) = {0, -R, 0, lR};
Circle(1) = {2, 1, 3};  Circle(2) = {3, 1, 4};  Circle(3) = {4, 1, 5};  Circle(4) = {5, 1, 2};
Circle(5) = {6, 1, 7};  Circle(6) = {7, 1, 8};  Circle(7) = {8, 1, 9};  Circle(8) = {9, 1, 6};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {5, 6, 7, 8};
Plane Surface(1) = {1};
Plane Surface(2) = {2, 1};
Point{1} In Surface{1};
Physical Surface("disc") = {1};
Physical Surface("air") = {2};
Physical Curve("outer") = {5, 6, 7, 8};
