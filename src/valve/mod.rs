//! The valve end to end: field → yield stress → Δp(Q) for the model ladder.
//!
//! 1. **Field**: the scene's current sweep (by default currents that span 0 to 0.6 T at the
//!    channel centre in equal steps of B, found by a secant iteration on B(I), plus one at
//!    2.5× the 0.6 T current, into saturation), each Newton solve warm-started from the last
//!    and reusing the symbolic factorisation; |B| across the gap (pole to pole), across the
//!    thin side, and at the quadrature points of the channel cross-section.
//! 2. **Yield stress**: τ0 = τ0(|B|) through the fluid law ([`crate::flow::fluid`]).
//! 3. **Δp(Q)** for every model of the ladder ([`ladder`]) at the reference flow rates; the
//!    duct with τ0(x, y) from the field is the reference of the others.
//! 4. **Model choice**: per operating point, the cheapest model within the tolerance of the
//!    reference; cost = measured wall time per operating point of the model itself (the field
//!    solve is shared by every model and reported as its own stage).
//!
//! The channel is the scene's fluid region (`channel_group`, default `mr`); it must be an
//! axis-aligned rectangle (its area equal to its bounding box's, checked), with the field
//! across it along y.

pub mod annular;
pub mod conclusion;
pub mod damper;
pub mod data;
pub mod design;
pub mod fit;
pub mod ladder;
pub mod particle;
pub mod sweep;

use crate::error::{Error, Result};
use crate::fem::Order;
use crate::field::scene::Scene;
use crate::field::{FieldParams, FieldProblem, FieldSolution, Formulation};
use crate::flow::duct::{Duct, IpmParams, Viscous};
use crate::flow::fluid::YieldLaw;
use crate::flow::slit::Slit;
use crate::limits;
use crate::mesh::{Mesh, PointLocator};
use ladder::{Model, Reading, SlitInput, trapezoid_mean};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// What the valve run needs besides the scene and the fluid law.
#[derive(Clone, Debug, PartialEq)]
pub struct ValveConfig {
    /// Plastic viscosity μ of the fluid, Pa·s.
    pub viscosity: f64,
    /// Active length L along the flow, m (default: the planar scene's depth).
    pub length: Option<f64>,
    /// Physical group of the fluid channel in the scene.
    pub channel_group: String,
    /// Reference flow rates, m³/s.
    pub flow_rates: Vec<f64>,
    /// Coil currents (A); `None`: the default sweep (module doc).
    pub currents: Option<Vec<f64>>,
    /// Measured operating points (current A, flow rate m³/s) every model is also evaluated
    /// at; their currents join the sweep.
    pub data_points: Vec<(f64, f64)>,
    /// B at the channel centre the default sweep spans to, T.
    pub target_b: f64,
    /// Steps of the default sweep from 0 to `target_b` (equal steps in B).
    pub steps: usize,
    /// The extra saturation current as a multiple of the `target_b` current.
    pub saturation_factor: f64,
    /// Relative tolerance of the model choice.
    pub tolerance: f64,
    /// Duct mesh: cells across the channel's narrow side (the long side gets as many per
    /// metre), element order.
    pub duct_cells: usize,
    pub duct_order: Order,
    /// Tolerance of the duct models' interior point (the estimated relative error of u and G).
    pub duct_tolerance: f64,
    /// Points along each half-gap profile.
    pub profile_points: usize,
    pub field: FieldParams,
}

impl Default for ValveConfig {
    fn default() -> Self {
        ValveConfig {
            viscosity: 0.112,
            length: None,
            channel_group: "mr".into(),
            flow_rates: vec![2.5e-6, 5e-6, 1e-5, 1.5e-5, 2e-5, 2.5e-5],
            currents: None,
            data_points: Vec::new(),
            target_b: 0.6,
            steps: 4,
            saturation_factor: 2.5,
            tolerance: 0.05,
            duct_cells: 10,
            duct_order: Order::P2,
            duct_tolerance: 1e-6,
            profile_points: 41,
            field: FieldParams::default(),
        }
    }
}

