//! The particle page's rheology section: what `mrbench dem shear` wrote in `OUT/dem-shear/`
//! (read as [`ShearRecord`], the type that wrote it) — stress–strain curves at every field, the
//! yield stress against the field beside the fluid's measured curve with the low-field and
//! saturation limits, stress over yield stress against the Mason number, slabs of the sheared
//! chains, and what each point cost.

use super::{Record, read_csv, read_json};
use crate::dem::shear::StressSample;
use crate::dem::shear::chain::{affine_chain_peak_strain, affine_chain_stress};
use crate::dem::shear::record::ShearRecord;
use crate::error::Result;
use crate::flow::fluid::CarlsonJolly;
use crate::report::figure;
use crate::report::html::{Page, esc};
use crate::report::plot::{Chart, Legend, Style};
use crate::units::MU0;
use std::path::Path;

/// The measured yield stresses of MRF-132DG in the data folder (third-party, low confidence;
/// the file says so and why).
pub const MEASURED_FILE: &str = "draft_letter_MRF132DG_MRF140CG_tauy_vs_field_LOWCONFIDENCE.csv";

/// A row of [`MEASURED_FILE`].
#[derive(serde::Deserialize)]
struct Measured {
    fluid: String,
    #[serde(rename = "H_from_BH_curve_kA_per_m")]
    h_ka_per_m: f64,
    #[serde(rename = "tau_y_measured_Bingham_40C_kPa")]
    rheometer_kpa: f64,
    #[serde(rename = "tau_y_LORD_datasheet_kPa")]
    datasheet_kpa: f64,
}

fn measured(data_dir: &Path) -> Option<Vec<Measured>> {
    let mut r = csv::ReaderBuilder::new().comment(Some(b'#')).from_path(data_dir.join(MEASURED_FILE)).ok()?;
    let rows: Vec<Measured> = r.deserialize().collect::<std::result::Result<_, _>>().ok()?;
    Some(rows.into_iter().filter(|m| m.fluid == "MRF-132DG").collect())
}

pub(super) fn section(page: &mut Page, out: &Path, data_dir: &Path) -> Result<()> {
    page.heading("Rheology: the sheared particle model and its yield stress");
    let dir = out.join("dem-shear");
    let file = dir.join("shear.json");
    let record: Record<ShearRecord> = read_json(&file, "a sheared run (dem::shear::record::ShearRecord)");
    let missing = format!(
        "<b>Not in this folder yet.</b> <code>mrbench dem shear reference/dem/shear.toml --fields 2.5e4,5e4,1e5,2e5,4e5,8e5</code> \
         (about 1½ min on 2 cores: fixed dipoles, overdamped, so one run is scaled to every field; add \
         <code>--rates 250,1000,4000</code> for the Mason-number plot and the Bingham fits: three runs, about 8 min, most of it \
         the lowest rate's) writes <code>{}</code>.",
        esc(&file.display().to_string())
    );
    let Some(r) = record.or_say(page, &missing) else { return Ok(()) };
    page.para(&format!(
        "<code>{}</code>: {} spheres at φ = {:.3} between two rough walls (layers of {} held spheres each) normal to the field, \
         periodic across; {} dipoles; the top wall moves along the shear axis. Static yield stress = the peak of the particle \
         (virial) stress over the strain, smoothed over 0.02; the wall stress agrees with it (check \
         <code>dem/shear_wall_virial</code>: to round-off overdamped, within three standard errors with inertia). Read from <code>{}</code> ({}).",
        esc(&r.scene),
        r.mobile_spheres,
        r.volume_fraction,
        r.layer_spheres / 2,
        esc(&r.dipoles),
        esc(&dir.display().to_string()),
        super::when(&file),
    ));
    stress_strain(page, out, &dir, r)?;
    yield_curve(page, out, r, data_dir)?;
    mason(page, out, r)?;
    flow_curve(page, out, r)?;
    snapshots(page, r);
    cost(page, r);
    Ok(())
}

