//! The annular damper set (Duchanoy et al., Sensors 19 (2019) 1333): force against velocity
//! of 22 small MR dampers predicted from their geometry, viscosity and the yield stress the
//! authors assigned to each run — no fitting — by the quasi-static valve-mode models.
//!
//! The piston (area A_p) at velocity v pushes Q = A_p |v| through the annular gap (height h,
//! area A_g, active length L); the force is F = sign(v) A_p Δp(Q). Models, cheapest first:
//!
//! * `newtonian`: Δp = 12 μ Q L / (w h³), w = A_g / h the mean circumference (no yield);
//! * `linear-sum`: Δp = 12 μ Q L / (w h³) + 2 τ0 L / h, the viscous and yield parts added
//!   (the usual design formula with c = 2);
//! * `buckingham`: the exact Buckingham–Reiner slit on the mean circumference
//!   ([`crate::flow::slit`]);
//! * `annulus`: the exact concentric Bingham annulus ([`crate::flow::annulus`]), R1 from
//!   A_g = π h (2R1 + h).
//!
//! The measurements are cyclic (400 samples per run, 0.0366 s apart), so every sample is a
//! point of a force–velocity loop: the quasi-static models have no hysteresis and cannot
//! follow the loop's two branches nor the force at the velocity reversals (friction, fluid
//! compressibility, inertia). The errors are reported two ways: at each run's peak-velocity
//! sample (the most quasi-static point), relative to the measured force there; and over every
//! sample, relative to the run's largest measured |F|.

use crate::error::{Error, Result};
use crate::flow::annulus::Annulus;
use crate::flow::slit::{Slit, YieldProfile};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A damper model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DamperModel {
    Newtonian,
    LinearSum,
    Buckingham,
    Annulus,
}

impl DamperModel {
    pub const ALL: [DamperModel; 4] =
        [DamperModel::Newtonian, DamperModel::LinearSum, DamperModel::Buckingham, DamperModel::Annulus];
    pub fn id(self) -> &'static str {
        match self {
            DamperModel::Newtonian => "newtonian",
            DamperModel::LinearSum => "linear-sum",
            DamperModel::Buckingham => "buckingham",
            DamperModel::Annulus => "annulus",
        }
    }
    pub fn label(self) -> &'static str {
        match self {
            DamperModel::Newtonian => "Newtonian slit (no yield)",
            DamperModel::LinearSum => "viscous + 2τ0L/h",
            DamperModel::Buckingham => "Buckingham slit, mean circumference",
            DamperModel::Annulus => "exact Bingham annulus",
        }
    }
}

/// One run: a damper at one assigned yield stress.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    pub damper: String,
    pub fluid: String,
    pub viscosity_pa_s: f64,
    pub gap_m: f64,
    pub length_m: f64,
    pub piston_area_m2: f64,
    pub gap_area_m2: f64,
    pub run_index: u32,
    pub yield_stress_pa: f64,
    /// (velocity m/s, force N) per sample.
    #[serde(skip)]
    pub samples: Vec<(f64, f64)>,
}

/// The file of the damper set (Duchanoy et al. 2019) in the third-party data folder.
pub const DATA_FILE: &str = "duchanoy2019_small_MR_dampers_timeseries.csv";

/// The whole set.
#[derive(Clone, Debug)]
pub struct DamperSet {
    pub path: PathBuf,
    pub source: String,
    pub runs: Vec<Run>,
}

const COLUMNS: [&str; 14] = [
    "damper_id",
    "fluid",
    "viscosity_Pa_s",
    "gap_h_m",
    "active_length_L_m",
    "piston_area_Ap_m2",
    "gap_area_Ag_m2",
    "run_index_k",
    "Ty_Pa",
    "sample_index",
    "time_s",
    "displacement_mm",
    "velocity_mm_per_s",
    "force_N",
];

