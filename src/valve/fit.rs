//! Models against measured points, and calibration of the off-state viscosity and a scale on
//! τ0(B).
//!
//! Errors: for every measured point (I, Q, Δp_m) and model, e = (Δp_model(I, Q) − Δp_m)/Δp_m;
//! per model the RMS and the largest |e| over the set (points with Δp_m = 0 have no relative
//! error and are counted apart).
//!
//! Calibration (`--fit viscosity,yield-scale`) of one slit model (default the paper's, c-poles):
//! weighted least squares over the parameters p = (ln μ, ln k) — μ the plastic viscosity, k the
//! factor on τ0(B) — of r_i = (Δp_model(I_i, Q_i; μ, k) − Δp_i)/σ_i with σ_i the point's stated
//! uncertainty, or Δp_i (relative) without one; Gauss–Newton with a forward-difference
//! Jacobian and step halving. Standard errors from the covariance s²(JᵀJ)⁻¹,
//! s² = Σr²/(n − p), mapped to μ and k by the delta method (se(μ) = μ·se(ln μ)). The fit
//! uses the currents of even rank (sorted), the others are held out and their errors reported
//! apart; with one current only, every other point is held out.

use super::ValveRun;
use super::data::DataSet;
use super::ladder::{Model, SlitInput};
use crate::error::{Error, Result};
use serde::Serialize;

/// A calibrated parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitParam {
    Viscosity,
    YieldScale,
}

impl FitParam {
    /// The parameter's name for a reader (the same as its `--fit` value).
    pub fn label(self) -> &'static str {
        match self {
            FitParam::Viscosity => "viscosity",
            FitParam::YieldScale => "yield-stress scale",
        }
    }

    pub fn parse(s: &str) -> Result<FitParam> {
        match s {
            "viscosity" => Ok(FitParam::Viscosity),
            "yield-scale" => Ok(FitParam::YieldScale),
            other => {
                Err(Error::invalid("fit.params", format!("{other}: expected viscosity, yield-scale or both (comma separated)")))
            }
        }
    }
}

/// One model's errors against one data set.
#[derive(Clone, Debug, Serialize)]
pub struct ModelErrors {
    pub model: String,
    pub rms_relative: f64,
    pub max_relative: f64,
    pub points: usize,
}

/// Every model against one data set.
#[derive(Clone, Debug, Serialize)]
pub struct DataErrors {
    pub path: String,
    pub source: String,
    pub points: usize,
    /// Points with Δp = 0 (no relative error).
    pub zero_points: usize,
    pub models: Vec<ModelErrors>,
}

/// Δp of every model (ladder order) at a measured point of the run.
fn model_values(run: &ValveRun, current: f64, q: f64) -> Result<&[f64]> {
    let r = run.at_current(current).ok_or_else(|| {
        Error::invalid("fit.data", format!("the run has no field solution at the measured current {current} A"))
    })?;
    r.at_data.iter().find(|(dq, _)| *dq == q).map(|(_, v)| v.as_slice()).ok_or_else(|| {
        Error::invalid("fit.data", format!("the run has no model evaluation at the measured point {current} A, {q} m³/s"))
    })
}

pub fn data_errors(run: &ValveRun, data: &DataSet) -> Result<DataErrors> {
    let ladder = Model::ladder();
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); ladder.len()];
    let mut zero = 0;
    for p in &data.points {
        if p.pressure_drop_pa == 0.0 {
            zero += 1;
            continue;
        }
        let v = model_values(run, p.current_a, p.flow_rate_m3_s)?;
        for (k, dp) in v.iter().enumerate() {
            let e = (dp - p.pressure_drop_pa) / p.pressure_drop_pa;
            sums[k].0 += e * e;
            sums[k].1 = sums[k].1.max(e.abs());
            sums[k].2 += 1;
        }
    }
    Ok(DataErrors {
        path: data.path.display().to_string(),
        source: data.source.clone(),
        points: data.points.len(),
        zero_points: zero,
        models: ladder
            .iter()
            .zip(&sums)
            .map(|(m, s)| ModelErrors {
                model: m.id(),
                rms_relative: if s.2 > 0 { (s.0 / s.2 as f64).sqrt() } else { f64::NAN },
                max_relative: s.1,
                points: s.2,
            })
            .collect(),
    })
}

/// A fitted value with its standard error.
#[derive(Clone, Debug, Serialize)]
pub struct Fitted {
    pub parameter: FitParam,
    pub value: f64,
    pub standard_error: f64,
    pub unit: &'static str,
}

/// The calibration and its fitted / held-out errors.
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    pub model: String,
    pub fitted: Vec<Fitted>,
    pub fit_currents_a: Vec<f64>,
    pub test_currents_a: Vec<f64>,
    pub fit_points: usize,
    pub test_points: usize,
    /// RMS relative error on the fitted points before and after calibration.
    pub fit_rms_before: f64,
    pub fit_rms_after: f64,
    /// The same on the held-out points.
    pub test_rms_before: f64,
    pub test_rms_after: f64,
    pub iterations: usize,
}