/// The particle stress against the strain at each field (the lowest rate of each).
fn stress_strain(page: &mut Page, out: &Path, dir: &Path, r: &ShearRecord) -> Result<()> {
    let mut c = Chart::new("Particle shear stress against strain, one curve per field", "strain γ", "τ (kPa)");
    c.log_y = true;
    let mut notes = Vec::new();
    for (k, f) in r.yield_stress.iter().enumerate() {
        let Some(p) =
            r.points.iter().find(|p| p.summary.field_a_per_m == f.field_a_per_m && p.summary.rate_per_s == f.lowest_rate_per_s)
        else {
            continue;
        };
        match read_csv::<StressSample>(&dir.join(&p.samples_csv), "stress samples (dem::shear::StressSample)") {
            Record::Read(s) => {
                let pts: Vec<(f64, f64)> =
                    s.iter().filter(|s| s.strain > 0.0 && s.virial_pa > 0.0).map(|s| (s.strain, s.virial_pa * 1e-3)).collect();
                c = c.series_in(&format!("{:.3e} A/m", f.field_a_per_m), pts, Style::Line, k);
            }
            Record::Missing => notes.push(format!("<code>{}</code> is missing", esc(&p.samples_csv))),
            Record::Bad(n) => notes.push(n),
        }
    }
    c.legend = Legend::Right;
    c.size = (1000, 520);
    figure(
        page,
        out,
        "dem_shear_stress_strain.png",
        &c,
        "The virial stress of the particles (dipole, contact and kinetic parts) against the wall's strain at each field's lowest rate; samples at τ ≤ 0 (the start, before the chains tilt) are left out of the log scale.",
    )?;
    if !notes.is_empty() {
        page.para(&notes.join("; "));
    }
    Ok(())
}