/// The material of the scene's 2D physical group `group`, if it has one.
pub fn channel_material<'a>(scene: &'a Scene, group: &str) -> Option<&'a crate::field::material::Material> {
    let tag = scene.mesh.groups.iter().find(|g| g.dim == 2 && g.name.as_deref() == Some(group)).map(|g| g.tag)?;
    scene.region_material.get(&tag).map(|&m| &scene.materials[m].material)
}

/// B/(μ0 H) of the channel group's material at flux density `b` (NaN if the group has none).
fn channel_mu_r(scene: &Scene, group: &str, b: f64) -> f64 {
    match channel_material(scene, group) {
        Some(m) => 1.0 / (crate::units::MU0 * m.nu(b * b).0),
        None => f64::NAN,
    }
}

/// The fluid channel: an axis-aligned rectangle, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Channel {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

impl Channel {
    /// The bounding box of the 2D group `name` of `scene`'s mesh; an error unless the group
    /// fills it (a rectangle).
    pub fn of(scene: &Scene, name: &str) -> Result<Channel> {
        let mesh = &scene.mesh;
        let g = mesh.groups.iter().find(|g| g.dim == 2 && g.name.as_deref() == Some(name)).ok_or_else(|| {
            Error::input(&scene.mesh_path, format!("no 2D physical group named {name:?} (the valve's fluid channel)"))
        })?;
        let tri = mesh.triangles().map_err(|e| Error::input(&scene.mesh_path, e))?;
        let (mut lo, mut hi, mut area) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2], 0.0);
        for e in (0..tri.len()).filter(|&e| tri.physical[e] == g.tag) {
            for &n in &tri.element(e)[..3] {
                let p = mesh.nodes[n as usize];
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            area += mesh.element_measure(tri, e);
        }
        let boxed = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        if !(boxed > 0.0) || (area - boxed).abs() > 1e-9 * boxed {
            return Err(Error::input(
                &scene.mesh_path,
                format!(
                    "the channel group {name:?} is not an axis-aligned rectangle (area {area:e} m², bounding box {boxed:e} m²)"
                ),
            ));
        }
        Ok(Channel { x: [lo[0], hi[0]], y: [lo[1], hi[1]] })
    }

    pub fn width(&self) -> f64 {
        self.x[1] - self.x[0]
    }
    pub fn height(&self) -> f64 {
        self.y[1] - self.y[0]
    }
    pub fn centre(&self) -> [f64; 2] {
        [0.5 * (self.x[0] + self.x[1]), 0.5 * (self.y[0] + self.y[1])]
    }

    /// The slit of a reading: gap and width.
    pub fn slit(&self, r: Reading, length: f64, viscosity: f64) -> Slit {
        let (gap, width) = match r {
            Reading::Poles => (self.height(), self.width()),
            Reading::Thin => (self.width(), self.height()),
        };
        Slit { gap, width, length, viscosity }
    }
}

/// One model at one current: Δp at every reference flow rate and what it cost.
#[derive(Clone, Debug, Serialize)]
pub struct ModelResult {
    pub model: String,
    pub label: String,
    #[serde(skip)]
    pub kind: Model,
    pub pressure_drop_pa: Vec<f64>,
    /// Error relative to the reference model (the duct with τ0 from the field).
    pub relative_error: Vec<f64>,
    /// Wall time per operating point, s (the model's own work: profile, fit, solve).
    pub cost_s: f64,
}

impl ModelResult {
    fn new(kind: Model, pressure_drop_pa: Vec<f64>, cost_s: f64) -> ModelResult {
        ModelResult { model: kind.id(), label: kind.label(), kind, pressure_drop_pa, relative_error: vec![], cost_s }
    }
}

