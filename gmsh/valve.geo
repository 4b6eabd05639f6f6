// Planar cross-section of the paper's MR valve magnetic circuit:
// a C-shaped silicon-iron core whose gap limb narrows to 1 mm wide pole tips facing each
// other across the 3 mm channel (field along y), the MR channel between them with an
// aluminium plate on each side, a 140-turn coil on the back limb (coil_plus inside the
// window, coil_minus outside; symmetric about the gap mid-plane y = 0) and an air box.
// The paper gives only the channel, the core cross-section (10 mm in plane, 20 mm deep)
// and the 1 mm pole width; every other dimension below is our choice, stated here.
// Made by `mrbench reference regen gmsh/valve`, which runs (gmsh 4.8.4, from the project root):
//   gmsh -2 -format msh22 gmsh/valve.geo -o gmsh/valve.msh
//   gmsh -2 -format msh22 -clscale 2 gmsh/valve.geo -o gmsh/valve_coarse.msh
//   gmsh -2 -format msh22 -clscale 0.5 gmsh/valve.geo -o gmsh/valve_fine.msh
//   gmsh -2 -format msh22 -bin gmsh/valve.geo -o gmsh/valve_bin.msh
//   gmsh -2 -format msh41 gmsh/valve.geo -o gmsh/valve_41.msh
//   gmsh -2 -format msh41 -bin gmsh/valve.geo -o gmsh/valve_41_bin.msh
//   gmsh -2 -format msh22 -order 2 gmsh/valve.geo -o gmsh/valve_p2.msh
// Units: metres.
SetFactory("OpenCASCADE");

g   = 3e-3;    // pole-to-pole gap = channel extent along the field (y)
wc  = 1e-3;    // channel width along x = pole tip width (paper: 20 mm x 1 mm pole face)
tp  = 4e-3;    // pole tip length (y), from the gap face to the limb
t   = 10e-3;   // core limb and yoke thickness in plane (paper: 10 mm)
Lc  = 50e-3;   // core outer width (x)
Hc  = 50e-3;   // core outer height (y)
ap  = 2e-3;    // aluminium plate width beside the channel (x)
cw  = 5e-3;    // coil cross-section width (x)
ch  = 20e-3;   // coil cross-section height (y)
cg  = 1e-3;    // clearance between coil and back limb
bx0 = -50e-3;  bx1 = 95e-3;   // air box x extent
by  = 75e-3;                  // air box half height
hf  = 0.1e-3;  // mesh size in the channel and at the pole faces
hc  = 1.5e-3;  // mesh size in the core and coils
hb  = 8e-3;    // mesh size at the air box

x0 = -t/2;     // core outer left edge (gap limb centred on x = 0)
Rectangle(1) = {x0, -Hc/2, 0, Lc, Hc};                       // core frame, outer
Rectangle(2) = {x0 + t, -Hc/2 + t, 0, Lc - 2*t, Hc - 2*t};   // window
Rectangle(3) = {x0, -(g/2 + tp), 0, t, g + 2*tp};            // slot cut around the gap
Rectangle(4) = {-wc/2, g/2, 0, wc, tp};                      // upper pole tip
Rectangle(5) = {-wc/2, -g/2 - tp, 0, wc, tp};                // lower pole tip
core() = BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3}; Delete; };
core() += {4, 5};   // the pole tips touch the limb along an edge: kept as own surfaces

Rectangle(10) = {-wc/2, -g/2, 0, wc, g};                     // MR channel
Rectangle(11) = {-wc/2 - ap, -g/2, 0, ap, g};                // aluminium, left
Rectangle(12) = {wc/2, -g/2, 0, ap, g};                      // aluminium, right
xb = x0 + Lc - t;                                            // back limb inner face
Rectangle(13) = {xb - cg - cw, -ch/2, 0, cw, ch};            // coil, +z current side
Rectangle(14) = {xb + t + cg, -ch/2, 0, cw, ch};             // coil, -z current side
Rectangle(20) = {bx0, -by, 0, bx1 - bx0, 2*by};              // air box

all() = BooleanFragments{ Surface{20}; Delete; }{ Surface{core(), 10, 11, 12, 13, 14}; Delete; };

// The tools do not overlap one another, so BooleanFragments keeps their tags (core(), 10–14);
// the air box becomes the outer air and the window air.
air() = all();
air() -= {core(), 10, 11, 12, 13, 14};
e = 1e-6;

Physical Surface("core") = {core()};
Physical Surface("mr") = {10};
Physical Surface("aluminium") = {11, 12};
Physical Surface("coil_plus") = {13};
Physical Surface("coil_minus") = {14};
Physical Surface("air") = {air()};
sb() = Curve In BoundingBox{bx0 - e, -by - e, -e, bx1 + e, -by + e, e};   // bottom
st() = Curve In BoundingBox{bx0 - e, by - e, -e, bx1 + e, by + e, e};     // top
sl() = Curve In BoundingBox{bx0 - e, -by - e, -e, bx0 + e, by + e, e};    // left
sr() = Curve In BoundingBox{bx1 - e, -by - e, -e, bx1 + e, by + e, e};    // right
Physical Curve("outer") = {sb(), st(), sl(), sr()};

Mesh.MeshSizeMax = hb;
MeshSize{ PointsOf{ Surface{:}; } } = hb;
MeshSize{ PointsOf{ Surface{core(), 13, 14}; } } = hc;
MeshSize{ PointsOf{ Surface{10, 11, 12}; } } = hf;