/// τ0(H), log–log: the particle model, the measured curve, and the two limits.
fn yield_curve(page: &mut Page, out: &Path, r: &ShearRecord, data_dir: &Path) -> Result<()> {
    let ka = |h: f64| h * 1e-3;
    let f = &r.yield_stress;
    let mut c = Chart::new("Static yield stress against the field", "H (kA/m)", "τ0 (kPa)");
    c.log_x = true;
    c.log_y = true;
    let dem: Vec<(f64, f64)> = f.iter().map(|f| (ka(f.field_a_per_m), f.static_yield_stress_pa * 1e-3)).collect();
    c = c.series_in(&format!("particle model, {} dipoles, φ = {:.2}", r.dipoles, r.volume_fraction), dem, Style::LinePoints, 0);
    let (h_lo, h_hi) =
        (f.iter().map(|f| f.field_a_per_m).fold(f64::INFINITY, f64::min), f.iter().map(|f| f.field_a_per_m).fold(0.0, f64::max));
    // from below the measured points (18 kA/m) to well into saturation
    let (g_lo, g_hi) = (h_lo.min(1.5e4), h_hi.max(9e5));
    let grid: Vec<f64> = (0..=60).map(|k| g_lo * (g_hi / g_lo).powf(k as f64 / 60.0)).collect();
    let at_phi = CarlsonJolly { volume_fraction: r.volume_fraction, carrier: 1.0, name: "at the model's φ" };
    c = c.series_in(
        &format!("Carlson–Jolly at φ = {:.2}", r.volume_fraction),
        grid.iter().map(|&h| (ka(h), at_phi.yield_stress_h(h) * 1e-3)).collect(),
        Style::Line,
        1,
    );
    let lord = CarlsonJolly::MRF_132DG;
    c = c.series_in(
        "Carlson–Jolly, MRF-132DG (φ = 0.32)",
        grid.iter().map(|&h| (ka(h), lord.yield_stress_h(h) * 1e-3)).collect(),
        Style::Dashed,
        1,
    );
    let mut measured_note = format!("<code>{MEASURED_FILE}</code> is not in the data folder, so no measured points are drawn.");
    if let Some(m) = measured(data_dir).filter(|m| !m.is_empty()) {
        c = c.series_in(
            "MRF-132DG, rheometer (40 °C, Bingham fit)",
            m.iter().map(|m| (m.h_ka_per_m, m.rheometer_kpa)).collect(),
            Style::Points,
            2,
        );
        c = c.series_in("MRF-132DG, datasheet", m.iter().map(|m| (m.h_ka_per_m, m.datasheet_kpa)).collect(), Style::Points, 3);
        measured_note = format!(
            "The measured points are third-party and of low confidence ({}: a manuscript's response to reviewers, shear mode, H from the maker's B–H curve).",
            esc(MEASURED_FILE)
        );
    }
    // τ0 ∝ H² through the lowest field: the point dipoles' linear-magnetisation limit
    if let Some(first) = f.first() {
        let t0 = first.static_yield_stress_pa;
        let line: Vec<(f64, f64)> = grid
            .iter()
            .filter(|&&h| h <= 4.0 * first.field_a_per_m)
            .map(|&h| (ka(h), t0 * (h / first.field_a_per_m).powi(2) * 1e-3))
            .collect();
        c = c.series_in("τ0 ∝ H² (linear magnetisation)", line, Style::Dashed, 4);
    }
    let ms = r.saturation_magnetisation_a_per_m;
    let peak = affine_chain_stress(affine_chain_peak_strain());
    let plateau = peak * r.volume_fraction * MU0 * ms * ms;
    if plateau.is_finite() {
        c = c.series_in(
            "plateau: affine chains at M = Ms",
            vec![(ka(grid[0]), plateau * 1e-3), (ka(grid[grid.len() - 1]), plateau * 1e-3)],
            Style::Dashed,
            5,
        );
    }
    c.legend = Legend::Right;
    c.size = (1000, 560);
    figure(
        page,
        out,
        "dem_shear_tau0_h.png",
        &c,
        "The particle model's static yield stress (the stress–strain peak) against the applied field, the Carlson–Jolly fit of LORD's measurements at the model's volume fraction and at MRF-132DG's, the low-field limit τ0 ∝ H² through the lowest field, and the saturation plateau.",
    )?;
    let rows: Vec<Vec<String>> = f
        .iter()
        .map(|f| {
            let cj = at_phi.yield_stress_h(f.field_a_per_m);
            vec![
                format!("{:.3e}", f.field_a_per_m),
                format!("{:.3e}", f.magnetisation_a_per_m),
                format!("{:.0}", f.static_yield_stress_pa),
                format!("{:.3}", f.static_yield_strain),
                format!("{:.4}", f.static_yield_stress_pa / (MU0 * f.magnetisation_a_per_m.powi(2))),
                format!("{cj:.0}"),
                format!("{:.3}", f.static_yield_stress_pa / cj),
                f.bingham.map_or("–".into(), |b| match b.yield_stress_stderr_pa {
                    e if e.is_finite() => format!("{:.0} ± {e:.0}", b.yield_stress_pa),
                    _ => format!("{:.0} (two rates: no error)", b.yield_stress_pa),
                }),
            ]
        })
        .collect();
    page.table(
        &[
            "H (A/m)",
            "M (A/m)",
            "τ0 static (Pa)",
            "at strain",
            "τ0/(μ0M²)",
            &format!("Carlson–Jolly at φ = {:.2} (Pa)", r.volume_fraction),
            "ratio",
            "dynamic τ_d, Bingham fit (Pa)",
        ],
        &rows,
    );
    page.para(&format!(
        "Point dipoles fall short of the measured curve at low field and would overshoot it at saturation. With fixed dipoles \
         the stress scales as μ0M² (the column τ0/(μ0M²) is constant where the similarity is exact), so τ0 goes as H² at low \
         field where the measured curve goes as H, and the particle model's plateau, {:.0} kPa by the affine chain model \
         (τ = (ζ(3)/8) φ μ0 M² γ(4 − γ²)/(1 + γ²)^(7/2), peak {peak:.4} φμ0M² at γ = {:.3}), lies far above the \
         fluid's saturation (Carlson–Jolly: {:.0} kPa at φ = {:.2}). Ginder & Davis (Appl. Phys. Lett. 65, 1994) trace both to \
         the contacts: the field concentrates in the gap between touching spheres, which saturate there first — what point \
         dipoles cannot have and the corrected pair model (exact linear two-sphere factors) only half has: it raises τ0 at \
         2e5 A/m from 0.221 to 0.570 of Carlson–Jolly's at φ = 0.32 (check <code>dem/shear_yield_measured</code>). \
         {measured_note}",
        plateau * 1e-3,
        affine_chain_peak_strain(),
        at_phi.yield_stress_h(1e9) * 1e-3,
        r.volume_fraction
    ));
    page.para(
        "Mutual dipoles (each moment in the field of all the others, on the φ = 0.32 box) reach 0.40 of Carlson–Jolly at \
         2e5 A/m: a peak of 16.4 kPa at a strain of 0.86 \
         (steady 12.8 kPa over strains 0.5–1; fixed dipoles from the same start and step give 9.2 and 7.6 kPa), at half the \
         scene's step (the full step chatters), for about 100× the cost of fixed dipoles (537 s against 5.1 s to a strain of 0.5; one seed, \
         <code>model = \"mutual\"</code>). At 1e5 A/m two runs from the same start, whose moments differ only within the \
         solve's tolerance (1e-10; the relaxed iteration, and Anderson mixing of depth 5 at half its cost), give peaks of 6.4 \
         and 7.7 kPa (at strains 0.74 and 0.90) and the same steady stress, 5.17 ± 0.18 and 5.24 ± 0.29 kPa: the path, not \
         the solver, decides a single run's peak, which is 0.24–0.29 of Carlson–Jolly against 0.10 for fixed dipoles. The \
         mutual gain grows from 1.8× to 2.3–2.8× as the spheres saturate less, and τ0 rises as H^1.1–1.4 between the two \
         fields (fixed dipoles: H^1.7; the measured curve: H^0.6). At 5e4 A/m the relaxed iteration does not converge at the \
         start within 1000 iterations (its residual falls by 0.9 % an iteration, 8.7e-7 at the last): near linear \
         magnetisation (χ = 5.25, no demagnetisation) a long touching chain's coupling 4ζ(3)β(a/d)³ is 1.05 (β = χ/3), so it \
         contracts only as far as the clusters are short. Anderson mixing (<code>mutual_anderson = 5</code>) converges there, \
         but the contacts that keep the Mason number and the overlaps of fixed dipoles (k_n ∝ M²) are too soft for the mutual \
         forces: the overlap passes 0.1 R at step 28.",
    );
    Ok(())
}