impl DamperSet {
    /// Reads the time-series CSV (its `#` lines are the source; the header must be the
    /// columns above). Errors name the file and the line.
    pub fn read(path: &Path) -> Result<DamperSet> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut source = Vec::new();
        let mut header = false;
        let mut runs: BTreeMap<(String, u32), Run> = BTreeMap::new();
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            if let Some(c) = line.strip_prefix('#') {
                if source.len() < 2 {
                    source.push(c.trim().to_string());
                }
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if !header {
                if cells != COLUMNS {
                    return Err(Error::input(path, format!("line {n}: expected the header {}", COLUMNS.join(","))));
                }
                header = true;
                continue;
            }
            if cells.len() != COLUMNS.len() {
                return Err(Error::input(path, format!("line {n}: {} values, expected {}", cells.len(), COLUMNS.len())));
            }
            let num = |k: usize| -> Result<f64> {
                let v: f64 = cells[k]
                    .parse()
                    .map_err(|_| Error::input(path, format!("line {n}: {} = {:?} is not a number", COLUMNS[k], cells[k])))?;
                if !v.is_finite() {
                    return Err(Error::input(path, format!("line {n}: {} is not finite", COLUMNS[k])));
                }
                Ok(v)
            };
            let positive = |k: usize| -> Result<f64> {
                let v = num(k)?;
                if v <= 0.0 {
                    return Err(Error::input(path, format!("line {n}: {} must be > 0, got {v}", COLUMNS[k])));
                }
                Ok(v)
            };
            let key = (cells[0].to_string(), num(7)? as u32);
            let (v, f) = (num(12)? * 1e-3, num(13)?);
            let ty = num(8)?;
            if ty < 0.0 {
                return Err(Error::input(path, format!("line {n}: Ty_Pa must be ≥ 0, got {ty}")));
            }
            let run = match runs.entry(key) {
                std::collections::btree_map::Entry::Occupied(o) => o.into_mut(),
                std::collections::btree_map::Entry::Vacant(e) => e.insert(Run {
                    damper: cells[0].to_string(),
                    fluid: cells[1].to_string(),
                    viscosity_pa_s: positive(2)?,
                    gap_m: positive(3)?,
                    length_m: positive(4)?,
                    piston_area_m2: positive(5)?,
                    gap_area_m2: positive(6)?,
                    run_index: num(7)? as u32,
                    yield_stress_pa: ty,
                    samples: Vec::new(),
                }),
            };
            run.samples.push((v, f));
        }
        if runs.is_empty() {
            return Err(Error::input(path, "no data rows"));
        }
        Ok(DamperSet { path: path.to_path_buf(), source: source.join(" "), runs: runs.into_values().collect() })
    }
}

impl Run {
    /// Predicted force (N) at piston velocity v (m/s) by `m`, with the viscosity and the
    /// yield stress scaled by `mu_scale` and `k` (1, 1 for the prediction).
    pub fn force(&self, m: DamperModel, v: f64, mu_scale: f64, k: f64) -> Result<f64> {
        let (h, l) = (self.gap_m, self.length_m);
        let w = self.gap_area_m2 / h;
        let mu = self.viscosity_pa_s * mu_scale;
        let tau = self.yield_stress_pa * k;
        let q = self.piston_area_m2 * v.abs();
        let dp = match m {
            DamperModel::Newtonian => 12.0 * mu * q * l / (w * h.powi(3)),
            DamperModel::LinearSum => 12.0 * mu * q * l / (w * h.powi(3)) + 2.0 * tau * l / h,
            DamperModel::Buckingham => {
                Slit { gap: h, width: w, length: l, viscosity: mu }.pressure_drop(&YieldProfile::constant(tau), q)?
            }
            DamperModel::Annulus => Annulus::from_gap_and_area(h, self.gap_area_m2, l, mu)?.pressure_drop(q, tau)?,
        };
        Ok(v.signum() * dp * self.piston_area_m2)
    }

    /// The sample of largest |v|.
    pub fn peak(&self) -> (f64, f64) {
        self.samples.iter().copied().fold((0.0, 0.0), |b, s| if s.0.abs() > b.0.abs() { s } else { b })
    }

    pub fn max_force(&self) -> f64 {
        self.samples.iter().fold(0.0f64, |m, s| m.max(s.1.abs()))
    }
}

