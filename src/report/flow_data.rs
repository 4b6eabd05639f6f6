//! What the flow page shows, computed: [`flow_data`] runs the slit and duct solvers on the
//! paper's valve channel and returns a [`FlowData`], which `flow_page` draws without solving
//! anything.

use super::Curve;
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, PicardParams, Viscous, rectangle_arrest_gradient, solve_regularised};
use crate::flow::fluid::{CarlsonJolly, YieldLaw};
use crate::flow::rheology::{BiViscous, Papanastasiou};
use crate::flow::slit::{Slit, YieldProfile, Zone};
use crate::mesh::{Mesh, ReadOptions, read_msh};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// The valve channel: 1 mm gap (along the field), 3 mm wide, 20 mm active length; MRF-132DG
/// off-state viscosity 0.112 Pa·s (LORD datasheet, 40 °C).
const GAP: f64 = 1e-3;
const WIDTH: f64 = 3e-3;
const LENGTH: f64 = 20e-3;
const MU: f64 = 0.112;

/// Everything the flow page shows, section by section.
#[derive(Clone, Debug, Serialize)]
pub struct FlowData {
    /// The channel: gap along the field, width, active length (m), plastic viscosity (Pa·s).
    pub gap_m: f64,
    pub width_m: f64,
    pub length_m: f64,
    pub viscosity_pa_s: f64,
    /// Where the fluid law τ0(B) comes from.
    pub law: String,
    pub ladder: Ladder,
    pub profiles: Profiles,
    pub duct_map: DuctMap,
    pub regularisation: Regularisation,
    /// ALG2 iterations to 1e-6 on `gmsh/duct_square.msh` against τ0/τ0,c: (ratio, iterations).
    pub arrest: Curve,
    /// The duct's error in Q against wall time, per order and mesh.
    pub cost: Vec<CostRun>,
    /// The exact methods' error in Q against time, far from arrest and near it.
    pub races: Vec<super::flow_race::Race>,
}

/// Δp(Q) of every model: the Newtonian slit and, per flux density, the rest.
#[derive(Clone, Debug, Serialize)]
pub struct Ladder {
    /// (Q, Δp) of the Newtonian slit.
    pub newtonian: Curve,
    pub fields: Vec<LadderField>,
}

/// The models at one flux density B at the poles, (Q, Δp) each.
#[derive(Clone, Debug, Serialize)]
pub struct LadderField {
    pub b_t: f64,
    pub tau0_pa: f64,
    /// The slit's Δp at which flow starts.
    pub onset_pa: f64,
    pub buckingham: Curve,
    /// The modified model with an illustrative field across the gap (B at the mid-plane 10 %
    /// below B at the poles, quadratic in s): τ0 quadratic, and τ0(B(s)) as a table.
    pub quadratic: Curve,
    pub profile: Curve,
    /// ALG2 on the 3 × 1 mm section (P2, h = H/8), Δp swept from the slit's onset.
    pub duct: Curve,
}

/// Velocity across the gap at one Δp and B, per yield profile.
#[derive(Clone, Debug, Serialize)]
pub struct Profiles {
    pub b_t: f64,
    pub dp_pa: f64,
    pub profiles: Vec<Profile>,
}

/// One velocity profile u(s), and its unyielded points (plug or stagnant).
#[derive(Clone, Debug, Serialize)]
pub struct Profile {
    pub name: String,
    pub velocity: Curve,
    pub unyielded: Curve,
}

/// ALG2 on the duct at yield number 0.2, P1, per element of the structured mesh of
/// `cells` (across the width, across the gap) on the channel's section.
#[derive(Clone, Debug, Serialize)]
pub struct DuctMap {
    pub cells: (usize, usize),
    /// Mean axial velocity per element, m/s.
    pub velocity: Vec<f64>,
    /// 1 where the element's fluid is unyielded, 0 where it is sheared.
    pub unyielded: Vec<f64>,
    pub flow_rate_m3_s: f64,
    pub unyielded_fraction: f64,
    pub iterations: usize,
    pub residual: f64,
}

/// The regularised models against ALG2: relative error in Q and Picard iterations against
/// the regularisation parameter.
#[derive(Clone, Debug, Serialize)]
pub struct Regularisation {
    pub papanastasiou_error: Curve,
    pub papanastasiou_iterations: Curve,
    pub biviscous_error: Curve,
    pub biviscous_iterations: Curve,
}

/// One duct solve of the cost-against-accuracy sweep.
#[derive(Clone, Debug, Serialize)]
pub struct CostRun {
    pub order: Order,
    /// h = H/n.
    pub n: usize,
    pub dofs: usize,
    /// Mesh and solve, s.
    pub wall_s: f64,
    /// Relative error in Q against the P2 h = H/48 solution.
    pub error: f64,
}

