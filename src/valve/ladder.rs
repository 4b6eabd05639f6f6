//! The model ladder of the valve: Δp(Q) from the field across the channel, cheapest first.
//!
//! The channel is a w_x × h_y rectangle in the field model's plane (the planar field model
//! is the channel's cross-section; the flow runs along the depth, over the active length L).
//! Two slit readings of it exist, and both are shown:
//!
//! * **poles**: the gap h is the pole-to-pole extent (along B, h_y = 3 mm for the paper's
//!   valve), the plates are the pole faces and the width is w_x (1 mm): the reading of the
//!   paper's Fig. 7 and 8, where τ0 varies across the gap with B;
//! * **thin**: the gap is the narrow extent (w_x = 1 mm) between the aluminium side plates,
//!   width h_y (3 mm): the usual parallel-plate assumption h ≪ w, with τ0 taken across x at
//!   the mid-plane between the poles.
//!
//! For each reading: (a) constant τ0 at the gap-centre B, (b) constant τ0 at the gap-mean B,
//! (c) the paper's modified Buckingham, τ0 = c0 + c2 s² fitted by least squares to the τ0
//! profile across the gap, (d) the exact profile (piecewise linear through the sampled τ0).
//! Then the cross-section models on the w_x × h_y duct (the interior point at each set flow rate,
//! [`crate::flow::duct`]):
//! (e) uniform τ0 (the area mean of τ0 over the section), (f) τ0(x, y) from the field at
//! every quadrature point — the most complete model, the reference of the others.

use crate::error::{Error, Result};
use crate::flow::slit::{Slit, YieldProfile};
use serde::Serialize;

/// Which channel dimension a slit model takes as its gap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reading {
    /// Gap = pole-to-pole extent (along B).
    Poles,
    /// Gap = the narrow extent across B.
    Thin,
}

impl Reading {
    pub const ALL: [Reading; 2] = [Reading::Poles, Reading::Thin];
    pub fn name(self) -> &'static str {
        match self {
            Reading::Poles => "poles",
            Reading::Thin => "thin",
        }
    }
}

/// One rung of the ladder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// (a) slit, constant τ0 at the gap-centre B.
    SlitCentre(Reading),
    /// (b) slit, constant τ0 at the gap-mean B.
    SlitMean(Reading),
    /// (c) slit, τ0 quadratic across the gap fitted to the profile (the paper's model).
    SlitQuadratic(Reading),
    /// (d) slit, the sampled τ0 profile (piecewise linear).
    SlitExact(Reading),
    /// (e) duct cross-section, uniform τ0 (area mean).
    DuctUniform,
    /// (f) duct cross-section, τ0(x, y) from the field.
    DuctField,
}

impl Model {
    /// The ladder in the order of the issue, both slit readings for (a)–(d).
    pub fn ladder() -> Vec<Model> {
        let mut v = Vec::new();
        for r in Reading::ALL {
            v.extend([Model::SlitCentre(r), Model::SlitMean(r), Model::SlitQuadratic(r), Model::SlitExact(r)]);
        }
        v.extend([Model::DuctUniform, Model::DuctField]);
        v
    }

    /// Short id used in tables, JSON and CSV: `a-poles`, …, `e-duct`, `f-duct-field`.
    pub fn id(self) -> String {
        match self {
            Model::SlitCentre(r) => format!("a-{}", r.name()),
            Model::SlitMean(r) => format!("b-{}", r.name()),
            Model::SlitQuadratic(r) => format!("c-{}", r.name()),
            Model::SlitExact(r) => format!("d-{}", r.name()),
            Model::DuctUniform => "e-duct".into(),
            Model::DuctField => "f-duct-field".into(),
        }
    }

    /// What the model is, in words (short: chart legends).
    pub fn label(self) -> String {
        let gap = |r: Reading| match r {
            Reading::Poles => "gap pole to pole",
            Reading::Thin => "gap thin side",
        };
        match self {
            Model::SlitCentre(r) => format!("(a) slit, τ0(B centre), {}", gap(r)),
            Model::SlitMean(r) => format!("(b) slit, τ0(B mean), {}", gap(r)),
            Model::SlitQuadratic(r) => format!("(c) slit, quadratic τ0, {}", gap(r)),
            Model::SlitExact(r) => format!("(d) slit, exact τ0(s), {}", gap(r)),
            Model::DuctUniform => "(e) duct, uniform τ0".into(),
            Model::DuctField => "(f) duct, τ0(x, y)".into(),
        }
    }

