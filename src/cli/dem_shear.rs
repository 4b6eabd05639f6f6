//! `mrbench dem shear`: a sheared scene over fields and rates; stress–strain curves, the yield
//! stress against the field, the steady stress against the rate with its Bingham fit.

use super::output::{Table, emit, note, out_dir, progress};
use super::{Common, EXIT_CHECK_FAILED};
use crate::dem::lammps_files::DumpWriter;
use crate::dem::scene::Scene;
use crate::dem::shear::record::{FieldRecord, PointRecord, ShearRecord, Tau0Row};
use crate::dem::shear::sweep::{self, Scaling, SweepPoint};
use crate::error::{Error, Result};
use crate::limits;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct DemShearArgs {
    /// The sheared scene (TOML with a [shear] table), e.g. reference/dem/shear.toml
    pub scene: PathBuf,
    /// Fields to sweep, A/m, comma-separated [default: the scene's]
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub fields: Vec<f64>,
    /// Shear rates to sweep at the scene's field, 1/s, comma-separated (scaled with each field
    /// as --scaling says) [default: the scene's]
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub rates: Vec<f64>,
    /// How each field's contact stiffness, step and rate are set: similar (scaled by
    /// (M(H)/M(H_scene))², the scene's Mason number at every field), none (the scene's), or
    /// mason (the scene's Mason number with the scene's contacts: the collapse test)
    #[arg(long, default_value = "similar")]
    pub scaling: ScalingArg,
    /// Seed of the random start [default: the scene's]
    #[arg(long)]
    pub seed: Option<u64>,
}

