//! `mrbench valve`: the valve end to end (src/valve), its report page and its headline.

use super::Common;
use super::output::{Table, emit};
use crate::error::{Error, Result};
use crate::field::scene::Scene;
use crate::io::write_atomic;
use crate::valve::data::DataSet;
use crate::valve::design::{Design, Family, MeshRecord};
use crate::valve::fit::{self, FitParam};
use crate::valve::{ValveConfig, ValveRun};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// `mrbench valve`.
#[derive(Args, Debug, Clone)]
pub struct ValveArgs {
    /// The valve: `planar` (the paper's valve, reference/scenes/valve.toml), `annular` (the annular-gap
    /// models against the Duchanoy et al. damper measurements) or a field scene file
    #[arg(long, default_value = "planar", value_name = "planar|annular|FILE.toml")]
    pub scene: String,
    /// The annular damper measurements [default: duchanoy2019_small_MR_dampers_timeseries.csv in --data-dir]
    #[arg(long, value_name = "FILE.csv")]
    pub damper_data: Option<PathBuf>,
    /// Fluid law τ0(B): mrf-132dg, mrf-140cg, mrf-122eg (Carlson–Jolly) or table:FILE.csv (B_T,tau0_Pa)
    /// [default: a --design's fluid.law, else mrf-132dg]
    #[arg(long)]
    pub fluid: Option<String>,
    /// Plastic (off-state) viscosity, Pa·s [default: a --design's fluid.viscosity_pa_s, else 0.112, the MRF-132DG
    /// datasheet's at 40 °C]
    #[arg(long)]
    pub viscosity: Option<f64>,
    /// Active length along the flow, m [default: the planar scene's depth]
    #[arg(long)]
    pub length: Option<f64>,
    /// Coil currents, A, comma separated [default: the sweep to --target-b plus saturation]
    #[arg(long, value_delimiter = ',')]
    pub currents: Option<Vec<f64>>,
    /// Reference flow rates, m³/s, comma separated
    #[arg(long, value_delimiter = ',', default_value = "2.5e-6,5e-6,1e-5,1.5e-5,2e-5,2.5e-5")]
    pub flow_rates: Vec<f64>,
    /// B at the channel centre the default sweep spans to, T
    #[arg(long, default_value_t = 0.6)]
    pub target_b: f64,
    /// Model choice: the cheapest model within this relative error of the duct with τ0(x, y)
    #[arg(long, default_value_t = 0.05)]
    pub tolerance: f64,
    /// Measured points (CSV: flow_rate_m3_s, pressure_drop_pa, current_a, a `# source:` line); repeatable
    #[arg(long, value_name = "FILE.csv")]
    pub data: Vec<PathBuf>,
    /// Calibrate on the data: `viscosity`, `yield-scale` or both (comma separated)
    #[arg(long, value_delimiter = ',')]
    pub fit: Vec<String>,
    /// The slit model --fit calibrates: a-poles … d-thin (c-poles is the paper's), or best-slit,
    /// the one closest to the duct reference over this run
    #[arg(long, default_value = "best-slit")]
    pub fit_model: String,
    /// Duct mesh: cells across the channel's narrow side (P2 elements)
    #[arg(long, default_value_t = 10)]
    pub duct_cells: usize,
    /// τ0(H) from the particle model: a tau0_h.csv `mrbench dem shear` wrote. The reference (f)
    /// is solved again with it at every current, beside the --fluid law, on the page's
    /// "τ0 from the particle model" section and in particle.json
    #[arg(long, value_name = "FILE.csv")]
    pub particle_tau0: Option<PathBuf>,
    /// Which yield stress of that table: static (the stress–strain peak) or dynamic (the
    /// Bingham fit's intercept; needs two rates or more per field)
    #[arg(long, default_value = "static")]
    pub particle_tau0_kind: Tau0KindArg,
    #[command(flatten)]
    pub design: super::valve_design::DesignArgs,
    #[command(flatten)]
    pub sweep: super::valve_sweep::SweepArgs,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Tau0KindArg {
    Static,
    Dynamic,
}

/// The headline numbers (`--format json`).
#[derive(Serialize)]
struct Headline<'a> {
    scene: &'a str,
    fluid: &'a str,
    target_current_a: Option<f64>,
    flow_rates_m3_s: &'a [f64],
    tolerance: f64,
    currents: Vec<CurrentHeadline<'a>>,
    data: Vec<crate::valve::fit::DataErrors>,
    fit: Option<&'a fit::Calibration>,
    damper: Option<&'a crate::valve::damper::DamperReport>,
    timing: &'a crate::valve::Timing,
    report: String,
    /// The run in words ([`crate::valve::conclusion`]).
    conclusion: &'a [String],
    /// (f) again with τ0 from the particle model (`--particle-tau0`).
    particle: Option<&'a crate::valve::particle::ParticleRung>,
}

