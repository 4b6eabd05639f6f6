// Two unit squares side by side: the small mesh of the reader tests.
// Made by `mrbench reference regen gmsh/square`, which runs (gmsh 4.8.4, from the project root):
//   gmsh -2 -format msh22 gmsh/square.geo -o gmsh/square.msh
//   gmsh -2 -format msh22 -clscale 2 gmsh/square.geo -o gmsh/square_coarse.msh
//   gmsh -2 -format msh22 -clscale 0.5 gmsh/square.geo -o gmsh/square_fine.msh
//   gmsh -2 -format msh22 -bin gmsh/square.geo -o gmsh/square_bin.msh
//   gmsh -2 -format msh41 gmsh/square.geo -o gmsh/square_41.msh
//   gmsh -2 -format msh41 -bin gmsh/square.geo -o gmsh/square_41_bin.msh
//   gmsh -2 -format msh22 -order 2 gmsh/square.geo -o gmsh/square_p2.msh
// Units: metres. Exact region measures: left = right = 1 m², outer = 6 m.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 1, 1};
Rectangle(2) = {1, 0, 0, 1, 1};
Coherence;
Physical Surface("left") = {1};
Physical Surface("right") = {2};
Physical Curve("outer") = {1, 2, 3, 5, 6, 7};
Physical Point("corner") = {1};
Mesh.MeshSizeMax = 0.25;
