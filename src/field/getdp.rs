//! The GetDP problem (.pro) for a field scene, so that every GetDP reference is generated
//! from the scene file itself, and a model that outgrows one machine can go to GetDP with
//! PETSc/MPI. Planar formulation, first-order nodal A_z (`BF_PerpendicularEdge`), one Gauss
//! point per triangle (exact for P1, as in mrbench); nonlinear materials as the same
//! piecewise-linear ν(B²) table (`InterpolationLinear`) with the exact Jacobian
//! (`JacNL`, 2 dν/dB² B⊗B), Newton by `IterativeLoop`. Outputs: A at the nodes
//! (`Format NodeTable`, a.txt) and B per element at its centroid (`Format Table`, b.txt).

use super::material::Material;
use super::scene::{BoundaryKind, Scene};
use super::solver::Formulation;
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::units::MU0;
use std::fmt::Write;
use std::path::Path;

/// The .pro text for `scene` with every coil current times `scale`, Newton to `tolerance`.
pub fn pro(scene: &Scene, scale: f64, tolerance: f64) -> Result<String> {
    if !matches!(scene.formulation, Formulation::Planar { .. }) {
        return Err(Error::Usage(
            "export-getdp: only the planar formulation is exported so far (axisymmetric: issue #3 note)".into(),
        ));
    }
    if scene.order != Order::P1 {
        return Err(Error::Usage("export-getdp: only order = 1 is exported (the GetDP cross-check is first order)".into()));
    }
    let mut s = String::new();
    let w = &mut s;
    let tags = |f: &dyn Fn(usize) -> bool| -> String {
        scene.region_material.iter().filter(|(_, m)| f(**m)).map(|(t, _)| t.to_string()).collect::<Vec<_>>().join(", ")
    };
    let all = tags(&|_| true);
    let nl = tags(&|m| !scene.materials[m].material.is_linear());
    let coils: Vec<i32> = scene.region_current_density.iter().filter(|(_, j)| **j != 0.0).map(|(t, _)| *t).collect();
    let bnd: Vec<String> =
        scene.boundaries.iter().filter(|b| !matches!(b.kind, BoundaryKind::Open { .. })).map(|b| b.tag.to_string()).collect();
    writeln!(w, "// Written by mrbench field export-getdp from {} (do not edit: regenerate).", scene.path.display()).ok();
    writeln!(w, "Group {{").ok();
    writeln!(w, "  Domain = Region[{{{all}}}];").ok();
    writeln!(w, "  Domain_NL = Region[{{{nl}}}];").ok();
    writeln!(w, "  DomainS = Region[{{{}}}];", coils.iter().map(|t| t.to_string()).collect::<Vec<_>>().join(", ")).ok();
    writeln!(w, "  Dirichlet = Region[{{{}}}];", bnd.join(", ")).ok();
    writeln!(w, "}}\nFunction {{\n  mu0 = {MU0:e};").ok();
    for (k, m) in scene.materials.iter().enumerate() {
        let t = tags(&|i| i == k);
        if t.is_empty() {
            continue;
        }
        match &m.material {
            Material::Linear { mu_r } => {
                writeln!(w, "  nu[Region[{{{t}}}]] = 1/(mu0*{mu_r:e});").ok();
                writeln!(w, "  dhdb_NL[Region[{{{t}}}]] = 0*TensorDiag[1,1,1];").ok();
            }
            Material::Nonlinear(c) => {
                let list: Vec<String> = c.b2.iter().zip(&c.nu).map(|(x, v)| format!("{x:.17e}, {v:.17e}")).collect();
                writeln!(w, "  nu_{k}_data() = {{{}}};", list.join(", ")).ok();
                writeln!(w, "  nu[Region[{{{t}}}]] = InterpolationLinear[SquNorm[$1]]{{nu_{k}_data()}};").ok();
                writeln!(
                    w,
                    "  dhdb_NL[Region[{{{t}}}]] = 2*dInterpolationLinear[SquNorm[$1]]{{nu_{k}_data()}} * SquDyadicProduct[$1];"
                )
                .ok();
            }
        }
    }
    for t in &coils {
        writeln!(w, "  js[Region[{t}]] = Vector[0, 0, {:.17e}];", scale * scene.region_current_density[t]).ok();
    }
    let depth = match scene.formulation {
        Formulation::Planar { depth } => depth,
        Formulation::Axisymmetric => 1.0,
    };
    writeln!(w, "  depth = {depth:e};\n}}").ok();
    let dirichlet: String = scene
        .boundaries
        .iter()
        .filter_map(|b| {
            let t = b.tag;
            match b.kind {
                BoundaryKind::Value(a) => Some(format!("      {{ Region Region[{t}]; Value {a:.17e}; }}\n")),
                BoundaryKind::UniformField([bx, by]) => {
                    Some(format!("      {{ Region Region[{t}]; Value {bx:.17e}*Y[] - {by:.17e}*X[]; }}\n"))
                }
                BoundaryKind::Open { .. } => None,
            }
        })
        .collect();
    let nonlinear = !nl.is_empty();
    write!(
        w,
        r#"Constraint {{
  {{ Name a; Case {{
{dirichlet}  }} }}
}}
Jacobian {{ {{ Name Vol; Case {{ {{ Region All; Jacobian Vol; }} }} }} }}
Integration {{ {{ Name I1; Case {{ {{ Type Gauss; Case {{ {{ GeoElement Triangle; NumberOfPoints 1; }} }} }} }} }} }}
FunctionSpace {{
  {{ Name Hcurl_a; Type Form1P;
    BasisFunction {{ {{ Name se; NameOfCoef ae; Function BF_PerpendicularEdge; Support Domain; Entity NodesOf[All]; }} }}
    Constraint {{ {{ NameOfCoef ae; EntityType NodesOf; NameOfConstraint a; }} }}
  }}
}}
Formulation {{
  {{ Name MS; Type FemEquation;
    Quantity {{ {{ Name a; Type Local; NameOfSpace Hcurl_a; }} }}
    Equation {{
      Galerkin {{ [ nu[{{d a}}] * Dof{{d a}}, {{d a}} ]; In Domain; Jacobian Vol; Integration I1; }}
      Galerkin {{ JacNL [ dhdb_NL[{{d a}}] * Dof{{d a}}, {{d a}} ]; In Domain_NL; Jacobian Vol; Integration I1; }}
      Galerkin {{ [ -js[], {{a}} ]; In DomainS; Jacobian Vol; Integration I1; }}
    }}
  }}
}}
Resolution {{
  {{ Name MS;
    System {{ {{ Name A; NameOfFormulation MS; }} }}
    Operation {{
{ops}      SaveSolution[A];
    }}
  }}
}}
PostProcessing {{
  {{ Name MS; NameOfFormulation MS;
    Quantity {{
      {{ Name az; Value {{ Local {{ [ CompZ[{{a}}] ]; In Domain; Jacobian Vol; }} }} }}
      {{ Name b; Value {{ Local {{ [ {{d a}} ]; In Domain; Jacobian Vol; }} }} }}
    }}
  }}
}}
PostOperation {{
  {{ Name MS; NameOfPostProcessing MS;
    Operation {{
      Print[ az, OnElementsOf Domain, Format NodeTable, File "a.txt" ];
      Print[ b, OnElementsOf Domain, Depth 0, Format Table, File "b.txt" ];
    }}
  }}
}}
"#,
        ops = if nonlinear {
            format!("      IterativeLoop[60, {tolerance:e}, 1] {{ GenerateJac[A]; SolveJac[A]; }}\n")
        } else {
            "      Generate[A]; Solve[A];\n".to_string()
        }
    )
    .ok();
    Ok(s)
}

