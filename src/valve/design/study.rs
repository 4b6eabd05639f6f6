//! How large a design's mesh error is, and whether two meshers agree within it.
//!
//! * [`refinement_check`]: |B| at the design's probe point on its mesh (size h) and on one
//!   made with every size halved, at one current: every design run reports it.
//! * [`Comparison`]: |B| at the probe point and Δp of the reference model at h and h/2 on two
//!   meshes of one geometry. P1's B converges as h^p with p = 1 at a point where the field is
//!   smooth, so the error of a value at h is its h → h/2 change over 1 − 2^−p, twice the
//!   change; two meshes agree when their values at h differ by at most the sum of the two
//!   errors so estimated ([`Comparison::bound`]). Δp depends on B integrated over the channel,
//!   which converges faster, so the same bound is conservative for it.

use super::{Design, DesignMesh, MeshRecord, Mesher};
use crate::error::{Error, Result};
use crate::field::FieldParams;
use crate::field::scene::Scene;
use crate::flow::fluid::YieldLaw;
use crate::mesh::PointLocator;
use serde::Serialize;
use std::time::Instant;

/// The rate of P1's B at a point of smooth field: B(h) − B = O(h^p).
pub const B_RATE: f64 = 1.0;

/// A design's mesh and the same at half the sizes, read at one current.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshCheck {
    pub current_a: f64,
    pub point_m: [f64; 2],
    pub mesh: MeshRecord,
    pub fine_mesh: MeshRecord,
    pub b_t: f64,
    pub b_fine_t: f64,
    /// |B(h) − B(h/2)| / B(h/2).
    pub relative_change: f64,
    /// The relative error of B(h) that the change gives at the rate [`B_RATE`]: change over
    /// 1 − 2^−p.
    pub estimated_relative_error: f64,
    /// Wall time of the check: the h/2 mesh and both solves, s.
    pub seconds: f64,
}

/// |B| at `point` on `scene` at coil current `current` (A): one Newton solve from zero.
pub fn b_at(scene: &Scene, current: f64, point: [f64; 2]) -> Result<f64> {
    let problem = scene.problem()?;
    let mut chol = problem.solver().map_err(|e| Error::solver("design field", e))?;
    let imax = scene.max_current();
    if imax == 0.0 {
        return Err(Error::input(&scene.path, "the design's scene has no coil current"));
    }
    let s = problem
        .solve_with(&mut chol, current / imax, &FieldParams::default(), None)
        .map_err(|e| Error::solver(format!("design field at {current} A"), e))?;
    let tri = scene.mesh.triangles().map_err(|e| Error::input(&scene.mesh_path, e))?;
    let loc = PointLocator::new(&scene.mesh, tri);
    problem.field_at(&scene.mesh, &loc, &s.a, point).map(|f| f.b_abs_t).ok_or_else(|| {
        Error::input(&scene.path, format!("the probe point ({}, {}) m is outside the design's mesh", point[0], point[1]))
    })
}

/// The design meshed again by `mesher` at half the sizes of `mesh` (its scene `scene`), and
/// |B| at the probe point on both at `current` (A).
pub fn refinement_check(design: &Design, scene: &Scene, mesh: &MeshRecord, current: f64) -> Result<MeshCheck> {
    let t = Instant::now();
    let fine = design.mesh(mesh.mesher, 0.5 * mesh.size_scale)?;
    let fine_record = fine.record.clone();
    let fine_scene = design.scene(fine.mesh, "design_fine.msh")?;
    let point = design.probe_point();
    let (b, b_fine) = (b_at(scene, current, point)?, b_at(&fine_scene, current, point)?);
    let change = (b - b_fine).abs() / b_fine;
    Ok(MeshCheck {
        current_a: current,
        point_m: point,
        mesh: mesh.clone(),
        fine_mesh: fine_record,
        b_t: b,
        b_fine_t: b_fine,
        relative_change: change,
        estimated_relative_error: change / (1.0 - 0.5f64.powf(B_RATE)),
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// One mesh of a comparison: |B| at the probe point and Δp of the reference model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Level {
    /// Where the mesh came from: `builtin`, `gmsh`, or a committed file.
    pub source: String,
    /// Sizes over the design's: 1 (h) or 0.5 (h/2).
    pub size_scale: f64,
    pub nodes: usize,
    pub triangles: usize,
    pub b_t: f64,
    pub dp_reference_pa: f64,
}

/// Two meshes of one geometry at h and h/2: `a` and `b` are each (h, h/2).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    pub current_a: f64,
    pub flow_rate_m3_s: f64,
    pub a: [Level; 2],
    pub b: [Level; 2],
}

/// A difference and the bound it must stay within.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Agreement {
    /// |X_a(h) − X_b(h)|.
    pub difference: f64,
    /// (|X_a(h) − X_a(h/2)| + |X_b(h) − X_b(h/2)|) / (1 − 2^−p).
    pub bound: f64,
}

