//! Validation cases of the field solver against GetDP on the same mesh and scene.

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::error::{Error, Result};
use crate::field::FieldParams;
use crate::field::getdp::{read_element_table, read_node_table};
use crate::field::scene::Scene;
use crate::reference::Tolerance;

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "field/valve_linear_1A_getdp",
            family: Family::Field,
            description: "Linear valve scene at 1 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_linear_1A"),
        },
        Case {
            name: "field/valve_linear_2A_getdp",
            family: Family::Field,
            description: "Linear valve scene at 2 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_linear_2A"),
        },
        Case {
            name: "field/valve_linear_3A_getdp",
            family: Family::Field,
            description: "Linear valve scene at 3 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_linear_3A"),
        },
        Case {
            name: "field/valve_nonlinear_2A_getdp",
            family: Family::Field,
            description: "Nonlinear valve scene at 2 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_2A"),
        },
        Case {
            name: "field/valve_nonlinear_5A_getdp",
            family: Family::Field,
            description: "Nonlinear valve scene at 5 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_5A"),
        },
        Case {
            name: "field/valve_nonlinear_10A_getdp",
            family: Family::Field,
            description: "Nonlinear valve scene at 10 A (pole tips near saturation) against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_10A"),
        },
        Case {
            name: "field/valve_nonlinear_5A_coarse_getdp",
            family: Family::Field,
            description: "Nonlinear valve at 5 A on the coarse mesh against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_5A_coarse"),
        },
        Case {
            name: "field/valve_nonlinear_5A_fine_getdp",
            family: Family::Field,
            description: "Nonlinear valve at 5 A on the fine mesh against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_5A_fine"),
        },
    ]
}

fn against_getdp(ctx: &Ctx, rows: &mut Rows, id: &str) -> Result<()> {
    let rec = fresh_record(&ctx.root, id)?;
    let scene_rel = rec.record.inputs.first().map(|f| f.path.clone()).ok_or_else(|| Error::input(&rec.path, "no inputs"))?;
    let (current, _) = rec.value("current_A")?;
    let mesh_rel = rec.record.inputs.get(1).map(|f| f.path.clone()).ok_or_else(|| Error::input(&rec.path, "no mesh input"))?;
    let scene = Scene::read_with_mesh(&ctx.root.join(&scene_rel), Some(&ctx.root.join(&mesh_rel)))?;
    let p = scene.problem()?;
    let s = p
        .solve(current / scene.max_current(), &FieldParams::default(), None)
        .map_err(|e| Error::External(format!("{id}: {e}")))?;
    let dir = ctx.root.join("reference").join(id);
    let a_ref = read_node_table(&dir.join("a.txt"))?;
    if a_ref.len() != scene.mesh.nodes.len() {
        return Err(Error::input(dir.join("a.txt"), format!("{} nodes, the mesh has {}", a_ref.len(), scene.mesh.nodes.len())));
    }
    let amax = a_ref.iter().fold(0.0f64, |m, v| m.max(v.1.abs()));
    let mut da: f64 = 0.0;
    for &(k, v) in &a_ref {
        let dof = p.space.node_dof.get(k.wrapping_sub(1)).copied().unwrap_or(u32::MAX);
        if dof == u32::MAX {
            return Err(Error::input(dir.join("a.txt"), format!("node {k} is not a node of the triangles")));
        }
        da = da.max((s.a[dof as usize] - v).abs());
    }
    // elements are numbered 1..n over the blocks in order (lines before triangles)
    let tri = scene.mesh.triangles().map_err(Error::Usage)?;
    let offset: usize = scene.mesh.blocks.iter().take_while(|b| b.kind != tri.kind).map(|b| b.len()).sum();
    let b_ref = read_element_table(&dir.join("b.txt"))?;
    let ours = p.element_b(&s.a);
    let bmax = b_ref.iter().fold(0.0f64, |m, v| m.max(v.1[0].hypot(v.1[1])));
    let mut db: f64 = 0.0;
    for &(t, b) in &b_ref {
        let e = t
            .checked_sub(offset + 1)
            .filter(|&e| e < ours.len())
            .ok_or_else(|| Error::input(dir.join("b.txt"), format!("element {t} is not a triangle of the mesh")))?;
        db = db.max((ours[e][0] - b[0]).hypot(ours[e][1] - b[1]));
    }
    let why = "issue #3: P1 agrees with GetDP to 1e-8 of max |A| (max |B|); both solve the same discrete system \
               (same mesh, one-point rule, same ν(B²) table), so only the direct solvers' round-off and, when \
               nonlinear, the two Newton loops' 1e-10 stopping points separate them";
    let src = Source::Record(id.to_string());
    rows.compare(
        "max |A − A_GetDP| over nodes",
        "Wb/m",
        da,
        0.0,
        &Tolerance { abs: Some(1e-8 * amax), rel: None, why: why.into() },
        src.clone(),
    );
    rows.compare(
        "max |B − B_GetDP| over elements",
        "T",
        db,
        0.0,
        &Tolerance { abs: Some(1e-8 * bmax), rel: None, why: why.into() },
        src,
    );
    Ok(())
}
