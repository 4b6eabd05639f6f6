// Written by mrbench field export-getdp from ./reference/scenes/c_core.toml (do not edit: regenerate).
Group {
  Domain = Region[{1, 2, 3, 4, 5}];
  Domain_NL = Region[{}];
  DomainS = Region[{3, 4}];
  Dirichlet = Region[{}];
  Open = Region[{6}];
}
Function {
  mu0 = 1.25663706212e-6;
  nu[Region[{3, 4, 5}]] = 1/(mu0*1e0);
  dhdb_NL[Region[{3, 4, 5}]] = 0*TensorDiag[1,1,1];
  nu[Region[{1, 2}]] = 1/(mu0*1e4);
  dhdb_NL[Region[{1, 2}]] = 0*TensorDiag[1,1,1];
  js[Region[3]] = Vector[0, 0, 2.77777777777777845e6];
  js[Region[4]] = Vector[0, 0, -2.77777777777777705e6];
  lw[Region[3]] = 2.77777777777777845e6;
  lw[Region[4]] = -2.77777777777777705e6;
  robin[Region[6]] = 1.06103295336836837e7;
  depth = 2e-2;
}
Constraint {
  { Name a; Case {
  } }
}
Jacobian { { Name Vol; Case { { Region All; Jacobian Vol; } } }
  { Name Sur; Case { { Region All; Jacobian Sur; } } } }
Integration { { Name I1; Case { { Type Gauss; Case { { GeoElement Triangle; NumberOfPoints 1; } { GeoElement Line; NumberOfPoints 3; } } } } } }
FunctionSpace {
  { Name Hcurl_a; Type Form1P;
    BasisFunction { { Name se; NameOfCoef ae; Function BF_PerpendicularEdge; Support Region[{Domain, Open}]; Entity NodesOf[All]; } }
    Constraint { { NameOfCoef ae; EntityType NodesOf; NameOfConstraint a; } }
  }
}
Formulation {
  { Name MS; Type FemEquation;
    Quantity { { Name a; Type Local; NameOfSpace Hcurl_a; } }
    Equation {
      Galerkin { [ nu[{d a}] * Dof{d a}, {d a} ]; In Domain; Jacobian Vol; Integration I1; }
      Galerkin { JacNL [ dhdb_NL[{d a}] * Dof{d a}, {d a} ]; In Domain_NL; Jacobian Vol; Integration I1; }
      Galerkin { [ -js[], {a} ]; In DomainS; Jacobian Vol; Integration I1; }
      Galerkin { [ robin[] * Dof{a}, {a} ]; In Open; Jacobian Sur; Integration I1; }
    }
  }
}
Resolution {
  { Name MS;
    System { { Name A; NameOfFormulation MS; } }
    Operation {
      Generate[A]; Solve[A];
      SaveSolution[A];
    }
  }
}
PostProcessing {
  { Name MS; NameOfFormulation MS;
    Quantity {
      { Name az; Value { Local { [ CompZ[{a}] ]; In Domain; Jacobian Vol; } } }
      { Name b; Value { Local { [ {d a} ]; In Domain; Jacobian Vol; } } }
      { Name linkage; Value { Integral { [ depth * lw[] * CompZ[{a}] ]; In DomainS; Jacobian Vol; Integration I1; } } }
      { Name energy; Value { Integral { [ depth * 0.5 * nu[{d a}] * SquNorm[{d a}] ]; In Domain; Jacobian Vol; Integration I1; } } }
      { Name energy_open; Value { Integral { [ depth * 0.5 * robin[] * SquNorm[{a}] ]; In Open; Jacobian Sur; Integration I1; } } }
    }
  }
}
PostOperation {
  { Name MS; NameOfPostProcessing MS;
    Operation {
      Print[ az, OnElementsOf Domain, Format NodeTable, File "a.txt" ];
      Print[ b, OnElementsOf Domain, Depth 0, Format Table, File "b.txt" ];
      Print[ linkage[DomainS], OnGlobal, Format Table, File "linkage.txt" ];
      Print[ energy[Domain], OnGlobal, Format Table, File "energy.txt" ];
      Print[ energy_open[Open], OnGlobal, Format Table, File "energy_open.txt" ];
      Print[ b, OnPoint {2e-2, 5e-4, 0}, Format Table, File "probe_gap_centre.txt" ];
      Print[ b, OnLine {{2e-2, 0e0, 0}{2e-2, 1e-3, 0}} {10}, Format Table, File "probe_across_gap.txt" ];
    }
  }
}