/// One model's errors over the set.
#[derive(Clone, Debug, Serialize)]
pub struct DamperErrors {
    pub model: &'static str,
    /// At the peak-velocity sample of each run: (F_model − F)/F.
    pub peak_rms_relative: f64,
    pub peak_max_relative: f64,
    /// Over every sample: (F_model − F)/max|F| of its run.
    pub loop_rms_normalised: f64,
    /// Wall time per predicted sample, s.
    pub cost_s: f64,
}

/// Errors of every model against every run of the set: the prediction from the stated
/// viscosity and yield stress.
pub fn errors(set: &DamperSet) -> Result<Vec<DamperErrors>> {
    let (mu_scale, k) = (1.0, 1.0);
    DamperModel::ALL
        .iter()
        .map(|&m| {
            // the runs in parallel, each timed on its own thread: the cost stays one core's
            let per_run = set
                .runs
                .par_iter()
                .map(|r| {
                    let t = std::time::Instant::now();
                    let (v, f) = r.peak();
                    let peak = (r.force(m, v, mu_scale, k)? - f) / f;
                    let fmax = r.max_force();
                    let mut loop2 = 0.0;
                    for &(v, f) in &r.samples {
                        loop2 += ((r.force(m, v, mu_scale, k)? - f) / fmax).powi(2);
                    }
                    Ok((peak, loop2, r.samples.len(), t.elapsed().as_secs_f64()))
                })
                .collect::<Result<Vec<_>>>()?;
            let n = per_run.len();
            let samples: usize = per_run.iter().map(|r| r.2).sum();
            let peak2: f64 = per_run.iter().map(|r| r.0 * r.0).sum();
            let peakmax = per_run.iter().fold(0.0f64, |m, r| m.max(r.0.abs()));
            let loop2: f64 = per_run.iter().map(|r| r.1).sum();
            let seconds: f64 = per_run.iter().map(|r| r.3).sum();
            Ok(DamperErrors {
                model: m.id(),
                peak_rms_relative: (peak2 / n as f64).sqrt(),
                peak_max_relative: peakmax,
                loop_rms_normalised: (loop2 / samples as f64).sqrt(),
                cost_s: seconds / (samples + n) as f64,
            })
        })
        .collect()
}

/// The calibration of `model` on the set: (μ scale, τ0 scale) fitted by least squares to the
/// peak-velocity forces of the runs whose yield level (rank of Ty within its damper) is even,
/// tested on the odd ones — the assigned Ty stands in for the unstated coil current.
#[derive(Clone, Debug, Serialize)]
pub struct DamperCalibration {
    pub model: &'static str,
    /// Which parameters were fitted; when both cannot be, why (the one-parameter fit follows).
    pub fitted: &'static str,
    pub two_parameter_failure: Option<String>,
    pub viscosity_scale: f64,
    pub viscosity_scale_se: f64,
    pub yield_scale: f64,
    pub yield_scale_se: f64,
    pub fit_runs: usize,
    pub test_runs: usize,
    pub fit_rms_before: f64,
    pub fit_rms_after: f64,
    pub test_rms_before: f64,
    pub test_rms_after: f64,
}

/// Splits runs by the rank of their yield stress within their damper: even ranks fit.
pub fn split(set: &DamperSet) -> (Vec<&Run>, Vec<&Run>) {
    let mut by: BTreeMap<&str, Vec<&Run>> = BTreeMap::new();
    for r in &set.runs {
        by.entry(&r.damper).or_default().push(r);
    }
    let (mut fit, mut test) = (Vec::new(), Vec::new());
    for runs in by.values_mut() {
        runs.sort_by(|a, b| a.yield_stress_pa.total_cmp(&b.yield_stress_pa).then(a.run_index.cmp(&b.run_index)));
        for (i, r) in runs.iter().enumerate() {
            if i % 2 == 0 { fit.push(*r) } else { test.push(*r) }
        }
    }
    (fit, test)
}