    pub fn reading(self) -> Option<Reading> {
        match self {
            Model::SlitCentre(r) | Model::SlitMean(r) | Model::SlitQuadratic(r) | Model::SlitExact(r) => Some(r),
            Model::DuctUniform | Model::DuctField => None,
        }
    }

    pub fn is_duct(self) -> bool {
        self.reading().is_none()
    }
}

/// Least-squares fit τ0(s) ≈ c0 + c2 s² to samples (s, τ0): returns (c0, c2).
///
/// Normal equations of the two-parameter linear model in the basis (1, s²).
pub fn fit_quadratic(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (mut s2, mut s4, mut t, mut ts2) = (0.0, 0.0, 0.0, 0.0);
    for &(s, tau) in points {
        let q = s * s;
        s2 += q;
        s4 += q * q;
        t += tau;
        ts2 += tau * q;
    }
    let det = n * s4 - s2 * s2;
    if det.abs() <= f64::EPSILON * n * s4 {
        return (t / n, 0.0);
    }
    ((t * s4 - s2 * ts2) / det, (n * ts2 - s2 * t) / det)
}

/// Mean of y over x by the trapezoid rule (x increasing).
pub fn trapezoid_mean(points: &[(f64, f64)]) -> f64 {
    if points.len() < 2 {
        return points.first().map_or(0.0, |p| p.1);
    }
    let span = points[points.len() - 1].0 - points[0].0;
    let area: f64 = points.windows(2).map(|w| 0.5 * (w[1].0 - w[0].0) * (w[0].1 + w[1].1)).sum();
    area / span
}

/// The slit profile a slit model uses, from the |B| samples (s from the mid-plane, T) and
/// τ0 samples across the half gap of its reading, with the yield law's τ0 at the centre B and
/// at the mean B. Returns the profile and the slit geometry.
#[derive(Clone, Debug)]
pub struct SlitInput {
    pub slit: Slit,
    /// (s, τ0) across the half gap, s from the mid-plane, Pa.
    pub tau: Vec<(f64, f64)>,
    /// τ0 at the gap-centre B and at the gap-mean B, Pa.
    pub tau_centre: f64,
    pub tau_mean_b: f64,
}

impl SlitInput {
    /// The yield profile of model `m` (a slit model of this reading); a duct model, or τ0
    /// samples that make no table, are an error naming the parameter.
    pub fn profile(&self, m: Model) -> Result<YieldProfile> {
        let h = self.slit.gap;
        match m {
            Model::SlitCentre(_) => Ok(YieldProfile::constant(self.tau_centre)),
            Model::SlitMean(_) => Ok(YieldProfile::constant(self.tau_mean_b)),
            Model::SlitQuadratic(_) => {
                let (c0, c2) = fit_quadratic(&self.tau);
                // a yield stress is ≥ 0: a fit that dips below zero at the centre or wall is
                // clamped there (it cannot happen for a τ0 that rises toward the poles)
                let centre = c0.max(0.0);
                let wall = (c0 + c2 * 0.25 * h * h).max(0.0);
                Ok(YieldProfile::quadratic(centre, wall, h))
            }
            Model::SlitExact(_) => YieldProfile::table(&self.tau)
                .map_err(|e| Error::invalid("slit_input.tau", format!("{}: the τ0 samples make no yield profile: {e}", m.id()))),
            Model::DuctUniform | Model::DuctField => Err(Error::invalid("model", format!("{} is not a slit model", m.id()))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_fit_is_exact_for_a_quadratic() {
        let pts: Vec<(f64, f64)> = (0..11).map(|k| k as f64 * 1e-4).map(|s| (s, 1.5e4 + 3e9 * s * s)).collect();
        let (c0, c2) = fit_quadratic(&pts);
        assert!((c0 - 1.5e4).abs() <= 1e-9 * 1.5e4, "{c0}");
        assert!((c2 - 3e9).abs() <= 1e-9 * 3e9, "{c2}");
    }

    #[test]
    fn trapezoid_mean_of_a_line() {
        let pts: Vec<(f64, f64)> = (0..5).map(|k| (k as f64, 2.0 + 3.0 * k as f64)).collect();
        assert!((trapezoid_mean(&pts) - 8.0).abs() < 1e-14);
    }

    #[test]
    fn ladder_ids_are_unique() {
        let ids: std::collections::BTreeSet<String> = Model::ladder().into_iter().map(Model::id).collect();
        assert_eq!(ids.len(), 10);
    }
}