/// A measured point with what the model needs.
struct Obs<'a> {
    input: &'a SlitInput,
    q: f64,
    dp: f64,
    sigma: f64,
}

/// Δp (Pa) of slit model `m` at Q (m³/s) with viscosity μ (Pa·s) and τ0 scaled by k.
pub fn slit_pressure_drop(m: Model, input: &SlitInput, mu: f64, k: f64, q: f64) -> Result<f64> {
    let mut s = input.clone();
    s.slit.viscosity = mu;
    s.tau.iter_mut().for_each(|p| p.1 *= k);
    s.tau_centre *= k;
    s.tau_mean_b *= k;
    let profile = s.profile(m)?;
    s.slit.pressure_drop(&profile, q)
}

fn rms(m: Model, obs: &[Obs], mu: f64, k: f64) -> Result<f64> {
    if obs.is_empty() {
        return Ok(f64::NAN);
    }
    let mut sum = 0.0;
    for o in obs {
        let e = (slit_pressure_drop(m, o.input, mu, k, o.q)? - o.dp) / o.dp;
        sum += e * e;
    }
    Ok((sum / obs.len() as f64).sqrt())
}

/// Calibrates `model` (a slit model id, default c-poles) on `data` (module doc).
pub fn calibrate(run: &ValveRun, data: &[DataSet], params: &[FitParam], model: &str) -> Result<Calibration> {
    let m = Model::ladder()
        .into_iter()
        .find(|m| m.id() == model)
        .ok_or_else(|| Error::invalid("fit.model", format!("{model}: not a model id (a-poles … d-thin)")))?;
    let Some(reading) = m.reading() else {
        return Err(Error::invalid(
            "fit.model",
            format!("{model}: only the slit models are calibrated (a duct model costs a duct solve per point and iteration)"),
        ));
    };
    let mut currents: Vec<f64> = data.iter().flat_map(DataSet::currents).collect();
    currents.sort_by(f64::total_cmp);
    currents.dedup();
    let single = currents.len() < 2;
    let (mut fit, mut test) = (Vec::new(), Vec::new());
    let mut n_at = 0usize;
    for d in data {
        for p in d.points.iter().filter(|p| p.pressure_drop_pa > 0.0) {
            let r = run.at_current(p.current_a).ok_or_else(|| {
                Error::invalid("fit.data", format!("the run has no field solution at the measured current {} A", p.current_a))
            })?;
            let input = &r.slit_inputs.iter().find(|(rd, _)| *rd == reading).expect("both readings").1;
            let o = Obs {
                input,
                q: p.flow_rate_m3_s,
                dp: p.pressure_drop_pa,
                sigma: p.pressure_drop_uncertainty_pa.unwrap_or(p.pressure_drop_pa),
            };
            let rank = currents.iter().position(|&c| c == p.current_a).expect("listed");
            let held = if single { n_at % 2 == 1 } else { rank % 2 == 1 };
            n_at += 1;
            if held { test.push(o) } else { fit.push(o) }
        }
    }
    let np = params.len();
    if fit.len() <= np {
        return Err(Error::invalid(
            "fit.params",
            format!("{} points to fit {np} parameters; need more measured points", fit.len()),
        ));
    }
    let (mu0, k0) = (run.viscosity_pa_s, 1.0);
    let unpack = |p: &[f64]| -> (f64, f64) {
        let mut mu = mu0;
        let mut k = k0;
        for (j, par) in params.iter().enumerate() {
            match par {
                FitParam::Viscosity => mu = p[j].exp(),
                FitParam::YieldScale => k = p[j].exp(),
            }
        }
        (mu, k)
    };
    let residuals = |p: &[f64]| -> Result<Vec<f64>> {
        let (mu, k) = unpack(p);
        fit.iter().map(|o| Ok((slit_pressure_drop(m, o.input, mu, k, o.q)? - o.dp) / o.sigma)).collect()
    };
    let p0: Vec<f64> = params.iter().map(|par| if *par == FitParam::Viscosity { mu0.ln() } else { k0.ln() }).collect();
    let ls = least_squares(residuals, p0)?;
    let (p, iterations) = (ls.params.clone(), ls.iterations);
    let (mu, k) = unpack(&p);
    let fitted = params
        .iter()
        .enumerate()
        .map(|(j, par)| {
            let value = if *par == FitParam::Viscosity { mu } else { k };
            Fitted {
                parameter: *par,
                value,
                standard_error: value * ls.standard_errors[j],
                unit: if *par == FitParam::Viscosity { "Pa·s" } else { "1" },
            }
        })
        .collect();
    let split = |held: bool| -> Vec<f64> {
        if single {
            return currents.clone();
        }
        currents.iter().enumerate().filter(|(i, _)| (i % 2 == 1) == held).map(|(_, c)| *c).collect()
    };
    Ok(Calibration {
        model: m.id(),
        fitted,
        fit_currents_a: split(false),
        test_currents_a: split(true),
        fit_points: fit.len(),
        test_points: test.len(),
        fit_rms_before: rms(m, &fit, mu0, k0)?,
        fit_rms_after: rms(m, &fit, mu, k)?,
        test_rms_before: rms(m, &test, mu0, k0)?,
        test_rms_after: rms(m, &test, mu, k)?,
        iterations,
    })
}