/// Steady stress over the static yield stress against the Mason number.
fn mason(page: &mut Page, out: &Path, r: &ShearRecord) -> Result<()> {
    let mut c = Chart::new(
        "Steady stress over the static yield stress against the Mason number",
        "Mason number Mn = 9ηγ̇/(2μ0M²)",
        "τ_steady / τ0",
    );
    c.log_x = true;
    let mut rates = 0;
    for (k, f) in r.yield_stress.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = r
            .points
            .iter()
            .filter(|p| p.summary.field_a_per_m == f.field_a_per_m && p.mason_number > 0.0)
            .map(|p| (p.mason_number, p.summary.steady_pa / f.static_yield_stress_pa))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        rates = rates.max(pts.len());
        c = c.series_in(&format!("{:.3e} A/m", f.field_a_per_m), pts, Style::LinePoints, k);
    }
    c.legend = Legend::Right;
    c.size = (1000, 480);
    figure(
        page,
        out,
        "dem_shear_mason.png",
        &c,
        "The particles' steady stress (the mean over the second half of the strain) over the field's static yield stress, against the Mason number of each run, one colour per field.",
    )?;
    let exact = r.points.iter().any(|p| p.scaled_from_a_per_m.is_some());
    page.para(&format!(
        "The Mason number is the ratio of the viscous drag on a sphere to the dipole force between two touching ones, \
         Mn = 9ηγ̇/(2μ0M²) with M the spheres' magnetisation: for linear spheres (M = 3βH) Klingenberg's ηγ̇/(2μ0β²H²) \
         (Klingenberg, Ulicny & Golden, J. Rheol. 51, 883, 2007). {} {}",
        if rates < 2 {
            "This run has one rate per field, so the chart shows one Mason number; <code>--rates</code> adds more."
        } else {
            ""
        },
        if exact {
            "Here the fields are scaled from one run by the similarity that is exact for fixed dipoles without inertia, so their \
             curves fall on one by construction: the chart shows the model's curve over Mn, and the collapse across fields is a \
             test only for a run with the fluid's own contacts at every field (<code>--scaling mason</code>) or with inertia. \
             With the scene's k_n at 1e5 and 2e5 A/m (check <code>dem/shear_mason_collapse</code>, φ = 0.32, seeds 1–3) the \
             steady stress over μ0M² is 0.0103 ± 0.0005 and 0.0107 ± 0.0002 at Mn = 4.1e-3, one curve within the seeds; at \
             Mn = 1.0e-3 the weaker field's is 10 % higher, its contacts being the stiffer against its dipole forces."
        } else {
            "Every point here was run, so curves that fall on one show the Mason number as the one parameter of the model; \
             with <code>--scaling mason</code> the contacts are the scene's at every field, so a field's curve parts from the \
             others where the contacts' stiffness against the dipole forces matters (10 % between 1e5 and 2e5 A/m at Mn = \
             1.0e-3 on the φ = 0.32 box, within the seeds at 4.1e-3: check <code>dem/shear_mason_collapse</code>)."
        }
    ));
    Ok(())
}

