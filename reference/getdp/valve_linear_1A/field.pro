// Written by mrbench field export-getdp from ./reference/scenes/valve_linear.toml (do not edit: regenerate).
Group {
  Domain = Region[{1, 2, 3, 4, 5, 6}];
  Domain_NL = Region[{}];
  DomainS = Region[{4, 5}];
  Dirichlet = Region[{7}];
}
Function {
  mu0 = 1.25663706212e-6;
  nu[Region[{4, 5, 6}]] = 1/(mu0*1e0);
  dhdb_NL[Region[{4, 5, 6}]] = 0*TensorDiag[1,1,1];
  nu[Region[{3}]] = 1/(mu0*1e0);
  dhdb_NL[Region[{3}]] = 0*TensorDiag[1,1,1];
  nu[Region[{1}]] = 1/(mu0*4e3);
  dhdb_NL[Region[{1}]] = 0*TensorDiag[1,1,1];
  nu[Region[{2}]] = 1/(mu0*5e0);
  dhdb_NL[Region[{2}]] = 0*TensorDiag[1,1,1];
  js[Region[4]] = Vector[0, 0, 1.39999999999999907e6];
  js[Region[5]] = Vector[0, 0, -1.40000000000000419e6];
  lw[Region[4]] = 1.39999999999999907e6;
  lw[Region[5]] = -1.40000000000000419e6;
  depth = 2e-2;
}
Constraint {
  { Name a; Case {
      { Region Region[7]; Value 0.00000000000000000e0; }
  } }
}
Jacobian { { Name Vol; Case { { Region All; Jacobian Vol; } } } }
Integration { { Name I1; Case { { Type Gauss; Case { { GeoElement Triangle; NumberOfPoints 1; } } } } } }
FunctionSpace {
  { Name Hcurl_a; Type Form1P;
    BasisFunction { { Name se; NameOfCoef ae; Function BF_PerpendicularEdge; Support Domain; Entity NodesOf[All]; } }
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
      Print[ b, OnPoint {0e0, 0e0, 0}, Format Table, File "probe_gap_centre.txt" ];
      Print[ b, OnLine {{0e0, -1.5e-3, 0}{0e0, 1.5e-3, 0}} {30}, Format Table, File "probe_pole_to_pole.txt" ];
    }
  }
}
