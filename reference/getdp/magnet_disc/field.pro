// Written by mrbench field export-getdp from ./reference/scenes/magnet_disc.toml (do not edit: regenerate).
Group {
  Domain = Region[{1, 2}];
  Domain_NL = Region[{}];
  DomainS = Region[{}];
  Dirichlet = Region[{3}];
  Magnets = Region[{1}];
}
Function {
  mu0 = 1.25663706212e-6;
  nu[Region[{2}]] = 1/(mu0*1e0);
  dhdb_NL[Region[{2}]] = 0*TensorDiag[1,1,1];
  nu[Region[{1}]] = 1/(mu0*1.045e0);
  dhdb_NL[Region[{1}]] = 0*TensorDiag[1,1,1];
  hc[Region[{1}]] = Vector[7.64968899416832603e5, 4.41654999999999942e5, 0];
  depth = 1e-2;
}
Constraint {
  { Name a; Case {
      { Region Region[3]; Value 0.00000000000000000e0; }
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
      Galerkin { [ -hc[], {d a} ]; In Magnets; Jacobian Vol; Integration I1; }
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
    }
  }
}
PostOperation {
  { Name MS; NameOfPostProcessing MS;
    Operation {
      Print[ az, OnElementsOf Domain, Format NodeTable, File "a.txt" ];
      Print[ b, OnElementsOf Domain, Depth 0, Format Table, File "b.txt" ];
      Print[ b, OnPoint {0e0, 0e0, 0}, Format Table, File "probe_centre.txt" ];
    }
  }
}