/// Everything at one coil current.
#[derive(Clone, Debug, Serialize)]
pub struct CurrentResult {
    pub current_a: f64,
    pub b_centre_t: f64,
    pub tau0_centre_pa: f64,
    /// |B| across the gap, pole to pole: (y − y_lower pole, |B|), m and T.
    pub gap_b: Vec<(f64, f64)>,
    /// |B| across the thin side at the mid-plane: (x − x_left, |B|).
    pub across_b: Vec<(f64, f64)>,
    /// Quadratic fits τ0 = c0 + c2 s² per reading (Pa, Pa/m²).
    pub quadratic_poles: (f64, f64),
    pub quadratic_thin: (f64, f64),
    /// Area means over the channel section.
    pub b_mean_section_t: f64,
    pub tau0_mean_section_pa: f64,
    pub newton_iterations: usize,
    pub field_wall_s: f64,
    pub models: Vec<ModelResult>,
    /// Per flow rate: the cheapest model within tolerance of the reference.
    pub choice: Vec<String>,
    /// |B| and τ0 at the element centroids of the duct mesh (for maps).
    #[serde(skip)]
    pub section_b: Vec<f64>,
    #[serde(skip)]
    pub section_tau: Vec<f64>,
    /// |B| at the duct's quadrature points (what (e) and (f) take τ0 from), T.
    #[serde(skip)]
    pub duct_b: Vec<f64>,
    /// Δp(Q) curves of the slit models on a fine flow-rate grid: (model id, points).
    #[serde(skip)]
    pub curves: Vec<(Model, Vec<(f64, f64)>)>,
    /// The measured points at this current: (Q, Δp of every model in ladder order).
    pub at_data: Vec<(f64, Vec<f64>)>,
    /// The slit inputs per reading (poles, thin), for calibration.
    #[serde(skip)]
    pub slit_inputs: Vec<(Reading, SlitInput)>,
}

/// Wall time per stage, s.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    pub setup_s: f64,
    pub current_search_s: f64,
    pub field_s: f64,
    pub slit_models_s: f64,
    pub duct_models_s: f64,
    /// The reference's h/2 check.
    pub reference_check_s: f64,
    pub total_s: f64,
}

/// The valve run.
#[derive(Clone, Debug, Serialize)]
pub struct ValveRun {
    pub scene: String,
    pub fluid: String,
    pub viscosity_pa_s: f64,
    pub length_m: f64,
    pub channel: Channel,
    pub field_dofs: usize,
    pub duct_dofs: usize,
    pub flow_rates_m3_s: Vec<f64>,
    pub tolerance: f64,
    /// The channel material's B/(μ0 H) at `target_b`: what the channel's reluctance is at the
    /// target flux density (a B(H) fluid falls below its low-field μr as it saturates).
    pub channel_mu_r_at_target: f64,
    /// The current that gives `target_b` at the channel centre, A.
    pub target_current_a: Option<f64>,
    pub currents: Vec<CurrentResult>,
    pub timing: Timing,
    /// The reference model's own discretisation error, estimated at one current.
    pub reference_check: Option<ReferenceCheck>,
    #[serde(skip)]
    pub duct_mesh: Mesh,
}

/// The reference (f) on the duct mesh and on one with twice the cells each way, at the
/// smallest and largest reference flow rate of one current: the difference estimates the
/// reference's own discretisation error (P2 converges at ~h^3.7 for the Newtonian duct and
/// more slowly where plugs meet the walls, so this is an upper-side estimate of the error
/// of the coarser result).
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceCheck {
    pub current_a: f64,
    pub duct_dofs: usize,
    pub fine_duct_dofs: usize,
    pub flow_rates_m3_s: Vec<f64>,
    pub pressure_drop_pa: Vec<f64>,
    pub fine_pressure_drop_pa: Vec<f64>,
    pub relative_difference: Vec<f64>,
}

/// Whether two coil currents (A) are the same one: equal to round-off of their magnitude (a
/// current read from a data file and the one the sweep solved at).
pub fn same_current(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

impl ValveRun {
    /// The results at current `i` (A), if the run solved it.
    pub fn at_current(&self, i: f64) -> Option<&CurrentResult> {
        self.currents.iter().find(|r| same_current(r.current_a, i))
    }
}

/// Field-side state reused across currents.
struct FieldStage<'a> {
    scene: &'a Scene,
    problem: FieldProblem,
    locator: PointLocator<'a>,
    chol: crate::fem::CholeskySolver,
    last: Option<Vec<f64>>,
    imax: f64,
    params: FieldParams,
}