/// The steady stress against the shear rate at each field with two rates or more, its
/// Bingham fit drawn through them, and the peaks beside.
fn flow_curve(page: &mut Page, out: &Path, r: &ShearRecord) -> Result<()> {
    let fitted: Vec<_> = r.yield_stress.iter().filter_map(|f| f.bingham.map(|b| (f, b))).collect();
    if fitted.is_empty() {
        page.para(
            "No field here has two rates or more, so there is no flow curve: <code>--rates</code> runs the scene at several \
             shear rates and fits τ = τ_d + η_p γ̇ to the steady stresses of each field.",
        );
        return Ok(());
    }
    let mut c = Chart::new("Shear stress against the shear rate, one colour per field", "shear rate γ̇ (1/s)", "τ (kPa)");
    for (k, (f, b)) in fitted.iter().enumerate() {
        let at: Vec<_> = r.points.iter().filter(|p| p.summary.field_a_per_m == f.field_a_per_m).collect();
        let mut steady: Vec<(f64, f64)> =
            at.iter().map(|p| (p.summary.rate_per_s, (p.summary.steady_pa + p.summary.viscous_pa) * 1e-3)).collect();
        steady.sort_by(|a, b| a.0.total_cmp(&b.0));
        let peaks: Vec<(f64, f64)> = at.iter().map(|p| (p.summary.rate_per_s, p.summary.peak_pa * 1e-3)).collect();
        let top = steady.last().map_or(0.0, |p| p.0);
        let line = |g: f64| (g, (b.yield_stress_pa + b.plastic_viscosity_pa_s * g) * 1e-3);
        let h = f.field_a_per_m;
        c = c.series_in(&format!("{h:.3e} A/m: steady τ + ηγ̇"), steady, Style::Points, k);
        c = c.series_in(&format!("{h:.3e} A/m: Bingham fit"), vec![line(0.0), line(top)], Style::Dashed, k);
        c = c.series_in(&format!("{h:.3e} A/m: peak"), peaks, Style::LinePoints, k);
    }
    c.legend = Legend::Right;
    c.size = (1000, 480);
    figure(
        page,
        out,
        "dem_shear_flow_curve.png",
        &c,
        "Each field's steady stress (the particles' mean over the second half of the strain plus the carrier's ηγ̇) at each rate, \
         the Bingham line τ_d + η_p γ̇ fitted to them (dashed, drawn from γ̇ = 0: its intercept is the dynamic yield stress), and \
         the peak of each run's stress–strain curve.",
    )?;
    let ratios: Vec<String> = fitted
        .iter()
        .map(|(f, b)| {
            format!(
                "{:.2} at {:.3e} A/m (τ0 the peak at {} 1/s)",
                b.yield_stress_pa / f.static_yield_stress_pa,
                f.field_a_per_m,
                f.lowest_rate_per_s
            )
        })
        .collect();
    page.para(&format!(
        "The dynamic yield stress τ_d is the Bingham line's intercept, an extrapolation of the steady stresses to zero rate; \
         the static one τ0 is the peak of the stress–strain curve at the lowest rate, or of a quasi-static run \
         (<code>strain_step</code> and <code>relax_steps</code> in the scene's <code>[shear]</code>). Here τ_d/τ0 = {}. The \
         peak itself carries a viscous excess: on the φ = 0.32 box at 2e5 A/m (3 seeds, 4e-9 s) it falls from 9.1 kPa at \
         1000 1/s to 7.6 at 250 and 6.5 at 62.5 1/s, and quasi-statically to 5.9 ± 0.2 kPa (64 to 256 µs of relaxation per \
         0.01 of strain, no trend); the excess falls as γ̇^0.5–0.75, not as γ̇, so a straight line through the peaks of the \
         higher rates would put the static yield stress too high.",
        ratios.join(", ")
    ));
    Ok(())
}

