//! The duct solver against Rheolef on the same P1 meshes (`reference/rheolef/*`,
//! [`crate::reference::rheolef_recipes`]): Q* and u* at every vertex, from the committed
//! records, and with `--live` from Rheolef built and run now where it is installed.

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, Viscous};
use crate::flow::rheolef;
use crate::mesh::Mesh;
use crate::reference::rheolef_recipes::{ALG2_TOLERANCE, SAME_MESH, SameMesh, read_vertices};
use crate::reference::{LoadedRecord, Tolerance};

pub fn cases() -> Vec<Case> {
    vec![Case {
        name: "flow/rheolef_same_mesh",
        family: Family::Flow,
        description: "The duct solver against Rheolef's Mosolov augmented Lagrangian on the same P1 meshes: the square (gmsh/duct_square.msh) at Bi = 0 and 0.2, the 3 × 1 section at Bi = 0.2; Q* and u* at every vertex (--live: Rheolef rebuilt and run now).",
        run: same_mesh,
    }]
}

/// mrbench's side of a case: Q* and u* per mesh node, on the mesh in metres with μ = 1 Pa·s,
/// G = 1e6 Pa/m and τ0 = Bi·G·H, read back in Q* = Qμ/(G H⁴) and u* = uμ/(G H²).
pub struct Ours {
    pub flow_rate_star: f64,
    /// (x/H, y/H, u*) per mesh node.
    pub nodes: Vec<[f64; 3]>,
    /// ∫φ_i dΩ / H² per node: the lumped L2 weights of ALG2's stopping rule.
    pub weights: Vec<f64>,
    /// ‖u*_N‖ in those weights: the Newtonian scale the rule is relative to.
    pub newtonian_norm: f64,
    pub iterations: usize,
}

/// Solves `case` with mrbench: the Newtonian system directly at Bi = 0, ALG2 to
/// [`ALG2_TOLERANCE`] otherwise.
pub fn ours(mesh: &Mesh, h: f64, bingham: f64) -> Result<Ours> {
    let (mu, g) = (1.0, 1e6);
    let tau = bingham * g * h;
    let err = |e| Error::solver("flow/rheolef_same_mesh", e);
    let d = Duct::new(mesh, Order::P1, Viscous::Bingham { viscosity: mu }, move |_, _| tau).map_err(err)?;
    let un = d.newtonian(g, mu).map_err(err)?;
    let (u, iterations) = if bingham == 0.0 {
        (un.clone(), 0)
    } else {
        let s = d.solve_alg2(g, &Alg2Params { tolerance: ALG2_TOLERANCE, ..Default::default() }, None).map_err(err)?;
        (s.u.clone(), s.info.iterations)
    };
    let scale = mu / (g * h * h);
    let at = |v: &[f64], k: u32| if k == u32::MAX { f64::NAN } else { v[k as usize] * scale };
    let nodes = mesh.nodes.iter().zip(&d.space.node_dof).map(|(p, &k)| [p[0] / h, p[1] / h, at(&u, k)]).collect();
    // P1: ∫φ_i dΩ is a third of the area of every triangle at node i
    let mut weights = vec![0.0; mesh.nodes.len()];
    let tri = mesh.triangles().map_err(Error::Usage)?;
    for e in 0..tri.len() {
        let a = d.space.area(e) / (3.0 * h * h);
        tri.element(e).iter().for_each(|&i| weights[i as usize] += a);
    }
    let newtonian_norm = d.space.node_dof.iter().zip(&weights).map(|(&k, w)| w * at(&un, k).powi(2)).sum::<f64>().sqrt();
    Ok(Ours { flow_rate_star: d.flow_rate_of(&u) * scale / (h * h), nodes, weights, newtonian_norm, iterations })
}

/// Largest |x − x_R| over the vertices (the mesh's sameness), ‖u* − u*_R‖ over ‖u*_N‖ in the
/// lumped L2 norm of ALG2's rule, and the largest |u* − u*_R| over max |u*_N|; an error when the
/// counts differ.
fn nodal(ours: &Ours, theirs: &[[f64; 3]], what: &str) -> Result<(f64, f64, f64)> {
    if theirs.len() != ours.nodes.len() {
        return Err(Error::input(what, format!("{} vertices, mrbench's mesh has {}", theirs.len(), ours.nodes.len())));
    }
    let (mut dx, mut l2, mut du) = (0.0f64, 0.0f64, 0.0f64);
    for ((a, b), w) in ours.nodes.iter().zip(theirs).zip(&ours.weights) {
        dx = dx.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
        l2 += w * (a[2] - b[2]).powi(2);
        du = du.max((a[2] - b[2]).abs());
    }
    Ok((dx, l2.sqrt() / ours.newtonian_norm, du))
}

