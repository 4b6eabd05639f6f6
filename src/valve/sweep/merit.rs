//! What a design map keeps of one design's valve run: per operating point the chosen model,
//! every model's Δp, error and cost, and the Bingham number; per design the designer's
//! figures of merit.
//!
//! **Bingham number** of an operating point: Bi = τ0·h / (μ·U) with h the gap (pole to pole,
//! along the field), U = Q / (w·h) the mean velocity through the w × h section, τ0 the area
//! mean of τ0 over the section (what rung (e) takes) and μ the plastic viscosity; so
//! Bi = τ0·w·h² / (μ·Q). Bi = 0 with no field.
//!
//! **Figures of merit**, at the *rated flow rate* (the largest of the run's flow rates) and by
//! the reference (f): Δp at zero field (the smallest current of the run where no current is
//! 0 A, said by `off_current_a`); the controllable range Δp(I_max) / Δp(I_off), I_max the
//! largest current run; and the current for a target Δp, linear between the currents run
//! on the Δp(I) curve (first crossing), or where the target lies below Δp(I_off) or above
//! Δp(I_max).

use crate::valve::ValveRun;
use crate::valve::ladder::Model;
use serde::{Deserialize, Serialize};

/// A solved design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solved {
    pub mesh_nodes: usize,
    pub mesh_triangles: usize,
    pub field_dofs: usize,
    pub duct_dofs: usize,
    pub viscosity_pa_s: f64,
    /// The current of the target B at the channel centre (the default current sweep), A.
    pub target_b_current_a: Option<f64>,
    pub currents: Vec<AtCurrent>,
    /// The reference's discretisation error: the largest relative change of (f) on the duct
    /// mesh twice as fine ([`crate::valve::ReferenceCheck`]).
    pub reference_error: Option<f64>,
    pub merit: Merit,
    /// The valve run's wall time, s.
    pub valve_s: f64,
}

/// One current of a design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AtCurrent {
    pub current_a: f64,
    pub b_centre_t: f64,
    /// Area mean of τ0 over the section, Pa.
    pub tau0_mean_pa: f64,
    /// Per flow rate (module doc).
    pub bingham: Vec<f64>,
    pub models: Vec<ModelAt>,
    /// Per flow rate, the first model up the ladder within the tolerance of (f).
    pub choice: Vec<String>,
}

/// One model at one current: Δp and its error against (f) per flow rate, its cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelAt {
    pub model: String,
    pub pressure_drop_pa: Vec<f64>,
    pub relative_error: Vec<f64>,
    /// Wall time per operating point on one core, s.
    pub cost_s: f64,
}

/// The figures of merit (module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Merit {
    pub rated_flow_rate_m3_s: f64,
    /// The current Δp_off is taken at: 0 A where the run has it.
    pub off_current_a: f64,
    pub dp_off_pa: f64,
    pub max_current_a: f64,
    pub dp_max_pa: f64,
    /// Δp(I_max) / Δp(I_off).
    pub range: f64,
    pub target_dp_pa: f64,
    pub target: Target,
}

/// The current for the target Δp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// Reached at this current, A.
    Reached(f64),
    /// Δp at the smallest current run is above the target already.
    BelowOff,
    /// Δp at the largest current run is below the target.
    OutOfReach,
}

impl Target {
    /// In words, for tables: the current, or why there is none.
    pub fn describe(self) -> String {
        match self {
            Target::Reached(i) => format!("{i:.3} A"),
            Target::BelowOff => "below Δp at zero field".into(),
            Target::OutOfReach => "out of reach".into(),
        }
    }
}

