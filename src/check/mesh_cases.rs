//! Validation cases of the gmsh reader on the committed reference meshes: exact region
//! measures, the same mesh through every encoding, and (with `--live`) gmsh re-run.

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::error::Result;
use crate::mesh::{GroupSummary, Mesh, ReadOptions, read_msh};
use crate::reference::{GMSH_VARIANTS, Tolerance, recipes};

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "mesh/square_measures",
            family: Family::Mesh,
            description: "Region areas and boundary length of the two-square mesh against the exact geometry (1 m², 1 m², 6 m).",
            run: square_measures,
        },
        Case {
            name: "mesh/square_encodings",
            family: Family::Mesh,
            description: "The two-square mesh read from MSH 2.2/4.1 × ASCII/binary is one mesh; the P2 mesh has the same triangles and areas.",
            run: |ctx, rows| encodings(ctx, rows, "square"),
        },
        Case {
            name: "mesh/valve_encodings",
            family: Family::Mesh,
            description: "The valve mesh read from MSH 2.2/4.1 × ASCII/binary is one mesh; the P2 mesh has the same triangles and areas.",
            run: |ctx, rows| encodings(ctx, rows, "valve"),
        },
        Case {
            name: "mesh/duct_square_encodings",
            family: Family::Mesh,
            description: "The square duct mesh read from MSH 2.2/4.1 × ASCII/binary is one mesh; the P2 mesh has the same triangles and areas.",
            run: |ctx, rows| encodings(ctx, rows, "duct_square"),
        },
        Case {
            name: "mesh/valve_measures",
            family: Family::Mesh,
            description: "The valve mesh tiles its air box exactly, and the two coil sides have equal areas (exact invariants of the geometry).",
            run: valve_measures,
        },
    ]
}

/// Area sums of n elements: each term is exact to ½ulp and the running sum adds at most
/// n ulps of the total, so 2nε relative bounds the round-off.
fn sum_tolerance(n: usize) -> Tolerance {
    Tolerance { abs: None, rel: Some(2.0 * n as f64 * f64::EPSILON), why: format!("round-off of a sum of {n} terms, 2nε") }
}

fn read(ctx: &Ctx, rel: &str) -> Result<Mesh> {
    Ok(read_msh(&ctx.root.join(rel), ReadOptions::default())?)
}

fn summary<'a>(s: &'a [GroupSummary], name: &str) -> Result<&'a GroupSummary> {
    s.iter()
        .find(|g| g.name.as_deref() == Some(name))
        .ok_or_else(|| crate::Error::Usage(format!("mesh has no physical group \"{name}\"")))
}

fn square_measures(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let rec = fresh_record(&ctx.root, "gmsh/square")?;
    let mesh = read(ctx, "gmsh/square.msh")?;
    let s = mesh.group_summaries();
    for (name, exact, unit) in [("left", 1.0, "m²"), ("right", 1.0, "m²"), ("outer", 6.0, "m")] {
        let g = summary(&s, name)?;
        rows.compare(&format!("measure {name}"), unit, g.measure, exact, &sum_tolerance(g.elements), Source::Exact);
    }
    let _ = rec;
    Ok(())
}

fn valve_measures(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    fresh_record(&ctx.root, "gmsh/valve")?;
    let mesh = read(ctx, "gmsh/valve.msh")?;
    let s = mesh.group_summaries();
    let surfaces: Vec<&GroupSummary> = s.iter().filter(|g| g.dim == 2).collect();
    let total: f64 = surfaces.iter().map(|g| g.measure).sum();
    let n: usize = surfaces.iter().map(|g| g.elements).sum();
    let bb = mesh.bounding_box();
    let box_area = (bb.max[0] - bb.min[0]) * (bb.max[1] - bb.min[1]);
    rows.compare("sum of region areas / air box area", "1", total / box_area, 1.0, &sum_tolerance(n), Source::Exact);
    let (p, m) = (summary(&s, "coil_plus")?, summary(&s, "coil_minus")?);
    rows.compare(
        "coil_minus area / coil_plus area",
        "1",
        m.measure / p.measure,
        1.0,
        &sum_tolerance(p.elements + m.elements),
        Source::Exact,
    );
    let core = summary(&s, "core")?;
    // core = outer frame − window − slot around the gap + two 1 mm × 4 mm pole tips (valve.geo)
    let exact_core = 50e-3 * 50e-3 - 30e-3 * 30e-3 - 10e-3 * 11e-3 + 2.0 * 1e-3 * 4e-3;
    rows.compare("core area", "m²", core.measure, exact_core, &sum_tolerance(core.elements), Source::Exact);
    Ok(())
}