impl FieldStage<'_> {
    fn solve(&mut self, current: f64) -> Result<(FieldSolution, f64)> {
        let t = Instant::now();
        let scale = current / self.imax;
        let s = self
            .problem
            .solve_with(&mut self.chol, scale, &self.params, self.last.as_deref())
            .map_err(|e| Error::solver(format!("valve field at {current} A"), e))?;
        self.last = Some(s.a.clone());
        Ok((s, t.elapsed().as_secs_f64()))
    }

    fn b_at(&self, a: &[f64], p: [f64; 2]) -> Result<f64> {
        self.problem.field_at(&self.scene.mesh, &self.locator, a, p).map(|f| f.b_abs_t).ok_or_else(|| {
            Error::input(&self.scene.path, format!("the channel point ({}, {}) m is outside the mesh", p[0], p[1]))
        })
    }
}

/// Half-gap profile of |B| along the segment from the mid-point `mid` in direction `dir`
/// (unit) over half-length `half`: |B| averaged over the two halves (s from the mid-plane),
/// `n` points from s = 0 to s = half ([`crate::field::FieldProblem::half_gap_b`]).
fn half_profile(f: &FieldStage, a: &[f64], mid: [f64; 2], dir: [f64; 2], half: f64, n: usize) -> Result<Vec<(f64, f64)>> {
    f.problem
        .half_gap_b(&f.scene.mesh, &f.locator, a, mid, dir, half, n)
        .map_err(|p| Error::input(&f.scene.path, format!("the channel point ({}, {}) m is outside the mesh", p[0], p[1])))
}

/// Full line of |B| from `from` to `to` (n points, the ends just inside).
fn full_line(f: &FieldStage, a: &[f64], from: [f64; 2], to: [f64; 2], n: usize) -> Result<Vec<(f64, f64)>> {
    let len = (to[0] - from[0]).hypot(to[1] - from[1]);
    (0..n)
        .map(|k| {
            let t = (k as f64 / (n - 1) as f64).clamp(1e-9, 1.0 - 1e-9);
            let p = [from[0] + t * (to[0] - from[0]), from[1] + t * (to[1] - from[1])];
            Ok((t * len, f.b_at(a, p)?))
        })
        .collect()
}

/// Wall time per run of `work`: the fastest of three batches, each repeated until it lasts at
/// least `min_s` (for the microsecond-scale slit models; the minimum is the least disturbed
/// by other load on the machine). Returns the last result too.
fn timed<T>(min_s: f64, mut work: impl FnMut() -> Result<T>) -> Result<(T, f64)> {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..3 {
        let t = Instant::now();
        let mut n = 0u32;
        loop {
            out = Some(work()?);
            n += 1;
            let el = t.elapsed().as_secs_f64();
            if el >= min_s || n >= 10_000 {
                best = best.min(el / n as f64);
                break;
            }
        }
    }
    Ok((out.expect("ran"), best))
}

/// The duct mesh over the channel: a structured rectangle, `cells` across the narrow side.
fn duct_mesh(ch: &Channel, cells: usize) -> Mesh {
    let (w, h) = (ch.width(), ch.height());
    let size = w.min(h) / cells as f64;
    let (nx, ny) = ((w / size).round().max(1.0) as usize, (h / size).round().max(1.0) as usize);
    let mut m = Mesh::structured_rectangle(w, h, nx, ny);
    for p in &mut m.nodes {
        p[0] += ch.x[0];
        p[1] += ch.y[0];
    }
    m
}

/// Progress callback: (what is done, how many in all).
pub type Progress<'a> = &'a dyn Fn(&str, usize, usize);