/// A least-squares fit: the parameters, their standard errors (from s²(JᵀJ)⁻¹), the
/// Gauss–Newton iterations.
#[derive(Clone, Debug)]
pub struct LeastSquares {
    pub params: Vec<f64>,
    pub standard_errors: Vec<f64>,
    pub iterations: usize,
}

/// Minimises Σ r_i(p)² over p (one or two parameters) by Gauss–Newton from `p0`, with a
/// forward-difference Jacobian (step 1e-6) and step halving until the sum falls; stops when
/// the step is below 1e-10 or no halving helps. Standard errors from s²(JᵀJ)⁻¹ at the
/// optimum, s² = Σr²/(n − p).
pub fn least_squares(residuals: impl Fn(&[f64]) -> Result<Vec<f64>>, p0: Vec<f64>) -> Result<LeastSquares> {
    let np = p0.len();
    let start = p0.clone();
    let mut p = p0;
    let mut r = residuals(&p)?;
    let n = r.len();
    if n <= np {
        return Err(Error::invalid("fit.params", format!("{n} points to fit {np} parameters; need more measured points")));
    }
    let norm = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let jacobian = |p: &[f64], r: &[f64]| -> Result<Vec<Vec<f64>>> {
        (0..np)
            .map(|j| {
                let h = 1e-6;
                let mut pp = p.to_vec();
                pp[j] += h;
                Ok(residuals(&pp)?.iter().zip(r).map(|(a, b)| (a - b) / h).collect())
            })
            .collect()
    };
    let mut iterations = 0;
    for it in 0..100 {
        iterations = it + 1;
        let (jtj, jtr) = normal_equations(&jacobian(&p, &r)?, &r);
        let Some(step) = solve_small(&jtj, &jtr.iter().map(|v| -v).collect::<Vec<f64>>()) else {
            return Err(fit_failed("the parameters are not identifiable from these points (JᵀJ singular)".into()));
        };
        let (mut t, f0, mut accepted) = (1.0, norm(&r), false);
        for _ in 0..30 {
            let trial: Vec<f64> = p.iter().zip(&step).map(|(a, b)| a + t * b).collect();
            let rt = residuals(&trial)?;
            if norm(&rt) <= f0 {
                (p, r, accepted) = (trial, rt, true);
                break;
            }
            t *= 0.5;
        }
        let step_norm = step.iter().map(|v| v * v).sum::<f64>().sqrt() * t;
        // the parameters are logarithms of scales: a change by more than a factor 1e6 means
        // the data drive one to 0 or ∞, not to a value
        if let Some(j) = (0..np).find(|&j| (p[j] - start[j]).abs() > 1e6f64.ln()) {
            return Err(fit_failed(format!(
                "parameter {} ran away (scale e^{:.1} after {iterations} iterations): the data do not determine it",
                j + 1,
                p[j] - start[j]
            )));
        }
        if !accepted || step_norm <= 1e-10 {
            break;
        }
    }
    let s2 = norm(&r) / (n - np) as f64;
    let (jtj, _) = normal_equations(&jacobian(&p, &r)?, &r);
    let standard_errors = (0..np)
        .map(|j| {
            let mut e = vec![0.0; np];
            e[j] = 1.0;
            solve_small(&jtj, &e).map(|col| (col[j] * s2).sqrt())
        })
        .collect::<Option<_>>()
        .ok_or_else(|| fit_failed("singular covariance".into()))?;
    Ok(LeastSquares { params: p, standard_errors, iterations })
}

/// A least-squares fit that found no answer, as a solver failure of stage "fit".
fn fit_failed(why: String) -> Error {
    Error::solver("fit", crate::error::SearchFailed(why))
}

/// JᵀJ and Jᵀr for a Jacobian stored by columns.
fn normal_equations(jac: &[Vec<f64>], r: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let jtj = jac.iter().map(|a| jac.iter().map(|b| dot(a, b)).collect()).collect();
    let jtr = jac.iter().map(|a| dot(a, r)).collect();
    (jtj, jtr)
}

/// Solves the symmetric positive definite 1×1 or 2×2 system (at most two parameters are
/// fitted, so Cramer's rule is exact enough and no dense-LA dependency is needed); `None`
/// when it is singular to round-off.
fn solve_small(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    match b.len() {
        1 => (a[0][0] > 0.0).then(|| vec![b[0] / a[0][0]]),
        2 => {
            let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
            if !(det > 1e-14 * a[0][0] * a[1][1]) {
                return None;
            }
            Some(vec![(b[0] * a[1][1] - a[0][1] * b[1]) / det, (a[0][0] * b[1] - a[1][0] * b[0]) / det])
        }
        _ => None,
    }
}