#[derive(Serialize)]
struct CurrentHeadline<'a> {
    current_a: f64,
    b_centre_t: f64,
    tau0_centre_pa: f64,
    /// model id → Δp at the reference flow rates, Pa.
    pressure_drop_pa: std::collections::BTreeMap<&'a str, &'a [f64]>,
    /// model id → error relative to the reference model.
    relative_error: std::collections::BTreeMap<&'a str, &'a [f64]>,
    /// Per flow rate, the cheapest model within the tolerance.
    choice: &'a [String],
}

/// The fluid law and viscosity when neither the flags nor a design name them.
const FLUID: &str = "mrf-132dg";
const VISCOSITY: f64 = 0.112;

pub fn run(c: &Common, a: ValveArgs) -> Result<ExitCode> {
    if a.sweep.given() {
        let d = &a.design;
        let flags = super::valve_sweep::ValveFlags {
            fluid: a.fluid.clone(),
            default_fluid: FLUID,
            viscosity: a.viscosity,
            cfg: config(&a),
            not_for_a_map: [
                ("--scene", a.scene != "planar"),
                ("--gap-mm", d.gap_mm.is_some()),
                ("--width-mm", d.width_mm.is_some()),
                ("--length-mm", d.length_mm.is_some()),
                ("--write-mesh", d.write_mesh.is_some()),
                ("--length", a.length.is_some()),
                ("--data", !a.data.is_empty()),
                ("--fit", !a.fit.is_empty()),
                ("--particle-tau0", a.particle_tau0.is_some()),
            ]
            .into_iter()
            .filter_map(|(f, on)| on.then_some(f))
            .collect(),
        };
        return super::valve_sweep::run(c, &a.sweep, &a.design, &flags);
    }
    let damper_path = a.damper_data.clone().unwrap_or_else(|| super::output::data_dir(c).join(crate::valve::damper::DATA_FILE));
    if a.design.given() {
        let p = super::valve_design::prepare(c, &a.design, &a.scene)?;
        // the design's fluid where no flag names one
        let mut a = a.clone();
        a.fluid = a.fluid.or_else(|| p.design.fluid_law.clone());
        a.viscosity = a.viscosity.or(p.design.viscosity);
        return match p.design.family {
            Family::Planar(_) => {
                planar(c, &a, &damper_path, Planar::Design { design: &p.design, scene: Box::new(p.scene), mesh: p.mesh })
            }
            Family::Annular(_) => annular(c, &a, &damper_path, &p.scene, Some((&p.design, &p.mesh))),
        };
    }
    if a.scene == "annular" {
        let scene = Scene::read(&c.root.join("reference/scenes/annular_valve.toml"))?;
        return annular(c, &a, &damper_path, &scene, None);
    }
    let scene_path = match a.scene.as_str() {
        "planar" => c.root.join("reference/scenes/valve.toml"),
        other if other.ends_with(".toml") => other.into(),
        other => return Err(Error::Usage(format!("--scene {other}: expected planar, annular or a scene FILE.toml"))),
    };
    planar(c, &a, &damper_path, Planar::Read(&scene_path))
}

