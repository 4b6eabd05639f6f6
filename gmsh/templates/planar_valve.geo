// Template body of the planar valve designs (`mrbench valve --design`, family "planar"):
// gmsh/valve.geo's geometry from its parameters on. mrbench writes the parameters (metres)
// above this body; at the defaults of src/valve/design/planar.rs they are valve.geo's, and
// the mesh is gmsh/valve.msh node for node (check valve/design_gmsh_live).
SetFactory("OpenCASCADE");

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