fn duct_err(e: crate::flow::duct::DuctError) -> Error {
    Error::External(e.to_string())
}

/// Runs the flow page's solves on the paper's channel (`root` holds `gmsh/duct_square.msh`).
pub fn flow_data(root: &Path) -> Result<FlowData> {
    let law = CarlsonJolly::MRF_132DG;
    let slit = Slit { gap: GAP, width: WIDTH, length: LENGTH, viscosity: MU };
    let g = 1e7;
    let tau = 0.2 * g * GAP;
    Ok(FlowData {
        gap_m: GAP,
        width_m: WIDTH,
        length_m: LENGTH,
        viscosity_pa_s: MU,
        law: law.source(),
        ladder: ladder(&law, &slit)?,
        profiles: profiles(&law, &slit)?,
        duct_map: duct_map(g, tau)?,
        regularisation: regularisation(g, tau)?,
        arrest: arrest(root)?,
        cost: cost(g, tau)?,
        races: super::flow_race::races(MU)?,
    })
}

fn ladder(law: &CarlsonJolly, slit: &Slit) -> Result<Ladder> {
    let qmax = 2.5e-5;
    let qs: Vec<f64> = (0..=50).map(|k| qmax * k as f64 / 50.0).collect();
    let curve = |p: &YieldProfile, qs: &mut dyn Iterator<Item = &f64>| -> Curve {
        qs.map(|&q| (q, slit.pressure_drop(p, q).unwrap_or(f64::NAN))).collect()
    };
    let newtonian = curve(&YieldProfile::constant(0.0), &mut qs.iter());
    let mut fields = Vec::new();
    for b in [0.2, 0.4, 0.6] {
        let tau = law.yield_stress(b);
        let buck = YieldProfile::constant(tau);
        let bc = 0.9 * b;
        let quad = YieldProfile::quadratic(law.yield_stress(bc), tau, GAP);
        let pts: Vec<(f64, f64)> = (0..=20)
            .map(|k| {
                let s = 0.5 * GAP * k as f64 / 20.0;
                (s, law.yield_stress(bc + (b - bc) * (2.0 * s / GAP).powi(2)))
            })
            .collect();
        let prof = YieldProfile::table(&pts).map_err(Error::Usage)?;
        // the duct: ALG2 on the 3 × 1 mm section (P2, h = H/8), Δp swept
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 24, 8);
        let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
        let onset = slit.onset_pressure_drop(&buck);
        let top = slit.pressure_drop(&buck, qmax)?;
        let mut duct = Vec::new();
        let mut last = None;
        for k in 0..=8 {
            let dp = onset + (1.15 * top - onset) * k as f64 / 8.0;
            let s = d.solve_alg2(dp / LENGTH, &Alg2Params::default(), last.as_ref()).map_err(duct_err)?;
            duct.push((s.flow_rate, dp));
            last = Some(s);
        }
        fields.push(LadderField {
            b_t: b,
            tau0_pa: tau,
            onset_pa: onset,
            buckingham: curve(&buck, &mut qs.iter()),
            quadratic: curve(&quad, &mut qs.iter()),
            profile: curve(&prof, &mut qs.iter().step_by(2)),
            duct,
        });
    }
    Ok(Ladder { newtonian, fields })
}

fn profiles(law: &CarlsonJolly, slit: &Slit) -> Result<Profiles> {
    let b = 0.4;
    let tau = law.yield_stress(b);
    let dp = slit.pressure_drop(&YieldProfile::constant(tau), 1e-5)?;
    let profiles = [
        ("Buckingham", YieldProfile::constant(tau)),
        ("modified, quadratic τ0", YieldProfile::quadratic(law.yield_stress(0.9 * b), tau, GAP)),
        ("modified, soft core, stiff walls (τw = 5 τc)", YieldProfile::quadratic(0.3 * tau, 1.5 * tau, GAP)),
    ]
    .into_iter()
    .map(|(name, p)| {
        let prof = slit.velocity_profile(&p, dp, 201);
        Profile {
            name: name.into(),
            velocity: prof.iter().map(|p| (p.s_m, p.u_m_s)).collect(),
            unyielded: prof.iter().filter(|p| p.zone != Zone::Yielded).map(|p| (p.s_m, p.u_m_s)).collect(),
        }
    })
    .collect();
    Ok(Profiles { b_t: b, dp_pa: dp, profiles })
}

