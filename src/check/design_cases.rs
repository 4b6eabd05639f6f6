//! Validation cases of the valve designs (`mrbench valve --design`): the built-in mesher's
//! meshes against the exact geometry and the committed gmsh meshes, and (with `--live`) gmsh
//! on the filled templates against the committed meshes and the built-in mesher.

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::error::{Error, Result};
use crate::flow::fluid::CarlsonJolly;
use crate::reference::Tolerance;
use crate::valve::design::study::{self, Comparison, Level};
use crate::valve::design::{Design, Mesher};

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "valve/design_builtin",
            family: Family::Valve,
            description: "The built-in mesher on the default designs: every region's area against the dimensions, the smallest angle, and the planar valve's B at the channel centre and Δp of the reference at 3 A against the committed gmsh/valve.msh within the two meshes' own errors (each from its h → h/2 change, gmsh's from valve_fine.msh).",
            run: builtin,
        },
        Case {
            name: "valve/design_gmsh_live",
            family: Family::Valve,
            description: "With --live and gmsh installed: gmsh on the filled templates at the defaults gives the committed meshes node for node, and gmsh and the built-in mesher agree on B and Δp within their own errors for reference/designs/short_gap.toml and the annular defaults.",
            run: gmsh_live,
        },
    ]
}

/// The current (A) and flow rate (m³/s) of the planar comparisons: near 0.6 T at the channel
/// centre (record getdp/valve_mrf_3A), the middle of the reference flow rates.
const PLANAR_AT: (f64, f64) = (3.0, 1e-5);
/// The annular comparisons': the scene's own current, the middle of its flow rates.
const ANNULAR_AT: (f64, f64) = (1.0, 3e-5);

/// Region areas of `design`'s mesh by `mesher` against the dimensions, and the smallest angle
/// of a built-in mesh.
fn areas(rows: &mut Rows, design: &Design, mesher: Mesher) -> Result<()> {
    let made = design.mesh(mesher, 1.0)?;
    let have = study::group_areas(&made.mesh);
    for (name, exact) in design.exact_areas() {
        let (_, area, n) = have
            .iter()
            .find(|(g, _, _)| g == name)
            .ok_or_else(|| Error::input(&design.path, format!("the {} mesh has no group {name}", mesher.name())))?;
        rows.compare(
            &format!("{} {}: area of {name}", design.family_name(), mesher.name()),
            "m²",
            *area,
            exact,
            &Tolerance {
                abs: None,
                rel: Some(2.0 * *n as f64 * f64::EPSILON),
                why: format!("the region's {n} triangles tile it: round-off of their sum, 2nε"),
            },
            Source::Exact,
        );
    }
    if let Some(info) = &made.record.builtin {
        let limit = crate::mesh::builtin::BuiltinParams::default().min_angle_deg;
        rows.at_least(
            &format!("{} builtin: smallest angle", design.family_name()),
            "°",
            info.min_angle_deg,
            limit,
            "spade's refinement lifts every angle above the limit where the input has no acute corner (these are rectangles)",
            Source::Exact,
        );
    }
    Ok(())
}

/// The two rows of a comparison: B at the probe point and Δp of the reference.
fn agreement(rows: &mut Rows, c: &Comparison, what: &str, source: Source) {
    let b = c.bound(|l: &Level| l.b_t);
    let dp = c.bound(|l: &Level| l.dp_reference_pa);
    let why = format!(
        "each mesh's error at h is twice its h → h/2 change (P1's B converges as h); {} at h: {} and {} nodes",
        what, c.a[0].nodes, c.b[0].nodes
    );
    let at = format!("{} A, Q = {:e} m³/s", c.current_a, c.flow_rate_m3_s);
    rows.at_most(&format!("{what}: |B(a) − B(b)| at the probe point, {at}"), "T", b.difference, b.bound, &why, source.clone());
    rows.at_most(&format!("{what}: |Δp_ref(a) − Δp_ref(b)|, {at}"), "Pa", dp.difference, dp.bound, &why, source);
}

fn builtin(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    fresh_record(&ctx.root, "gmsh/valve")?;
    for design in [Design::planar_default(&ctx.root), Design::annular_default(&ctx.root)] {
        areas(rows, &design, Mesher::Builtin)?;
    }
    let (i, q) = PLANAR_AT;
    let c = study::builtin_against_committed(&ctx.root, i, q, &CarlsonJolly::MRF_132DG)?;
    agreement(rows, &c, "builtin (a) vs committed gmsh/valve.msh (b)", Source::Record("gmsh/valve".into()));
    Ok(())
}

fn gmsh_live(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    if !ctx.live {
        return Ok(());
    }
    if !crate::mesh::gmsh::available() {
        rows.notes.push("live design meshes skipped: gmsh is not installed (apt-get install -y gmsh)".into());
        return Ok(());
    }
    fresh_record(&ctx.root, "gmsh/valve")?;
    let zero = Tolerance { abs: Some(0.0), rel: None, why: "the same .geo parameters and gmsh's deterministic meshing".into() };
    for (design, committed) in
        [(Design::planar_default(&ctx.root), "gmsh/valve.msh"), (Design::annular_default(&ctx.root), "gmsh/annular_valve.msh")]
    {
        let made = design.mesh(Mesher::Gmsh, 1.0)?;
        let base = crate::mesh::read_msh(&ctx.root.join(committed), Default::default())?;
        let d = base.diff(&made.mesh);
        let tag = format!("gmsh on the {} template vs {committed}", design.family_name());
        for (what, v) in [
            ("count mismatches", d.count_mismatches as f64),
            ("element mismatches", d.element_mismatches as f64),
            ("group mismatches", d.group_mismatches as f64),
            ("max coordinate difference (m)", d.max_coordinate_difference),
        ] {
            rows.compare(&format!("{tag}: {what}"), "1", v, 0.0, &zero, Source::Live("gmsh".into()));
        }
        areas(rows, &design, Mesher::Gmsh)?;
    }
    let law = CarlsonJolly::MRF_132DG;
    let example = ctx.root.join("reference/designs/short_gap.toml");
    let design = Design::read(&example, &ctx.root)?;
    let (i, q) = PLANAR_AT;
    let c = study::meshers_compared(&design, i, q, &law)?;
    agreement(rows, &c, "short_gap.toml builtin (a) vs gmsh (b)", Source::Live("gmsh".into()));
    let (i, q) = ANNULAR_AT;
    let c = study::meshers_compared(&Design::annular_default(&ctx.root), i, q, &law)?;
    agreement(rows, &c, "annular defaults builtin (a) vs gmsh (b)", Source::Live("gmsh".into()));
    Ok(())
}