/// Where the planar run's scene comes from.
pub enum Planar<'a> {
    /// A scene file with its mesh.
    Read(&'a std::path::Path),
    /// A design's scene, built in memory on its mesh; the run measures the mesh's error.
    Design { design: &'a Design, scene: Box<Scene>, mesh: MeshRecord },
}

/// The valve settings of the flags (no measured points yet).
fn config(a: &ValveArgs) -> ValveConfig {
    ValveConfig {
        viscosity: a.viscosity.unwrap_or(VISCOSITY),
        length: a.length,
        flow_rates: a.flow_rates.clone(),
        currents: a.currents.clone(),
        target_b: a.target_b,
        tolerance: a.tolerance,
        duct_cells: a.duct_cells,
        ..Default::default()
    }
}

/// The planar valve: read every input, run the pipeline, write the outputs and the page.
pub fn planar(c: &Common, a: &ValveArgs, damper_path: &std::path::Path, source: Planar) -> Result<ExitCode> {
    let t_start = std::time::Instant::now();
    let law = super::flow_cmd::fluid_law(a.fluid.as_deref().unwrap_or(FLUID))?;
    let params: Vec<FitParam> = a.fit.iter().map(|s| FitParam::parse(s)).collect::<Result<_>>()?;
    // read every input before computing or writing anything
    let data: Vec<DataSet> = a.data.iter().map(|p| DataSet::read(p)).collect::<Result<_>>()?;
    if !params.is_empty() && data.is_empty() {
        return Err(Error::Usage("--fit needs measured points (--data FILE.csv)".into()));
    }
    let damper = damper_set(a, damper_path)?;
    let (scene, design) = match source {
        Planar::Read(path) => (Scene::read(path)?, None),
        Planar::Design { design, scene, mesh } => (*scene, Some((design, mesh))),
    };
    let particle = particle_table(a, &scene)?;
    let mut cfg = config(a);
    cfg.data_points = data.iter().flat_map(|d| d.points.iter().map(|p| (p.current_a, p.flow_rate_m3_s))).collect();
    if !(a.tolerance > 0.0 && a.tolerance < 1.0) {
        return Err(Error::Usage(format!("--tolerance must be in (0, 1), got {}", a.tolerance)));
    }
    crate::limits::DUCT_CELLS.check_u64(a.duct_cells as u64).map_err(|m| Error::Usage(format!("--duct-cells: {m}")))?;
    let read_s = t_start.elapsed().as_secs_f64();
    let pb = super::output::progress(c, 1, "valve");
    let progress = |what: &str, done: usize, all: usize| {
        pb.set_length(all as u64);
        pb.set_position(done as u64);
        pb.set_message(what.to_string());
    };
    let run = crate::valve::run(&scene, law.as_ref(), &cfg, &progress)?;
    let design = design
        .map(|(d, mesh)| {
            progress("the design's mesh at h/2", run.currents.len(), run.currents.len());
            // at the 0.6 T current, else the largest the run solved
            let current = run.target_current_a.unwrap_or_else(|| run.currents.iter().fold(0.0, |m, r| r.current_a.max(m)));
            d.record(&scene, &mesh, current)
        })
        .transpose()?;
    let particle = particle
        .map(|(table, material)| {
            progress("τ0 from the particle model", run.currents.len(), run.currents.len());
            crate::valve::particle::run(&run, law.as_ref(), material, &table, &cfg)
        })
        .transpose()?;
    pb.finish_and_clear();
    let errors: Vec<fit::DataErrors> = data.iter().map(|d| fit::data_errors(&run, d)).collect::<Result<_>>()?;
    let fit_model = match a.fit_model.as_str() {
        "best-slit" => crate::valve::conclusion::best_slit(&run).unwrap_or_else(|| "c-poles".into()),
        m => m.to_string(),
    };
    let calibration = if params.is_empty() { None } else { Some(fit::calibrate(&run, &data, &params, &fit_model)?) };
    let t_damper = std::time::Instant::now();
    let damper =
        damper.map(|d| crate::valve::damper::report(&d, Some(crate::valve::damper::DamperModel::Buckingham))).transpose()?;
    let damper_s = t_damper.elapsed().as_secs_f64();

    let t_write = std::time::Instant::now();
    let out = super::output::out_dir(c, "valve");
    let folder = crate::run_folder::RunFolder::begin(&out, "valve")?;
    write_outputs(&out, &run, law.as_ref())?;
    super::valve_design::write_record(&out, design.as_ref())?;
    match &particle {
        Some(p) => {
            let json = serde_json::to_string_pretty(p).map_err(|e| Error::encode("particle.json", e))?;
            write_atomic(&out.join("particle.json"), json.as_bytes())?;
        }
        // a previous run's, which this run's page must not show
        None => crate::io::remove_if_present(&out.join("particle.json"))?,
    }
    // The conclusion on its own, for the report's front page.
    let conclusion = crate::valve::conclusion::conclusion(&run, &errors, calibration.as_ref());
    let json = serde_json::to_string_pretty(&conclusion).map_err(|e| Error::encode("conclusion.json", e))?;
    write_atomic(&out.join("conclusion.json"), json.as_bytes())?;
    let damper_page = damper.as_ref().ok_or(damper_path);
    let outcome = crate::report::valve_page::Outcome {
        data: &data,
        errors: &errors,
        calibration: calibration.as_ref(),
        conclusion: &conclusion,
        particle: particle.as_ref(),
        design: design.as_ref(),
    };
    let report = crate::report::valve_page::write(&c.root, &out, &run, &outcome, damper_page)?;
    let report_s = t_write.elapsed().as_secs_f64();
    // the annular valve on its own page, with the damper set computed above
    let t_annular = std::time::Instant::now();
    let annular_scene = Scene::read(&c.root.join("reference/scenes/annular_valve.toml"))?;
    let annular_cfg = crate::valve::annular::AnnularConfig {
        viscosity: a.viscosity.unwrap_or(VISCOSITY),
        tolerance: a.tolerance,
        ..Default::default()
    };
    let annular_run = crate::valve::annular::run(&annular_scene, law.as_ref(), &annular_cfg)?;
    crate::report::valve_page::write_annular(&c.root, &out, &annular_run, damper_page, None)?;
    let annular_s = t_annular.elapsed().as_secs_f64();
    folder.finish()?;
    print(c, &run, &outcome, damper.as_ref(), &report.display().to_string())?;
    if let Some(d) = &design {
        super::output::note(c, &super::valve_design::summary(d));
    }
    super::output::note(
        c,
        &format!(
            "valve: {} currents × {} flow rates × {} models in {:.1} s (field {:.2} s, current search {:.2} s, slit models {:.2} s, duct models {:.2} s, the reference's h/2 check {:.2} s), {}, then the annular valve in {:.1} s; inputs read in {:.2} s, outputs and report pages written in {:.2} s, {:.1} s in all; report {}",
            run.currents.len(),
            run.flow_rates_m3_s.len(),
            run.currents.first().map_or(0, |r| r.models.len()),
            run.timing.total_s,
            run.timing.field_s,
            run.timing.current_search_s,
            run.timing.slit_models_s,
            run.timing.duct_models_s,
            run.timing.reference_check_s,
            match &damper {
                Some(_) => format!("the damper set's errors and calibration in {damper_s:.2} s"),
                None => format!("no damper set ({} is absent; --data-dir)", damper_path.display()),
            },
            annular_s,
            read_s,
            report_s,
            t_start.elapsed().as_secs_f64(),
            report.display()
        ),
    );
    Ok(ExitCode::SUCCESS)
}

/// The `--particle-tau0` table and the channel material whose B–H curve gives H in the fluid,
/// read before anything is computed.
fn particle_table<'a>(
    a: &ValveArgs,
    scene: &'a Scene,
) -> Result<Option<(crate::valve::particle::ParticleTau0, &'a crate::field::material::Material)>> {
    use crate::valve::particle::{ParticleTau0, Tau0Kind};
    let Some(path) = &a.particle_tau0 else { return Ok(None) };
    let kind = match a.particle_tau0_kind {
        Tau0KindArg::Static => Tau0Kind::Static,
        Tau0KindArg::Dynamic => Tau0Kind::Dynamic,
    };
    let table = ParticleTau0::read(path, kind)?;
    let group = crate::valve::ValveConfig::default().channel_group;
    let material = crate::valve::channel_material(scene, &group).ok_or_else(|| {
        Error::input(
            &scene.path,
            format!("--particle-tau0 needs the channel group {group:?} to have a material (its B–H curve gives H)"),
        )
    })?;
    Ok(Some((table, material)))
}