/// Both numbers of one comparison: Q* and the nodal difference, under the record's tolerances.
fn compare(
    rows: &mut Rows,
    rec: &LoadedRecord,
    label: &str,
    ours: &Ours,
    q: f64,
    vertices: &[[f64; 3]],
    source: Source,
) -> Result<()> {
    let (_, tq) = rec.value("flow_rate_star")?;
    let (umax, _) = rec.value("max_newtonian_u_star")?;
    let (_, tu) = rec.value("u_difference_over_newtonian")?;
    let (tq, tu) = (tq.clone(), tu.clone());
    let (dx, l2, du) = nodal(ours, vertices, &rec.path.display().to_string())?;
    rows.notes.push(format!("{label}: max |u* − u*_Rheolef| over the vertices {:.2e} of max u*_N", du / umax));
    rows.compare(
        &format!("{label}: max |x/H − x_Rheolef| over vertices"),
        "1",
        dx,
        0.0,
        &Tolerance {
            abs: Some(1e-13),
            rel: None,
            why: "the same mesh: msh2geo writes 15 significant digits of coordinates ≤ 3".into(),
        },
        source.clone(),
    );
    rows.compare(&format!("{label}: Q*"), "1", ours.flow_rate_star, q, &tq, source.clone());
    rows.compare(&format!("{label}: ‖u* − u*_Rheolef‖ / ‖u*_N‖ (L2)"), "1", l2, 0.0, &tu, source);
    Ok(())
}

fn same_mesh(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let live = ctx.live && rheolef::installed();
    if ctx.live && !live {
        rows.notes.push(format!("live cross-check skipped: Rheolef is not installed (apt-get install -y {})", rheolef::PACKAGES));
    }
    for case in SAME_MESH {
        one(ctx, rows, &case, live)?;
    }
    Ok(())
}

fn one(ctx: &Ctx, rows: &mut Rows, case: &SameMesh, live: bool) -> Result<()> {
    let rec = fresh_record(&ctx.root, case.id)?;
    let (bi, _) = rec.value("bingham_number")?;
    let (mesh, h) = case.mesh.load(&ctx.root)?;
    let ours = ours(&mesh, h, bi)?;
    let label = format!("{} (Bi = {bi})", case.id.trim_start_matches("rheolef/"));
    let dir = ctx.root.join("reference").join(case.id);
    let vertices = read_vertices(&dir.join("u.txt"))?;
    let (q, _) = rec.value("flow_rate_star")?;
    compare(rows, &rec, &label, &ours, q, &vertices, Source::Record(case.id.into()))?;
    let (iters, _) = rec.value("iterations")?;
    rows.notes.push(format!(
        "{label}: mrbench Q* {:.9e} ({} ALG2 iterations), Rheolef {q:.9e} ({iters} iterations)",
        ours.flow_rate_star, ours.iterations
    ));
    if live {
        let recipe = crate::reference::recipes()
            .into_iter()
            .find(|r| r.id == case.id)
            .ok_or_else(|| Error::Usage(format!("no recipe {}", case.id)))?;
        let tmp = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
        let made = (recipe.run)(&ctx.root, tmp.path())?;
        let fresh = made.values.get("flow_rate_star").copied().ok_or_else(|| Error::Usage(format!("{}: no Q*", case.id)))?;
        let u = made.outputs.iter().find(|(_, d)| d.ends_with("u.txt")).map(|(p, _)| p.clone());
        let u = u.ok_or_else(|| Error::Usage(format!("{}: the recipe made no u.txt", case.id)))?;
        compare(
            rows,
            &rec,
            &format!("{label}, Rheolef live"),
            &ours,
            fresh,
            &read_vertices(&u)?,
            Source::Live("rheolef".into()),
        )?;
    }
    Ok(())
}