/// GetDP's `Format NodeTable`: a count, then `node value` lines (nodes numbered 1..n).
pub fn read_node_table(path: &Path) -> Result<Vec<(usize, f64)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines().enumerate();
    let n: usize = lines
        .next()
        .and_then(|(_, l)| l.trim().parse().ok())
        .ok_or_else(|| Error::input(path, "line 1: expected the node count"))?;
    let mut out = Vec::with_capacity(n);
    for (i, l) in lines.take(n) {
        let mut it = l.split_whitespace();
        match (it.next().and_then(|v| v.parse().ok()), it.next().and_then(|v| v.parse::<f64>().ok())) {
            (Some(k), Some(v)) if v.is_finite() => out.push((k, v)),
            _ => return Err(Error::input(path, format!("line {}: expected `node value`, found '{l}'", i + 1))),
        }
    }
    if out.len() != n {
        return Err(Error::input(path, format!("{n} nodes announced, {} found", out.len())));
    }
    Ok(out)
}

/// GetDP's `Format Table` at Depth 0: `type elemtag x y z 0 0 0 bx by bz` per element.
pub fn read_element_table(path: &Path) -> Result<Vec<(usize, [f64; 2])>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut out = Vec::new();
    for (i, l) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v: Vec<&str> = l.split_whitespace().collect();
        let num = |k: usize| v.get(k).and_then(|s| s.parse::<f64>().ok()).filter(|x| x.is_finite());
        match (v.get(1).and_then(|s| s.parse::<usize>().ok()), num(8), num(9)) {
            (Some(t), Some(bx), Some(by)) if v.len() == 11 => out.push((t, [bx, by])),
            _ => {
                return Err(Error::input(
                    path,
                    format!("line {}: expected `type elemtag x y z 0 0 0 bx by bz`, found '{l}'", i + 1),
                ));
            }
        }
    }
    Ok(out)
}

/// GetDP's b.txt keyed by triangle index (the order of `mesh.triangles()`). GetDP keeps the
/// element tags of the MSH 2.2 file it read, and [`crate::mesh::write_msh22`] numbers
/// elements 1..n over the blocks in order, so triangle e has tag (elements of the blocks
/// before the triangles) + e + 1. A tag that is no triangle is an error naming the file.
pub fn read_triangle_b(path: &Path, mesh: &crate::mesh::Mesh) -> Result<Vec<(usize, [f64; 2])>> {
    let tri = mesh.triangles().map_err(Error::Usage)?;
    let offset: usize = mesh.blocks.iter().take_while(|b| b.kind != tri.kind).map(|b| b.len()).sum();
    read_element_table(path)?
        .into_iter()
        .map(|(t, b)| match t.checked_sub(offset + 1).filter(|&e| e < tri.len()) {
            Some(e) => Ok((e, b)),
            None => Err(Error::input(path, format!("element {t} is not a triangle of the mesh"))),
        })
        .collect()
}