fn duct_map(g: f64, tau: f64) -> Result<DuctMap> {
    let cells = (96, 32);
    let mesh = Mesh::mirrored_rectangle(WIDTH, GAP, cells.0, cells.1);
    let d = Duct::new(&mesh, Order::P1, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
    let s = d.solve_alg2(g, &Alg2Params::default(), None).map_err(duct_err)?;
    let tri = mesh.triangles().map_err(Error::Usage)?;
    let velocity: Vec<f64> =
        (0..tri.len()).map(|e| d.space.element_dofs(e).iter().map(|&k| s.u[k as usize]).sum::<f64>() / 3.0).collect();
    Ok(DuctMap {
        cells,
        velocity,
        unyielded: s.unyielded.iter().map(|&x| if x { 1.0 } else { 0.0 }).collect(),
        flow_rate_m3_s: s.flow_rate,
        unyielded_fraction: s.unyielded_fraction,
        iterations: s.info.iterations,
        residual: s.info.residual,
    })
}

impl FlowData {
    /// The mesh [`DuctMap`]'s values are on (a mirrored structured mesh, described by its cells).
    pub fn duct_map_mesh(&self) -> Mesh {
        Mesh::mirrored_rectangle(self.width_m, self.gap_m, self.duct_map.cells.0, self.duct_map.cells.1)
    }
}

fn regularisation(g: f64, tau: f64) -> Result<Regularisation> {
    let mesh = Mesh::structured_rectangle(WIDTH, GAP, 24, 8);
    let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
    let exact = d.solve_alg2(g, &Alg2Params { tolerance: 1e-8, ..Default::default() }, None).map_err(duct_err)?.flow_rate;
    let (mut pe, mut pi, mut be, mut bi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let shear = g * GAP / (2.0 * MU); // the Newtonian wall shear rate of the slit, 1/s
    for k in 0..9 {
        let mg = 10f64.powf(-0.5 + 0.5 * k as f64); // m·γ̇ scale
        let law = Papanastasiou { viscosity: MU, yield_stress: tau, m: mg / shear };
        if let Ok(s) = solve_regularised(&d, &law, g, &PicardParams::default()) {
            pe.push((mg, (s.flow_rate - exact).abs() / exact));
            pi.push((mg, s.info.iterations as f64));
        }
        let law = BiViscous { viscosity: MU, yield_stress: tau, ratio: mg.max(1.5) * 10.0 };
        if let Ok(s) = solve_regularised(&d, &law, g, &PicardParams::default()) {
            be.push((mg.max(1.5) * 10.0, (s.flow_rate - exact).abs() / exact));
            bi.push((mg.max(1.5) * 10.0, s.info.iterations as f64));
        }
    }
    Ok(Regularisation { papanastasiou_error: pe, papanastasiou_iterations: pi, biviscous_error: be, biviscous_iterations: bi })
}

fn arrest(root: &Path) -> Result<Curve> {
    let sq = read_msh(&root.join("gmsh/duct_square.msh"), ReadOptions::default())?;
    let gc = rectangle_arrest_gradient(1e-3, 1e-3, 1.0);
    let mut it = Vec::new();
    for f in [0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 1.0, 1.05, 1.2] {
        let d = Duct::new(&sq, Order::P1, Viscous::Bingham { viscosity: MU }, move |_, _| f).map_err(duct_err)?;
        let n = match d.solve_alg2(gc, &Alg2Params { tolerance: 1e-6, ..Default::default() }, None) {
            Ok(s) => s.info.iterations,
            Err(crate::flow::duct::DuctError::NotConverged { info, .. }) => info.iterations,
            Err(e) => return Err(duct_err(e)),
        };
        it.push((f, n as f64));
    }
    Ok(it)
}

fn cost(g: f64, tau: f64) -> Result<Vec<CostRun>> {
    let mut refined = f64::NAN;
    let mut runs = Vec::new();
    for (order, n) in [
        (Order::P2, 48usize),
        (Order::P1, 8),
        (Order::P1, 16),
        (Order::P1, 32),
        (Order::P1, 64),
        (Order::P2, 4),
        (Order::P2, 8),
        (Order::P2, 16),
        (Order::P2, 32),
    ] {
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 3 * n, n);
        let t = Instant::now();
        let d = Duct::new(&mesh, order, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
        let tol = if refined.is_nan() { 1e-7 } else { 1e-6 };
        let s = d.solve_alg2(g, &Alg2Params { tolerance: tol, ..Default::default() }, None).map_err(duct_err)?;
        let wall_s = t.elapsed().as_secs_f64();
        if refined.is_nan() {
            refined = s.flow_rate;
            continue;
        }
        runs.push(CostRun { order, n, dofs: d.dofs(), wall_s, error: (s.flow_rate - refined).abs() / refined });
    }
    Ok(runs)
}