/// valve.json (the whole run), one CSV of Δp per model, current and flow rate, and one of |B|
/// and τ0 across the gap per current.
fn write_outputs(out: &std::path::Path, run: &ValveRun, law: &dyn crate::flow::fluid::YieldLaw) -> Result<()> {
    let json = serde_json::to_string_pretty(run).map_err(|e| Error::encode("valve.json", e))?;
    write_atomic(&out.join("valve.json"), json.as_bytes())?;
    let mut csv = String::from("current_a,b_centre_t,flow_rate_m3_s,model,pressure_drop_pa,relative_error,cost_s\n");
    for r in &run.currents {
        for m in &r.models {
            for (k, q) in run.flow_rates_m3_s.iter().enumerate() {
                csv += &format!(
                    "{},{:.9e},{:e},{},{:.9e},{:.6e},{:.3e}\n",
                    r.current_a, r.b_centre_t, q, m.model, m.pressure_drop_pa[k], m.relative_error[k], m.cost_s
                );
            }
        }
    }
    write_atomic(&out.join("pressure_drop.csv"), csv.as_bytes())?;
    let mut gap = String::from("current_a,y_from_lower_pole_m,b_abs_t,tau0_pa\n");
    for r in &run.currents {
        for &(s, b) in &r.gap_b {
            gap += &format!("{},{:.9e},{:.9e},{:.9e}\n", r.current_a, s, b, law.yield_stress(b));
        }
    }
    write_atomic(&out.join("gap_b.csv"), gap.as_bytes())
}