/// The valve run (module doc).
pub fn run(scene: &Scene, law: &dyn YieldLaw, cfg: &ValveConfig, progress: Progress) -> Result<ValveRun> {
    let t0 = Instant::now();
    let mut timing = Timing::default();
    let length = match (cfg.length, scene.formulation) {
        (Some(l), _) => l,
        (None, Formulation::Planar { depth }) => depth,
        (None, Formulation::Axisymmetric) => {
            return Err(Error::invalid("valve.length", "an axisymmetric valve scene needs the active length"));
        }
    };
    for (field, v) in [("valve.viscosity", cfg.viscosity), ("valve.length", length), ("valve.tolerance", cfg.tolerance)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::invalid(field, format!("must be a positive finite number (SI units), got {v}")));
        }
    }
    // each value is a solve per model: the lists' lengths are limited as limits::SWEEP_VALUES says
    limits::sweep_length(cfg.flow_rates.len()).map_err(|m| Error::invalid("valve.flow_rates", m))?;
    if let Some(c) = &cfg.currents {
        limits::sweep_length(c.len()).map_err(|m| Error::invalid("valve.currents", m))?;
    }
    if let Some(q) = cfg.flow_rates.iter().find(|q| !(q.is_finite() && **q > 0.0)) {
        return Err(Error::invalid("valve.flow_rates", format!("every flow rate must be a finite number > 0 m³/s, got {q}")));
    }
    // and within the ranges the slit and duct models hold for
    for (field, v, r) in [("valve.viscosity", cfg.viscosity, &limits::VISCOSITY), ("valve.length", length, &limits::LENGTH)] {
        r.check(v).map_err(|m| Error::invalid(field, m))?;
    }
    for &q in &cfg.flow_rates {
        limits::FLOW_RATE.check(q).map_err(|m| Error::invalid("valve.flow_rates", m))?;
    }
    let imax = scene.max_current();
    if imax == 0.0 {
        return Err(Error::input(&scene.path, "the valve scene has no coil with a current (current_A in a [[regions]] entry)"));
    }
    let channel = Channel::of(scene, &cfg.channel_group)?;
    let problem = scene.problem()?;
    let tri = scene.mesh.triangles().map_err(|e| Error::input(&scene.mesh_path, e))?;
    let locator = PointLocator::new(&scene.mesh, tri);
    let chol = problem.solver().map_err(|e| Error::solver("valve field", e))?;
    let mut field = FieldStage { scene, problem, locator, chol, last: None, imax, params: cfg.field };
    let centre = channel.centre();

    // the duct, built once (its τ0 is set per model and current)
    let dmesh = duct_mesh(&channel, cfg.duct_cells.max(1));
    let mut duct = Duct::new(&dmesh, cfg.duct_order, Viscous::Bingham { viscosity: cfg.viscosity }, |_, _| 0.0)
        .map_err(|e| Error::solver("valve duct", e))?;
    let qpts = duct.quadrature_points().to_vec();
    let dtri = dmesh.triangles().map_err(Error::Usage)?;
    let ne = dtri.len();
    let centroids: Vec<[f64; 2]> = (0..ne)
        .map(|e| {
            let c = dtri.element(e);
            let p = |k: usize| dmesh.nodes[c[k] as usize];
            [(p(0)[0] + p(1)[0] + p(2)[0]) / 3.0, (p(0)[1] + p(1)[1] + p(2)[1]) / 3.0]
        })
        .collect();
    let ipm = IpmParams { tolerance: cfg.duct_tolerance, ..Default::default() };
    timing.setup_s = t0.elapsed().as_secs_f64();

    // ---- the currents
    let ts = Instant::now();
    let (mut currents, target_current) = match &cfg.currents {
        Some(c) => (c.clone(), None),
        None => {
            let i06 = current_for(&mut field, centre, cfg.target_b)?;
            let mut c: Vec<f64> = (0..=cfg.steps).map(|k| i06 * k as f64 / cfg.steps as f64).collect();
            c.push(cfg.saturation_factor * i06);
            (c, Some(i06))
        }
    };
    timing.current_search_s = ts.elapsed().as_secs_f64();
    for &(i, _) in &cfg.data_points {
        if !currents.iter().any(|&c| same_current(c, i)) {
            currents.push(i);
        }
    }
    currents.sort_by(f64::total_cmp);
    if let Some(i) = currents.iter().find(|i| !i.is_finite() || **i < 0.0) {
        return Err(Error::invalid("valve.currents", format!("every current must be a finite number ≥ 0 A, got {i}")));
    }
    for &i in &currents {
        limits::CURRENT.check(i).map_err(|m| Error::invalid("valve.currents", m))?;
    }
    field.last = None;

    let q_curve: Vec<f64> = {
        let qmax = cfg.flow_rates.iter().copied().fold(0.0, f64::max);
        (0..=40).map(|k| qmax * k as f64 / 40.0).collect()
    };
    let nq = cfg.flow_rates.len();
    let mut results = Vec::with_capacity(currents.len());
    // the current the reference's discretisation is checked at: the 0.6 T one, else the largest
    let check_at = target_current.unwrap_or_else(|| currents.iter().copied().fold(0.0, f64::max));
    let mut reference_check = None;
    for (ci, &current) in currents.iter().enumerate() {
        progress("field", ci, currents.len());
        let (sol, wall) = if current == 0.0 {
            let t = Instant::now();
            (FieldSolution { a: vec![0.0; field.problem.space.n_dofs], info: empty_info() }, t.elapsed().as_secs_f64())
        } else {
            field.solve(current)?
        };
        timing.field_s += wall;
        let a = &sol.a;
        let b_centre = field.b_at(a, centre)?;
        let n = cfg.profile_points.max(3);
        let gap_b = full_line(&field, a, [centre[0], channel.y[0]], [centre[0], channel.y[1]], 2 * n - 1)?;
        let across_b = full_line(&field, a, [channel.x[0], centre[1]], [channel.x[1], centre[1]], 2 * n - 1)?;
        let half_poles = half_profile(&field, a, centre, [0.0, 1.0], 0.5 * channel.height(), n)?;
        let half_thin = half_profile(&field, a, centre, [1.0, 0.0], 0.5 * channel.width(), n)?;
        let qp_b: Vec<f64> = qpts.iter().map(|&p| field.b_at(a, p)).collect::<Result<_>>()?;
        let section_b: Vec<f64> = centroids.iter().map(|&p| field.b_at(a, p)).collect::<Result<_>>()?;
        let section_tau: Vec<f64> = section_b.iter().map(|&b| law.yield_stress(b)).collect();
        let b_mean_section = section_mean(&duct, &qp_b);

        // what sampling the field costs each model (it is done once per current)
        let (_, cost_point) = timed(1e-4, || field.b_at(a, centre))?;
        let (_, cost_line) = timed(1e-3, || half_profile(&field, a, centre, [0.0, 1.0], 0.5 * channel.height(), n))?;
        let (_, cost_section) = timed(1e-3, || qpts.iter().map(|&p| field.b_at(a, p)).collect::<Result<Vec<f64>>>())?;

        // ---- slit models
        let ts = Instant::now();
        let tau0_centre = law.yield_stress(b_centre);
        let inputs: Vec<(Reading, SlitInput)> = [(Reading::Poles, &half_poles), (Reading::Thin, &half_thin)]
            .into_iter()
            .map(|(r, half)| {
                let tau: Vec<(f64, f64)> = half.iter().map(|&(s, b)| (s, law.yield_stress(b))).collect();
                let b_mean = trapezoid_mean(half);
                let input = SlitInput {
                    slit: channel.slit(r, length, cfg.viscosity),
                    tau,
                    tau_centre: tau0_centre,
                    tau_mean_b: law.yield_stress(b_mean),
                };
                (r, input)
            })
            .collect();
        let mut models = Vec::new();
        let mut curves = Vec::new();
        let data_q: Vec<f64> = cfg.data_points.iter().filter(|(i, _)| same_current(*i, current)).map(|&(_, q)| q).collect();
        // per model (ladder order), Δp at the data's flow rates
        let mut data_dp: Vec<Vec<f64>> = Vec::new();
        for m in Model::ladder().into_iter().filter(|m| !m.is_duct()) {
            let input = &inputs.iter().find(|(r, _)| Some(*r) == m.reading()).expect("both readings").1;
            let (dp, cost) = timed(1e-3, || {
                let profile = input.profile(m)?;
                cfg.flow_rates.iter().map(|&q| input.slit.pressure_drop(&profile, q)).collect::<Result<Vec<f64>>>()
            })?;
            let profile = input.profile(m)?;
            let curve: Vec<(f64, f64)> =
                q_curve.iter().map(|&q| input.slit.pressure_drop(&profile, q).map(|dp| (q, dp))).collect::<Result<_>>()?;
            curves.push((m, curve));
            data_dp.push(data_q.iter().map(|&q| input.slit.pressure_drop(&profile, q)).collect::<Result<Vec<f64>>>()?);
            // what the model takes from the field: one point (a), or the half-gap line
            let input_cost = if matches!(m, Model::SlitCentre(_)) { cost_point } else { cost_line };
            models.push(ModelResult::new(m, dp, (cost + input_cost) / nq as f64));
        }
        timing.slit_models_s += ts.elapsed().as_secs_f64();

        // ---- duct models
        let ts = Instant::now();
        let qp_tau: Vec<f64> = qp_b.iter().map(|&b| law.yield_stress(b)).collect();
        let tau_mean = section_mean(&duct, &qp_tau);
        for m in [Model::DuctUniform, Model::DuctField] {
            progress(&m.id(), ci, currents.len());
            duct.tau0 = match m {
                Model::DuctUniform => vec![tau_mean; qp_tau.len()],
                _ => qp_tau.clone(),
            };
            // the flow rates are independent solves: in parallel, each timed on its own thread,
            // so that the cost per point stays one core's
            let solve = |q: f64| -> Result<(f64, f64)> {
                let t = Instant::now();
                let s = duct
                    .solve_ipm_flow_rate(q, &ipm)
                    .map_err(|e| Error::solver(format!("valve {} at {current} A, Q = {q:e} m³/s", m.id()), e))?;
                Ok((s.gradient * length, t.elapsed().as_secs_f64()))
            };
            let solved = cfg.flow_rates.par_iter().map(|&q| solve(q)).collect::<Result<Vec<(f64, f64)>>>()?;
            let cost = (solved.iter().map(|s| s.1).sum::<f64>() + cost_section) / nq as f64;
            data_dp.push(data_q.par_iter().map(|&q| solve(q).map(|s| s.0)).collect::<Result<Vec<f64>>>()?);
            models.push(ModelResult::new(m, solved.iter().map(|s| s.0).collect(), cost));
        }
        timing.duct_models_s += ts.elapsed().as_secs_f64();

        let reference = models.iter().find(|m| m.kind == Model::DuctField).expect("reference").pressure_drop_pa.clone();
        if current == check_at && current > 0.0 {
            progress("reference h/2", ci, currents.len());
            let tc = Instant::now();
            let fine_mesh = duct_mesh(&channel, 2 * cfg.duct_cells.max(1));
            let mut fine = Duct::new(&fine_mesh, cfg.duct_order, Viscous::Bingham { viscosity: cfg.viscosity }, |_, _| 0.0)
                .map_err(|e| Error::solver("valve duct", e))?;
            fine.tau0 =
                fine.quadrature_points().iter().map(|&p| field.b_at(a, p).map(|b| law.yield_stress(b))).collect::<Result<_>>()?;
            let ends = [0, nq - 1];
            let fine_dp = ends
                .par_iter()
                .map(|&k| {
                    let q = cfg.flow_rates[k];
                    fine.solve_ipm_flow_rate(q, &ipm)
                        .map(|s| s.gradient * length)
                        .map_err(|e| Error::solver(format!("valve reference check at {current} A, Q = {q:e} m³/s"), e))
                })
                .collect::<Result<Vec<f64>>>()?;
            let coarse: Vec<f64> = ends.iter().map(|&k| reference[k]).collect();
            reference_check = Some(ReferenceCheck {
                current_a: current,
                duct_dofs: duct.dofs(),
                fine_duct_dofs: fine.dofs(),
                flow_rates_m3_s: ends.iter().map(|&k| cfg.flow_rates[k]).collect(),
                relative_difference: coarse.iter().zip(&fine_dp).map(|(c, f)| (c - f).abs() / f).collect(),
                pressure_drop_pa: coarse,
                fine_pressure_drop_pa: fine_dp,
            });
            timing.reference_check_s = tc.elapsed().as_secs_f64();
        }
        for m in &mut models {
            m.relative_error = m.pressure_drop_pa.iter().zip(&reference).map(|(d, r)| (d - r).abs() / r.abs()).collect();
        }
        let choice = choose(&models, nq, cfg.tolerance);
        let (c_poles, c_thin) = (ladder::fit_quadratic(&inputs[0].1.tau), ladder::fit_quadratic(&inputs[1].1.tau));
        results.push(CurrentResult {
            current_a: current,
            b_centre_t: b_centre,
            tau0_centre_pa: tau0_centre,
            gap_b,
            across_b,
            quadratic_poles: c_poles,
            quadratic_thin: c_thin,
            b_mean_section_t: b_mean_section,
            tau0_mean_section_pa: tau_mean,
            newton_iterations: sol.info.iterations,
            field_wall_s: wall,
            models,
            choice,
            section_b,
            section_tau,
            duct_b: qp_b,
            curves,
            at_data: data_q.iter().enumerate().map(|(k, &q)| (q, data_dp.iter().map(|d| d[k]).collect())).collect(),
            slit_inputs: inputs,
        });
    }
    progress("done", currents.len(), currents.len());
    timing.total_s = t0.elapsed().as_secs_f64();
    Ok(ValveRun {
        scene: scene.path.display().to_string(),
        fluid: law.source(),
        viscosity_pa_s: cfg.viscosity,
        length_m: length,
        channel,
        field_dofs: field.problem.dofs(),
        duct_dofs: duct.dofs(),
        flow_rates_m3_s: cfg.flow_rates.clone(),
        tolerance: cfg.tolerance,
        target_current_a: target_current,
        channel_mu_r_at_target: channel_mu_r(scene, &cfg.channel_group, cfg.target_b),
        currents: results,
        timing,
        reference_check,
        duct_mesh: dmesh,
    })
}