/// Fits both scales; where the data do not determine both (one runs to 0 or ∞), says so and
/// fits the yield scale alone.
pub fn calibrate(set: &DamperSet, m: DamperModel) -> Result<DamperCalibration> {
    let (fit, test) = split(set);
    // p = (ln μ-scale, ln τ0-scale)
    let rel = |runs: &[&Run], p: &[f64]| -> Result<Vec<f64>> {
        runs.iter()
            .map(|r| {
                let (v, f) = r.peak();
                Ok((r.force(m, v, p[0].exp(), p[1].exp())? - f) / f)
            })
            .collect()
    };
    let rms = |r: Vec<f64>| (r.iter().map(|e| e * e).sum::<f64>() / r.len().max(1) as f64).sqrt();
    let (params, se, fitted, failure) = match super::fit::least_squares(|p| rel(&fit, p), vec![0.0, 0.0]) {
        Ok(ls) => (ls.params, ls.standard_errors, "viscosity,yield-scale", None),
        Err(e) => {
            let ls = super::fit::least_squares(|p| rel(&fit, &[0.0, p[0]]), vec![0.0])?;
            (vec![0.0, ls.params[0]], vec![0.0, ls.standard_errors[0]], "yield-scale", Some(e.to_string()))
        }
    };
    let (mu, k) = (params[0].exp(), params[1].exp());
    Ok(DamperCalibration {
        model: m.id(),
        fitted,
        two_parameter_failure: failure,
        viscosity_scale: mu,
        viscosity_scale_se: mu * se[0],
        yield_scale: k,
        yield_scale_se: k * se[1],
        fit_runs: fit.len(),
        test_runs: test.len(),
        fit_rms_before: rms(rel(&fit, &[0.0, 0.0])?),
        fit_rms_after: rms(rel(&fit, &params)?),
        test_rms_before: rms(rel(&test, &[0.0, 0.0])?),
        test_rms_after: rms(rel(&test, &params)?),
    })
}

/// A force–velocity loop for the report: the measured samples and each model's curve.
#[derive(Clone, Debug)]
pub struct Loop {
    pub measured: Vec<(f64, f64)>,
    pub models: Vec<(String, Vec<(f64, f64)>)>,
}

/// Everything the report shows of the damper set.
#[derive(Clone, Debug, Serialize)]
pub struct DamperReport {
    pub path: String,
    pub source: String,
    pub runs: usize,
    pub dampers: usize,
    pub errors: Vec<DamperErrors>,
    pub calibration: Option<DamperCalibration>,
    #[serde(skip)]
    pub loops: Vec<(String, Loop)>,
}

/// The damper set's errors, its calibration (`fit`), and two loops of one damper (its weakest
/// and strongest yield stress).
pub fn report(set: &DamperSet, fit: Option<DamperModel>) -> Result<DamperReport> {
    let errors = errors(set)?;
    let calibration = fit.map(|m| calibrate(set, m)).transpose()?;
    let first = &set.runs[0].damper;
    let mut of_first: Vec<&Run> = set.runs.iter().filter(|r| &r.damper == first).collect();
    of_first.sort_by(|a, b| a.yield_stress_pa.total_cmp(&b.yield_stress_pa));
    let mut loops = Vec::new();
    for r in [of_first[0], of_first[of_first.len() - 1]] {
        let vmax = r.samples.iter().fold(0.0f64, |m, s| m.max(s.0.abs()));
        let vs: Vec<f64> = (0..=80).map(|k| -vmax + 2.0 * vmax * k as f64 / 80.0).collect();
        let models = DamperModel::ALL
            .iter()
            .map(|&m| {
                Ok((m.label().to_string(), vs.iter().map(|&v| Ok((v, r.force(m, v, 1.0, 1.0)?))).collect::<Result<Vec<_>>>()?))
            })
            .collect::<Result<Vec<_>>>()?;
        loops.push((
            format!("damper {} ({}), τ0 = {:.0} Pa", r.damper, r.fluid, r.yield_stress_pa),
            Loop { measured: r.samples.clone(), models },
        ));
    }
    let mut dampers: Vec<&str> = set.runs.iter().map(|r| r.damper.as_str()).collect();
    dampers.dedup();
    Ok(DamperReport {
        path: set.path.display().to_string(),
        source: set.source.clone(),
        runs: set.runs.len(),
        dampers: dampers.len(),
        errors,
        calibration,
        loops,
    })
}