fn print(
    c: &Common,
    run: &ValveRun,
    outcome: &crate::report::valve_page::Outcome,
    damper: Option<&crate::valve::damper::DamperReport>,
    report: &str,
) -> Result<()> {
    let head = Headline {
        scene: &run.scene,
        fluid: &run.fluid,
        target_current_a: run.target_current_a,
        flow_rates_m3_s: &run.flow_rates_m3_s,
        tolerance: run.tolerance,
        currents: run
            .currents
            .iter()
            .map(|r| CurrentHeadline {
                current_a: r.current_a,
                b_centre_t: r.b_centre_t,
                tau0_centre_pa: r.tau0_centre_pa,
                pressure_drop_pa: r.models.iter().map(|m| (m.model.as_str(), m.pressure_drop_pa.as_slice())).collect(),
                relative_error: r.models.iter().map(|m| (m.model.as_str(), m.relative_error.as_slice())).collect(),
                choice: &r.choice,
            })
            .collect(),
        data: outcome.errors.to_vec(),
        fit: outcome.calibration,
        damper,
        timing: &run.timing,
        report: report.to_string(),
        conclusion: outcome.conclusion,
        particle: outcome.particle,
    };
    let mut t = Table::new(&[
        "current_a",
        "b_centre_t",
        "flow_rate_m3_s",
        "dp_reference_pa",
        "cheapest_within_tol",
        "its_error",
        "paper_c_poles_error",
    ]);
    for r in &run.currents {
        let reference = r.models.iter().find(|m| m.model == "f-duct-field").expect("reference");
        let paper = r.models.iter().find(|m| m.model == "c-poles").expect("paper's model");
        for (k, q) in run.flow_rates_m3_s.iter().enumerate() {
            let chosen = r.models.iter().find(|m| m.model == r.choice[k]).expect("chosen");
            t.row(vec![
                format!("{:.4}", r.current_a),
                format!("{:.4}", r.b_centre_t),
                format!("{q:.2e}"),
                format!("{:.4e}", reference.pressure_drop_pa[k]),
                r.choice[k].clone(),
                format!("{:.2e}", chosen.relative_error[k]),
                format!("{:.2e}", paper.relative_error[k]),
            ]);
        }
    }
    emit(c.format, &head, &t)?;
    if c.format == super::output::Format::Table {
        println!("\n{}", head.conclusion.join("\n"));
    }
    Ok(())
}