/// What the map keeps of a design's run (`mesh_nodes`, `mesh_triangles`: its field mesh).
pub fn solved(run: &ValveRun, mesh_nodes: usize, mesh_triangles: usize, target_dp_pa: f64) -> Solved {
    let (h, w) = (run.channel.height(), run.channel.width());
    let currents = run
        .currents
        .iter()
        .map(|r| AtCurrent {
            current_a: r.current_a,
            b_centre_t: r.b_centre_t,
            tau0_mean_pa: r.tau0_mean_section_pa,
            bingham: run.flow_rates_m3_s.iter().map(|&q| bingham(r.tau0_mean_section_pa, w, h, run.viscosity_pa_s, q)).collect(),
            models: r
                .models
                .iter()
                .map(|m| ModelAt {
                    model: m.model.clone(),
                    pressure_drop_pa: m.pressure_drop_pa.clone(),
                    relative_error: m.relative_error.clone(),
                    cost_s: m.cost_s,
                })
                .collect(),
            choice: r.choice.clone(),
        })
        .collect::<Vec<_>>();
    let merit = merit(run, target_dp_pa);
    Solved {
        mesh_nodes,
        mesh_triangles,
        field_dofs: run.field_dofs,
        duct_dofs: run.duct_dofs,
        viscosity_pa_s: run.viscosity_pa_s,
        target_b_current_a: run.target_current_a,
        currents,
        reference_error: run.reference_check.as_ref().map(|c| c.relative_difference.iter().copied().fold(0.0, f64::max)),
        merit,
        valve_s: run.timing.total_s,
    }
}

/// Bi = τ0·w·h² / (μ·Q) (module doc).
pub fn bingham(tau0: f64, width: f64, gap: f64, viscosity: f64, q: f64) -> f64 {
    tau0 * width * gap * gap / (viscosity * q)
}

/// The figures of merit of a run (module doc).
fn merit(run: &ValveRun, target_dp_pa: f64) -> Merit {
    let k = run.flow_rates_m3_s.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(k, _)| k);
    let id = Model::DuctField.id();
    // Δp(I) of the reference at the rated flow rate, by increasing current (the run's order)
    let curve: Vec<(f64, f64)> = run
        .currents
        .iter()
        .map(|r| (r.current_a, r.models.iter().find(|m| m.model == id).map_or(f64::NAN, |m| m.pressure_drop_pa[k])))
        .collect();
    let (off, max) = (curve[0], curve[curve.len() - 1]);
    Merit {
        rated_flow_rate_m3_s: run.flow_rates_m3_s[k],
        off_current_a: off.0,
        dp_off_pa: off.1,
        max_current_a: max.0,
        dp_max_pa: max.1,
        range: max.1 / off.1,
        target_dp_pa,
        target: current_for(&curve, target_dp_pa),
    }
}

/// The current at which the piecewise-linear Δp(I) through `curve` (by increasing current)
/// first reaches `target`.
pub fn current_for(curve: &[(f64, f64)], target: f64) -> Target {
    match curve.first() {
        Some(&(_, dp)) if dp > target => return Target::BelowOff,
        Some(&(i, dp)) if dp == target => return Target::Reached(i),
        _ => {}
    }
    for w in curve.windows(2) {
        let ((i0, p0), (i1, p1)) = (w[0], w[1]);
        if p0 < target && p1 >= target {
            return Target::Reached(i0 + (target - p0) / (p1 - p0) * (i1 - i0));
        }
    }
    Target::OutOfReach
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_current_is_interpolated_on_the_first_crossing_or_said_to_be_out_of_range() {
        let curve = [(0.0, 1.0), (1.0, 3.0), (2.0, 2.0), (3.0, 5.0)];
        assert_eq!(current_for(&curve, 2.0), Target::Reached(0.5));
        assert_eq!(current_for(&curve, 4.0), Target::Reached(2.0 + 2.0 / 3.0));
        assert_eq!(current_for(&curve, 1.0), Target::Reached(0.0));
        assert_eq!(current_for(&curve, 0.5), Target::BelowOff);
        assert_eq!(current_for(&curve, 6.0), Target::OutOfReach);
    }

    #[test]
    fn the_bingham_number_is_the_yield_stress_over_the_viscous_stress_of_the_mean_velocity() {
        // τ0 h / (μ U), U = Q / (w h): 1 kPa, 1 mm gap, 10 mm wide, 0.1 Pa·s, 1e-5 m³/s → U = 1 m/s
        let bi = bingham(1e3, 10e-3, 1e-3, 0.1, 1e-5);
        assert!((bi - 1e3 * 1e-3 / (0.1 * 1.0)).abs() <= 4.0 * f64::EPSILON * bi, "{bi}");
    }
}