fn empty_info() -> crate::field::FieldInfo {
    crate::field::FieldInfo {
        method: crate::field::Method::Newton,
        iterations: 0,
        residuals: vec![0.0],
        halvings: 0,
        factorisations: 0,
        inner_iterations: 0,
        converged: true,
    }
}

/// Area mean of a quadrature-point field over the duct section.
pub(crate) fn section_mean(duct: &Duct, values: &[f64]) -> f64 {
    let w = duct.quadrature_weights();
    let total: f64 = w.iter().sum();
    values.iter().zip(w).map(|(v, w)| v * w).sum::<f64>() / total
}

/// Per flow rate, the first model up the ladder — (a) to (f), the order of what each needs
/// from the field and of measured cost — whose error is within `tol`; of the two slit readings
/// of one rung the one with the smaller error. The reference always qualifies.
fn choose(models: &[ModelResult], nq: usize, tol: f64) -> Vec<String> {
    let rung = |m: Model| match m {
        Model::SlitCentre(_) => 0,
        Model::SlitMean(_) => 1,
        Model::SlitQuadratic(_) => 2,
        Model::SlitExact(_) => 3,
        Model::DuctUniform => 4,
        Model::DuctField => 5,
    };
    (0..nq)
        .map(|k| {
            let mut order: Vec<&ModelResult> = models.iter().collect();
            order.sort_by(|a, b| rung(a.kind).cmp(&rung(b.kind)).then(a.relative_error[k].total_cmp(&b.relative_error[k])));
            order
                .iter()
                .find(|m| m.kind == Model::DuctField || m.relative_error[k] <= tol)
                .map(|m| m.model.clone())
                .expect("the reference qualifies")
        })
        .collect()
}