/// `--scene annular` (or an annular design): the axisymmetric annular valve (field → τ0(z) →
/// Δp(Q), the annular ladder) and the damper set against the annular-gap models; a design's
/// record (its mesh and mesh error) is made from the run by `design`.
pub fn annular(
    c: &Common,
    a: &ValveArgs,
    damper_path: &std::path::Path,
    scene: &Scene,
    design: Option<(&Design, &MeshRecord)>,
) -> Result<ExitCode> {
    use crate::valve::annular::{AnnularConfig, run};
    use crate::valve::damper::{DamperModel, report};
    let t = std::time::Instant::now();
    let law = super::flow_cmd::fluid_law(a.fluid.as_deref().unwrap_or(FLUID))?;
    let set = damper_set(a, damper_path)?;
    let mut cfg = AnnularConfig { viscosity: a.viscosity.unwrap_or(VISCOSITY), tolerance: a.tolerance, ..Default::default() };
    if let Some(i) = &a.currents {
        cfg.currents = i.clone();
    }
    if let Some(q) = cfg.flow_rates.iter().chain(cfg.currents.iter()).find(|v| !(v.is_finite() && **v >= 0.0)) {
        return Err(Error::Usage(format!("--currents: every current must be a finite number ≥ 0 A, got {q}")));
    }
    let field = run(scene, law.as_ref(), &cfg)?;
    let top = cfg.currents.iter().copied().fold(0.0, f64::max);
    let record = design.map(|(d, mesh)| d.record(scene, mesh, top)).transpose()?;
    let d = set.map(|s| report(&s, Some(DamperModel::Buckingham))).transpose()?;
    let out = super::output::out_dir(c, "valve");
    std::fs::create_dir_all(&out).map_err(|e| Error::io(&out, e))?;
    super::valve_design::write_record(&out, record.as_ref())?;
    let page = crate::report::valve_page::write_annular(&c.root, &out, &field, d.as_ref().ok_or(damper_path), record.as_ref())?;
    let mut table =
        Table::new(&["current_a", "b_max_t", "tau_mean_pa", "flow_rate_m3_s", "dp_reference_pa", "choice", "a_slit_mean_error"]);
    for r in &field.currents {
        for (k, q) in field.flow_rates_m3_s.iter().enumerate() {
            table.row(vec![
                format!("{}", r.current_a),
                format!("{:.4}", r.b_max_t),
                format!("{:.0}", r.tau_mean_pa),
                format!("{q:.2e}"),
                format!("{:.4e}", r.models[3].pressure_drop_pa[k]),
                r.choice[k].to_string(),
                format!("{:.2e}", r.models[0].relative_error[k]),
            ]);
        }
    }
    #[derive(Serialize)]
    struct Out<'a> {
        field: &'a crate::valve::annular::AnnularRun,
        damper: Option<&'a crate::valve::damper::DamperReport>,
    }
    emit(c.format, &Out { field: &field, damper: d.as_ref() }, &table)?;
    let dampers = match &d {
        Some(_) => " and the damper set".to_string(),
        None => format!(" (the damper set is not in this run: {} is absent; --data-dir)", damper_path.display()),
    };
    super::output::note(c, &format!("annular valve{dampers} in {:.1} s; report {}", t.elapsed().as_secs_f64(), page.display()));
    if let Some(d) = &record {
        super::output::note(c, &super::valve_design::summary(d));
    }
    Ok(ExitCode::SUCCESS)
}

/// The damper measurements: read when present; absent, an error if the user named the file,
/// else none (a clone without the third-party data folder), which the summary line says.
fn damper_set(a: &ValveArgs, path: &std::path::Path) -> Result<Option<crate::valve::damper::DamperSet>> {
    if path.exists() {
        return Ok(Some(crate::valve::damper::DamperSet::read(path)?));
    }
    if a.damper_data.is_some() {
        return Err(Error::io(path, std::io::Error::from(std::io::ErrorKind::NotFound)));
    }
    Ok(None)
}
