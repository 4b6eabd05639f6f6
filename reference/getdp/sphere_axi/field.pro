// Written by mrbench field export-getdp from ./reference/scenes/sphere_axi.toml (do not edit: regenerate).
Group {
  Domain = Region[{1, 2}];
  DomainS = Region[{}];
  Dirichlet = Region[{3}];
}
Function {
  mu0 = 1.25663706212e-6;
  nu[Region[{2}]] = 1/(mu0*1e0);
  nu[Region[{1}]] = 1/(mu0*1e2);
}
Constraint {
  { Name a; Case {
      { Region Region[3]; Value 5.00000000000000028e-2*X[]; }
      { Region Region[4]; Value 0; }
  } }
}
Jacobian { { Name Vol; Case { { Region All; Jacobian Vol; } } } }
Integration { { Name I1; Case { { Type Gauss; Case { { GeoElement Triangle; NumberOfPoints 3; } } } } } }
FunctionSpace {
  { Name H1_a; Type Form0;
    BasisFunction { { Name sn; NameOfCoef an; Function BF_Node; Support Domain; Entity NodesOf[All]; } }
    Constraint { { NameOfCoef an; EntityType NodesOf; NameOfConstraint a; } }
  }
}
Formulation {
  { Name MS; Type FemEquation;
    Quantity { { Name a; Type Local; NameOfSpace H1_a; } }
    Equation {
      Galerkin { [ nu[] * X[] * Dof{d a}, {d a} ]; In Domain; Jacobian Vol; Integration I1; }
      Galerkin { [ nu[] * Dof{a} * Vector[1, 0, 0], {d a} ]; In Domain; Jacobian Vol; Integration I1; }
      Galerkin { [ nu[] * Vector[1, 0, 0] * Dof{d a}, {a} ]; In Domain; Jacobian Vol; Integration I1; }
      Galerkin { [ nu[] / X[] * Dof{a}, {a} ]; In Domain; Jacobian Vol; Integration I1; }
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
      { Name az; Value { Local { [ {a} ]; In Domain; Jacobian Vol; } } }
      { Name b; Value { Local { [ Vector[ -CompY[{d a}], CompX[{d a}] + {a}/X[], 0 ] ]; In Domain; Jacobian Vol; } } }
    }
  }
}
PostOperation {
  { Name MS; NameOfPostProcessing MS;
    Operation {
      Print[ az, OnElementsOf Domain, Format NodeTable, File "a.txt" ];
      Print[ b, OnElementsOf Domain, Depth 0, Format Table, File "b.txt" ];
      Print[ b, OnPoint {1e-3, 0e0, 0}, Format Table, File "probe_centre.txt" ];
      Print[ b, OnLine {{0e0, -5e-2, 0}{0e0, 5e-2, 0}} {100}, Format Table, File "probe_axis.txt" ];
    }
  }
}