fn encodings(ctx: &Ctx, rows: &mut Rows, name: &str) -> Result<()> {
    let id = format!("gmsh/{name}");
    let rec = fresh_record(&ctx.root, &id)?;
    let base = read(ctx, &format!("gmsh/{name}.msh"))?;
    // gmsh writes ASCII coordinates with %.16g, which can be one unit in the 17th digit
    // away from the binary double: allow 1 ulp of the largest coordinate.
    let ulp = Tolerance {
        abs: Some(base.max_abs_coordinate() * f64::EPSILON),
        rel: None,
        why: "gmsh ASCII prints %.16g: ≤ 1 ulp".into(),
    };
    let zero = Tolerance { abs: Some(0.0), rel: None, why: "must be identical".into() };
    // the same mesh in other encodings: identical; other sizes and orders: the same regions
    let same_mesh = |s: &str| !["", "_p2", "_coarse", "_fine"].contains(&s);
    for (suffix, _) in GMSH_VARIANTS.iter().filter(|(s, _)| same_mesh(s)) {
        let other = read(ctx, &format!("gmsh/{name}{suffix}.msh"))?;
        let d = base.diff(&other);
        let tag = format!("{name}{suffix} vs {name}");
        rows.compare(&format!("{tag}: count mismatches"), "1", d.count_mismatches as f64, 0.0, &zero, Source::Record(id.clone()));
        rows.compare(
            &format!("{tag}: max coordinate difference"),
            "m",
            d.max_coordinate_difference,
            0.0,
            &ulp,
            Source::Record(id.clone()),
        );
        rows.compare(
            &format!("{tag}: element mismatches"),
            "1",
            d.element_mismatches as f64,
            0.0,
            &zero,
            Source::Record(id.clone()),
        );
        rows.compare(&format!("{tag}: group mismatches"), "1", d.group_mismatches as f64, 0.0, &zero, Source::Record(id.clone()));
    }
    let p2 = read(ctx, &format!("gmsh/{name}_p2.msh"))?;
    let (t1, t2) = (base.triangles().map_err(crate::Error::Usage)?, p2.triangles().map_err(crate::Error::Usage)?);
    rows.compare(
        &format!("{name}_p2: triangle count difference"),
        "1",
        t2.len() as f64 - t1.len() as f64,
        0.0,
        &zero,
        Source::Record(id.clone()),
    );
    for suffix in ["_p2", "_coarse", "_fine"] {
        let other = if suffix == "_p2" { p2.clone() } else { read(ctx, &format!("gmsh/{name}{suffix}.msh"))? };
        for (g1, g2) in base.group_summaries().iter().zip(other.group_summaries()).filter(|(g, _)| g.dim == 2) {
            rows.compare(
                &format!("{name}{suffix}: area {}", g1.name.as_deref().unwrap_or("?")),
                "m²",
                g2.measure,
                g1.measure,
                &sum_tolerance(g1.elements.max(g2.elements)),
                Source::Record(id.clone()),
            );
        }
    }
    if ctx.live {
        live_gmsh(ctx, rows, &id, &rec)?;
    }
    Ok(())
}

/// Re-runs gmsh on the committed .geo and compares every output's bytes with the record.
fn live_gmsh(ctx: &Ctx, rows: &mut Rows, id: &str, rec: &crate::reference::LoadedRecord) -> Result<()> {
    if !crate::reference::installed("gmsh") {
        rows.notes.push("live cross-check skipped: gmsh is not installed (apt-get install -y gmsh)".into());
        return Ok(());
    }
    let all = recipes();
    let recipe = all.iter().find(|r| r.id == id).expect("every gmsh record has a recipe");
    let tmp = tempfile::tempdir().map_err(|e| crate::Error::io(std::env::temp_dir(), e))?;
    let made = (recipe.run)(&ctx.root, tmp.path())?;
    let zero = Tolerance { abs: Some(0.0), rel: None, why: "gmsh meshing is deterministic".into() };
    let version = crate::reference::version_of("gmsh")?;
    if version != rec.record.version {
        rows.notes.push(format!("live gmsh is {version}, the record was made with {}", rec.record.version));
    }
    for (tmp_file, dest) in &made.outputs {
        let live = crate::io::sha256_file(tmp_file)?;
        let committed = rec.record.outputs.iter().find(|o| &o.path == dest).map(|o| o.sha256.clone()).unwrap_or_default();
        let differs = if live == committed { 0.0 } else { 1.0 };
        rows.compare(&format!("live {dest}: bytes differ from record"), "1", differs, 0.0, &zero, Source::Live("gmsh".into()));
    }
    Ok(())
}