/// The current that gives |B| = `target` at `p`: secant iteration on the increasing B(I)
/// from the linear estimate at the scene's own current, to 1e-6 relative.
fn current_for(f: &mut FieldStage, p: [f64; 2], target: f64) -> Result<f64> {
    if !(target.is_finite() && target > 0.0) {
        return Err(Error::invalid("valve.target_b", format!("must be a positive number of tesla, got {target}")));
    }
    let b_of = |f: &mut FieldStage, i: f64| -> Result<f64> {
        let (s, _) = f.solve(i)?;
        f.b_at(&s.a, p)
    };
    let (mut i0, mut b0) = (0.0, 0.0);
    let mut i1 = f.imax;
    let mut b1 = b_of(f, i1)?;
    if !(b1 > 0.0) {
        return Err(Error::input(&f.scene.path, "the coil gives no flux density at the channel centre"));
    }
    for _ in 0..30 {
        if (b1 - target).abs() <= 1e-6 * target {
            return Ok(i1);
        }
        let slope = (b1 - b0) / (i1 - i0);
        let next = (i1 + (target - b1) / slope).max(0.5 * i1);
        (i0, b0) = (i1, b1);
        i1 = next;
        b1 = b_of(f, i1)?;
    }
    Err(Error::solver(
        "valve",
        crate::error::SearchFailed(format!(
            "no current found that gives {target} T at the channel centre (last {i1} A gave {b1} T): the circuit saturates below it"
        )),
    ))
}
