// Written by mrbench field export-getdp from ./reference/scenes/valve_nonlinear.toml (do not edit: regenerate).
Group {
  Domain = Region[{1, 2, 3, 4, 5, 6}];
  Domain_NL = Region[{1}];
  DomainS = Region[{4, 5}];
  Dirichlet = Region[{7}];
}
Function {
  mu0 = 1.25663706212e-6;
  nu[Region[{4, 5, 6}]] = 1/(mu0*1e0);
  dhdb_NL[Region[{4, 5, 6}]] = 0*TensorDiag[1,1,1];
  nu[Region[{3}]] = 1/(mu0*1e0);
  dhdb_NL[Region[{3}]] = 0*TensorDiag[1,1,1];
  nu_2_data() = {0.00000000000000000e0, 3.02414279999999962e2, 2.50000000000000049e-3, 3.02414279999999962e2, 1.00000000000000019e-2, 2.27182919999999996e2, 2.24999999999999992e-2, 1.85618220000000008e2, 4.00000000000000078e-2, 1.59357169999999996e2, 6.25000000000000000e-2, 1.41460175999999990e2, 8.99999999999999967e-2, 1.28668626666666682e2, 1.22499999999999984e-1, 1.19246291428571439e2, 1.60000000000000031e-1, 1.12184947499999993e2, 2.02500000000000013e-1, 1.06861793333333324e2, 2.50000000000000000e-1, 1.02874471999999997e2, 3.02500000000000047e-1, 9.99549472727272672e1, 3.59999999999999987e-1, 9.79216550000000012e1, 4.22500000000000042e-1, 9.66517599999999959e1, 4.89999999999999936e-1, 9.60646928571428589e1, 5.62500000000000000e-1, 9.61125413333333398e1, 6.40000000000000124e-1, 9.67751250000000027e1, 7.22499999999999920e-1, 9.80588482352941213e1, 8.10000000000000053e-1, 9.99995688888888878e1, 9.02499999999999969e-1, 1.02670897894736839e2, 1.00000000000000000e0, 1.06201406000000006e2, 1.10250000000000004e0, 1.10808060952380956e2, 1.21000000000000019e0, 1.16861208181818171e2, 1.32249999999999979e0, 1.25013418260869585e2, 1.43999999999999995e0, 1.36461807499999992e2, 1.56250000000000000e0, 1.53494526399999984e2, 1.69000000000000017e0, 1.80641159230769233e2, 1.82250000000000023e0, 2.27044273333333336e2, 1.95999999999999974e0, 3.10896572857142871e2, 2.10250000000000004e0, 4.65456529655172403e2, 2.25000000000000000e0, 7.38883712666666725e2, 2.40250000000000030e0, 1.16973255999999992e3, 2.56000000000000050e0, 1.75076088812499984e3, 2.72249999999999970e0, 2.45675946484848509e3, 2.88999999999999968e0, 3.28888640588235285e3, 3.06250000000000000e0, 4.25618195028571427e3, 3.24000000000000021e0, 5.39378648333333331e3, 3.42250000000000032e0, 6.74969276486486433e3, 3.60999999999999988e0, 8.44288612842105249e3, 3.80249999999999977e0, 1.08971387815384605e4, 4.00000000000000000e0, 1.56567479390000008e4, 4.20249999999999968e0, 2.61411935985365890e4, 4.41000000000000014e0, 4.21321355242857171e4, 4.62249999999999961e0, 5.78276328093023258e4, 4.84000000000000075e0, 7.27129860454545415e4, 5.06250000000000000e0, 8.78896018986666604e4, 5.28999999999999915e0, 1.01749891890000014e5, 5.50371599999999805e0, 1.15358221755417151e5, 5.83222500000000021e0, 1.34798692991727527e5, 6.40089999999999915e0, 1.64843057629661489e5, 7.61759999999999859e0, 2.17420695746046054e5, 9.64102499999999907e0, 2.81682253443849448e5, 1.19024999999999981e1, 3.33091499602092139e5, 1.62006249999999952e1, 3.99189101805546961e5, 2.11599999999999966e1, 4.48762303458138136e5, 3.30625000000000000e1, 5.18164785771765804e5, 4.76099999999999923e1, 5.64433107314184192e5, 8.46399999999999864e1, 6.22268509242207161e5, 1.90439999999999969e2, 6.80103911170230247e5, 5.29000000000000000e2, 7.26372232712648693e5, 2.11600000000000000e3, 7.61073473869462498e5};
  nu[Region[{1}]] = InterpolationLinear[SquNorm[$1]]{nu_2_data()};
  dhdb_NL[Region[{1}]] = 2*dInterpolationLinear[SquNorm[$1]]{nu_2_data()} * SquDyadicProduct[$1];
  nu[Region[{2}]] = 1/(mu0*5e0);
  dhdb_NL[Region[{2}]] = 0*TensorDiag[1,1,1];
  js[Region[4]] = Vector[0, 0, 6.99999999999999534e6];
  js[Region[5]] = Vector[0, 0, -7.00000000000002049e6];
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
      IterativeLoop[60, 1e-10, 1] { GenerateJac[A]; SolveJac[A]; }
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
    }
  }
}
PostOperation {
  { Name MS; NameOfPostProcessing MS;
    Operation {
      Print[ az, OnElementsOf Domain, Format NodeTable, File "a.txt" ];
      Print[ b, OnElementsOf Domain, Depth 0, Format Table, File "b.txt" ];
      Print[ linkage[DomainS], OnGlobal, Format Table, File "linkage.txt" ];
      Print[ b, OnPoint {0e0, 0e0, 0}, Format Table, File "probe_gap_centre.txt" ];
      Print[ b, OnLine {{0e0, -1.5e-3, 0}{0e0, 1.5e-3, 0}} {30}, Format Table, File "probe_pole_to_pole.txt" ];
    }
  }
}
