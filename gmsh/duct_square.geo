// Square duct cross-section, 1 mm side, unstructured triangles of size 1/32 mm: the mesh of
// the Mosolov–Miasnikov arrest check (τ0/(G a) = 1/(2 + √π) for a square).
// Made by `mrbench reference regen gmsh/duct_square`, which runs (gmsh 4.8.4, from the project root):
//   gmsh -2 -format msh22 gmsh/duct_square.geo -o gmsh/duct_square.msh
//   gmsh -2 -format msh22 -clscale 2 gmsh/duct_square.geo -o gmsh/duct_square_coarse.msh
//   gmsh -2 -format msh22 -clscale 0.5 gmsh/duct_square.geo -o gmsh/duct_square_fine.msh
//   (and the _bin, _41, _41_bin, _p2 variants, as for every reference mesh)
// Units: metres.
SetFactory("OpenCASCADE");
a = 1e-3;
Rectangle(1) = {0, 0, 0, a, a};
Physical Surface("fluid") = {1};
Physical Curve("wall") = {1, 2, 3, 4};
Mesh.MeshSizeMax = a / 32;