fn snapshots(page: &mut Page, r: &ShearRecord) {
    let Some(p) = r.points.iter().find(|p| p.scaled_from_a_per_m.is_none() && p.snapshots.len() == 2) else { return };
    page.raw(&format!(
        "<figure><img src=\"dem-shear/{}\" width=\"45%\"> <img src=\"dem-shear/{}\" width=\"45%\"><figcaption>A slab one diameter \
         thick through the middle of the box at {:.3e} A/m and {:.3e} 1/s, at the start of the shear and at its end: one colour \
         per cluster of touching spheres within the slab, grey single spheres (the top and bottom rows are the walls' held \
         spheres).</figcaption></figure>",
        esc(&p.snapshots[0]),
        esc(&p.snapshots[1]),
        p.summary.field_a_per_m,
        p.summary.rate_per_s
    ));
}

fn cost(page: &mut Page, r: &ShearRecord) {
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .map(|p| {
            let s = &p.summary;
            vec![
                format!("{:.3e}", p.summary.field_a_per_m),
                format!("{:.3e}", p.summary.rate_per_s),
                format!("{:.2e}", p.mason_number),
                format!("{:.0}", s.peak_pa),
                format!("{:.0} ± {:.0}", s.steady_pa, s.steady_stderr_pa),
                s.steps.to_string(),
                match p.scaled_from_a_per_m {
                    Some(h) => format!("scaled from {h:.3e} A/m"),
                    None => format!("{:.1} s ({:.0} steps/s)", s.wall_s, s.steps_per_s),
                },
                p.stopped.clone().map_or("–".into(), |e| esc(&e)),
            ]
        })
        .collect();
    page.table(&["H (A/m)", "rate (1/s)", "Mn", "peak (Pa)", "steady (Pa)", "steps", "cost", "stopped"], &rows);
}