#[derive(Args, Debug)]
pub struct DemShearStabilityArgs {
    /// The sheared scene (TOML with a [shear] table at a rate), e.g. reference/dem/shear_small.toml
    pub scene: PathBuf,
    /// Factors on the scene's time step (the smallest is the reference), comma-separated
    #[arg(long, value_delimiter = ',', default_value = "0.5,1,1.5,2,3,4")]
    pub dt_factors: Vec<f64>,
    /// Factors on the scene's shear rate (the lowest is the reference), comma-separated
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.5,1,2,4,8,16")]
    pub rate_factors: Vec<f64>,
    /// Seed of the random start [default: the scene's]
    #[arg(long)]
    pub seed: Option<u64>,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ScalingArg {
    Similar,
    None,
    Mason,
}

pub fn shear(c: &Common, a: DemShearArgs) -> Result<ExitCode> {
    let scene = Scene::read(&a.scene)?;
    if scene.shear.is_none() {
        return Err(Error::input(
            &a.scene,
            "no [shear] table: `mrbench dem shear` runs a sheared scene (see reference/dem/shear.toml)",
        ));
    }
    for (flag, v) in [("--fields", &a.fields), ("--rates", &a.rates)] {
        limits::sweep_length(v.len().max(1)).map_err(|m| Error::invalid(flag, m))?;
    }
    for &r in &a.rates {
        limits::SHEAR_RATE.check(r).map_err(|m| Error::invalid("--rates", m))?;
    }
    let scaling = match a.scaling {
        ScalingArg::Similar => Scaling::Similar,
        ScalingArg::None => Scaling::None,
        ScalingArg::Mason => Scaling::Mason,
    };
    let out = out_dir(c, "dem-shear");
    let folder = crate::run_folder::RunFolder::begin(&out, "dem shear")?;
    let runs = a.fields.len().max(1) * a.rates.len().max(1);
    let pb = progress(c, 1000 * runs as u64, "dem shear");
    let mut bar = |k: usize, _n: usize, done: u64, all: u64| pb.set_position(1000 * k as u64 + 1000 * done / all.max(1));
    let points = sweep::sweep(&scene, &a.fields, &a.rates, scaling, a.seed, &mut bar)?;
    pb.finish_and_clear();
    let mut outs: Vec<PointRecord> = Vec::new();
    let mut t = Table::new(&[
        "H_A_m",
        "rate_1_s",
        "Mn",
        "peak_Pa",
        "peak_strain",
        "steady_Pa",
        "±",
        "wall−virial_Pa",
        "±",
        "steps",
        "wall_s",
        "scaled_from",
    ]);
    let view = scene.shear.as_ref().map_or([0, 2], |s| [s.axis, s.normal]);
    for (k, p) in points.iter().enumerate() {
        let name = format!("shear_{k}");
        crate::io::write_csv(&out.join(format!("{name}_samples.csv")), &p.run.samples)?;
        crate::io::write_csv(&out.join(format!("{name}_metrics.csv")), &p.run.metrics)?;
        let mut dump = DumpWriter::new(&out.join(format!("{name}.lammpstrj")))?;
        let types: Vec<u8> = p.run.layer.iter().map(|l| l + 1).collect();
        let zeros = vec![[0.0; 3]; types.len()];
        dump.frame_of(0, &p.run.initial_state, &scene.sbox, &zeros, &types)?;
        dump.frame_of(p.run.summary.steps, &p.run.final_state, &scene.sbox, &p.run.final_forces, &types)?;
        dump.finish()?;
        let s = &p.run.summary;
        let end = format!("strain {:.2}, {:.2e} A/m", p.run.samples.last().map_or(0.0, |x| x.strain), p.field_a_per_m);
        let start = format!("start of the shear, {:.2e} A/m", p.field_a_per_m);
        // a scaled point's configurations are its run's: that run's slabs stand for it
        let snapshots = match p.scaled_from_point.and_then(|b| outs.get(b)) {
            Some(run) => run.snapshots.clone(),
            None => vec![
                crate::report::dem_page::slab_png(
                    &out,
                    &scene.sbox,
                    &p.run.initial_state,
                    scene.contact_gap,
                    &format!("{name}_start"),
                    &start,
                    view,
                )?,
                crate::report::dem_page::slab_png(
                    &out,
                    &scene.sbox,
                    &p.run.final_state,
                    scene.contact_gap,
                    &format!("{name}_end"),
                    &end,
                    view,
                )?,
            ],
        };
        t.row(vec![
            format!("{:.4e}", p.field_a_per_m),
            format!("{:.4e}", p.rate_per_s),
            format!("{:.3e}", p.mason),
            format!("{:.4e}", s.peak_pa),
            format!("{:.3}", s.peak_strain),
            format!("{:.4e}", s.steady_pa),
            format!("{:.2e}", s.steady_stderr_pa),
            format!("{:.3e}", s.wall_minus_virial_pa),
            format!("{:.2e}", s.wall_minus_virial_stderr_pa),
            s.steps.to_string(),
            format!("{:.1}", s.wall_s),
            p.scaled_from_a_per_m.map_or("run".into(), |h| format!("{h:.4e}")),
        ]);
        outs.push(PointRecord {
            magnetisation_a_per_m: p.magnetisation_a_per_m,
            mason_number: p.mason,
            summary: *s,
            snapshots,
            stopped: p.run.stopped.as_ref().map(|e| e.to_string()),
            samples_csv: format!("{name}_samples.csv"),
            scaled_from_a_per_m: p.scaled_from_a_per_m,
        });
    }
    let yield_stress = per_field(&points);
    let first = &points[0].run.summary;
    let dipoles = scene.dipole_model_name();
    // by increasing field, the order the valve's --particle-tau0 reads
    let mut by_field: Vec<&FieldRecord> = yield_stress.iter().collect();
    by_field.sort_by(|a, b| a.field_a_per_m.total_cmp(&b.field_a_per_m));
    crate::io::write_csv(&out.join("tau0_h.csv"), by_field.into_iter().map(|f| Tau0Row::of(f, first.volume_fraction, dipoles)))?;
    let o = ShearRecord {
        scene: a.scene.display().to_string(),
        seed: a.seed.or(scene.seed()),
        scaling,
        dipoles: scene.dipole_model_name().to_string(),
        saturation_magnetisation_a_per_m: scene.inter.sphere.law.saturation().unwrap_or(f64::NAN),
        mobile_spheres: first.mobile_spheres,
        layer_spheres: first.layer_spheres,
        volume_fraction: first.volume_fraction,
        points: outs,
        yield_stress,
    };
    let json = serde_json::to_vec_pretty(&o).map_err(|e| Error::encode("shear.json", e))?;
    crate::io::write_atomic(&out.join("shear.json"), &json)?;
    folder.finish()?;
    emit(c.format, &o, &t)?;
    note(
        c,
        &format!(
            "{} runs ({} of them scaled from a run by the similarity), {} spheres between two layers of {} (φ = {:.3}); outputs in {}",
            points.len(),
            points.iter().filter(|p| p.scaled_from_a_per_m.is_some()).count(),
            first.mobile_spheres,
            first.layer_spheres / 2,
            first.volume_fraction,
            out.display()
        ),
    );
    if let Some((p, e)) = points.iter().find_map(|p| p.run.stopped.as_ref().map(|e| (p, e))) {
        eprintln!("mrbench dem shear: the run at {} A/m and {} 1/s stopped: {e}", p.field_a_per_m, p.rate_per_s);
        return Ok(ExitCode::from(EXIT_CHECK_FAILED));
    }
    Ok(ExitCode::SUCCESS)
}

/// Per field, in the order swept: the static yield stress (the peak of the run at its lowest
/// rate) and the Bingham fit of its steady stresses.
fn per_field(points: &[SweepPoint]) -> Vec<FieldRecord> {
    let mut fields: Vec<f64> = Vec::new();
    for p in points {
        if !fields.contains(&p.field_a_per_m) {
            fields.push(p.field_a_per_m);
        }
    }
    fields
        .iter()
        .map(|&h| {
            let at: Vec<&SweepPoint> = points.iter().filter(|p| p.field_a_per_m == h).collect();
            let low = at.iter().min_by(|a, b| a.rate_per_s.total_cmp(&b.rate_per_s)).expect("a field has a run");
            let steady: Vec<(f64, f64)> =
                at.iter().map(|p| (p.rate_per_s, p.run.summary.steady_pa + p.run.summary.viscous_pa)).collect();
            FieldRecord {
                field_a_per_m: h,
                magnetisation_a_per_m: low.magnetisation_a_per_m,
                static_yield_stress_pa: low.run.summary.peak_pa,
                static_yield_strain: low.run.summary.peak_strain,
                lowest_rate_per_s: low.rate_per_s,
                mason_number: low.mason,
                bingham: sweep::bingham_fit(&steady),
            }
        })
        .collect()
}

/// `mrbench dem shear-stability`: the step and rate ladders of [`crate::dem::shear::stability`].
pub fn stability(c: &Common, a: DemShearStabilityArgs) -> Result<ExitCode> {
    let scene = Scene::read(&a.scene)?;
    if scene.shear.is_none() {
        return Err(Error::input(&a.scene, "no [shear] table: `mrbench dem shear-stability` runs a sheared scene"));
    }
    for (flag, v) in [("--dt-factors", &a.dt_factors), ("--rate-factors", &a.rate_factors)] {
        limits::sweep_length(v.len()).map_err(|m| Error::invalid(flag, m))?;
    }
    let out = out_dir(c, "dem-shear");
    let folder = crate::run_folder::RunFolder::begin(&out, "dem shear-stability")?;
    let pb = progress(c, (a.dt_factors.len() + a.rate_factors.len()) as u64, "dem shear-stability");
    let s = crate::dem::shear::stability::study(&scene, &a.dt_factors, &a.rate_factors, a.seed, &mut |k, _| {
        pb.set_position(k as u64)
    })?;
    pb.finish_and_clear();
    let json = serde_json::to_vec_pretty(&s).map_err(|e| Error::encode("shear_stability.json", e))?;
    crate::io::write_atomic(&out.join("shear_stability.json"), &json)?;
    folder.finish()?;
    let mut t =
        Table::new(&["ladder", "factor", "dt_s", "rate_1_s", "Mn", "steady_Pa", "±", "rel_diff", "bound", "verdict", "wall_s"]);
    for (name, pts) in [("step", &s.step), ("rate", &s.rate)] {
        for p in pts {
            t.row(vec![
                name.to_string(),
                format!("{}", p.factor),
                format!("{:.3e}", p.dt_s),
                format!("{:.3e}", p.rate_per_s),
                format!("{:.2e}", p.mason_number),
                format!("{:.4e}", p.summary.steady_pa),
                format!("{:.2e}", p.summary.steady_stderr_pa),
                format!("{:+.3e}", p.relative_difference),
                format!("{:.2e}", p.relative_bound),
                format!("{:?}", p.verdict).to_lowercase(),
                format!("{:.1}", p.summary.wall_s),
            ]);
        }
    }
    emit(c.format, &s, &t)?;
    note(
        c,
        &format!(
            "step within its error up to ×{} of {:.3e} s ({}); rate up to ×{} of {:.3e} 1/s ({}); {}",
            s.largest_step_within,
            s.dt_s,
            s.step_fails_by.as_deref().unwrap_or("none failed"),
            s.largest_rate_within,
            s.rate_per_s,
            s.rate_fails_by.as_deref().unwrap_or("none failed"),
            out.join("shear_stability.json").display()
        ),
    );
    Ok(ExitCode::SUCCESS)
}