impl Comparison {
    /// The agreement of the quantity `x` (module doc).
    pub fn bound(&self, x: fn(&Level) -> f64) -> Agreement {
        let change = |l: &[Level; 2]| (x(&l[0]) - x(&l[1])).abs();
        Agreement {
            difference: (x(&self.a[0]) - x(&self.b[0])).abs(),
            bound: (change(&self.a) + change(&self.b)) / (1.0 - 0.5f64.powf(B_RATE)),
        }
    }
}

/// A mesh of a comparison from a scene: |B| at the design's probe point at `current` and Δp
/// of the family's reference model (the duct with τ0(x, y) for the planar valve, the exact
/// annulus with the local τ0(z) for the annular one) at `flow_rate`, on 4 duct cells (the same
/// duct mesh on every level, so Δp differs by the field alone).
pub fn level(
    design: &Design,
    scene: &Scene,
    source: &str,
    size_scale: f64,
    current: f64,
    flow_rate: f64,
    law: &dyn YieldLaw,
) -> Result<Level> {
    let b = b_at(scene, current, design.probe_point())?;
    let dp = match design.family {
        super::Family::Planar(_) => {
            let cfg = crate::valve::ValveConfig {
                currents: Some(vec![current]),
                flow_rates: vec![flow_rate],
                duct_cells: 4,
                ..Default::default()
            };
            let run = crate::valve::run(scene, law, &cfg, &|_, _, _| {})?;
            let r = &run.currents[0];
            r.models.iter().find(|m| m.kind == crate::valve::ladder::Model::DuctField).expect("the reference").pressure_drop_pa[0]
        }
        super::Family::Annular(_) => {
            let cfg = crate::valve::annular::AnnularConfig {
                currents: vec![current],
                flow_rates: vec![flow_rate],
                ..Default::default()
            };
            let run = crate::valve::annular::run(scene, law, &cfg)?;
            run.currents[0].models[3].pressure_drop_pa[0]
        }
    };
    let triangles = scene.mesh.triangles().map(|t| t.len()).unwrap_or(0);
    Ok(Level { source: source.into(), size_scale, nodes: scene.mesh.nodes.len(), triangles, b_t: b, dp_reference_pa: dp })
}

/// The design meshed by `mesher` at h and h/2, each made a [`level`].
pub fn mesher_levels(design: &Design, mesher: Mesher, current: f64, flow_rate: f64, law: &dyn YieldLaw) -> Result<[Level; 2]> {
    let one = |scale: f64| -> Result<Level> {
        let DesignMesh { mesh, record } = design.mesh(mesher, scale)?;
        let scene = design.scene(mesh, "design.msh")?;
        let mut l = level(design, &scene, mesher.name(), scale, current, flow_rate, law)?;
        l.triangles = record.triangles;
        Ok(l)
    };
    Ok([one(1.0)?, one(0.5)?])
}

/// The planar defaults on the built-in mesher (a) against the committed gmsh meshes of the
/// same geometry (b): gmsh/valve.msh and valve_fine.msh (gmsh -clscale 0.5, the h/2 mesh) read
/// by reference/scenes/valve.toml, at `current` (A) and `flow_rate` (m³/s).
pub fn builtin_against_committed(root: &std::path::Path, current: f64, flow_rate: f64, law: &dyn YieldLaw) -> Result<Comparison> {
    let design = Design::planar_default(root);
    let scene_path = root.join("reference/scenes/valve.toml");
    let committed = |file: &str, scale: f64| -> Result<Level> {
        let scene = Scene::read_with_mesh(&scene_path, Some(&root.join(file)))?;
        level(&design, &scene, file, scale, current, flow_rate, law)
    };
    Ok(Comparison {
        current_a: current,
        flow_rate_m3_s: flow_rate,
        a: mesher_levels(&design, Mesher::Builtin, current, flow_rate, law)?,
        b: [committed("gmsh/valve.msh", 1.0)?, committed("gmsh/valve_fine.msh", 0.5)?],
    })
}

/// The design on the built-in mesher (a) against gmsh on its filled template (b).
pub fn meshers_compared(design: &Design, current: f64, flow_rate: f64, law: &dyn YieldLaw) -> Result<Comparison> {
    Ok(Comparison {
        current_a: current,
        flow_rate_m3_s: flow_rate,
        a: mesher_levels(design, Mesher::Builtin, current, flow_rate, law)?,
        b: mesher_levels(design, Mesher::Gmsh, current, flow_rate, law)?,
    })
}

/// Each 2D group's (name, area in m², elements) of a mesh, in group order.
pub fn group_areas(mesh: &crate::mesh::Mesh) -> Vec<(String, f64, usize)> {
    mesh.group_summaries()
        .into_iter()
        .filter(|g| g.dim == 2)
        .map(|g| (g.name.unwrap_or_else(|| g.tag.to_string()), g.measure, g.elements))
        .collect()
}
