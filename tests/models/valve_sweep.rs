//! The design map's logic (`mrbench valve --sweep`): a thin wide slit needs no more than a slit
//! model, the paper's 3 × 1 mm section needs the duct, every operating point lands on the map
//! with its Bingham number, the slit's error with no field is the exact rectangular duct's, and a
//! bad key or value is refused naming the key.

use mrbench::flow::duct::rectangle_newtonian_flow_rate;
use mrbench::flow::fluid::CarlsonJolly;
use mrbench::valve::ValveConfig;
use mrbench::valve::design::Mesher;
use mrbench::valve::sweep::{self, Base, SweepAxis, SweepRun, SweepSpec, map};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The settings of the runs here: the valve's defaults with two flow rates and a duct mesh of
/// 6 cells across the narrow side (the reference's own error, 1 % at 0.5 × 20 mm, is added to
/// the margins below).
fn config() -> ValveConfig {
    ValveConfig { flow_rates: vec![5e-6, 2.5e-5], duct_cells: 6, ..Default::default() }
}

fn spec(axes: Vec<SweepAxis>) -> SweepSpec {
    let cfg = config();
    SweepSpec {
        base: "reference/designs/wide_core.toml".into(),
        base_sha256: String::new(),
        axes,
        mesher: Mesher::Builtin,
        fluid: "MRF-132DG".into(),
        viscosity_flag_pa_s: None,
        currents_a: None,
        flow_rates_m3_s: cfg.flow_rates.clone(),
        target_b_t: cfg.target_b,
        tolerance: cfg.tolerance,
        duct_cells: cfg.duct_cells,
        target_dp_pa: 1e6,
        version: "test".into(),
    }
}

fn axis(key: &str, values: &[f64]) -> SweepAxis {
    SweepAxis { key: key.into(), values: values.to_vec() }
}

/// One design of the wide-core base with the channel `gap` × `width` mm (the field mesh at
/// gap / 12, coarser than the base's gap / 30: B's mesh error at the channel centre is then
/// 3e-4 at 0.5 × 20 mm and 8e-3 at 3 × 1 mm by the design run's h/2 check, and every model of
/// the choice reads the same field).
fn one(gap: f64, width: f64) -> SweepRun {
    let base = Base::read(&root().join("reference/designs/wide_core.toml"), &root()).unwrap();
    let s = spec(vec![axis("channel.gap_mm", &[gap]), axis("channel.width_mm", &[width]), axis("mesh.gap_divisions", &[12.0])]);
    let designs = sweep::designs(&base, &s, &root()).unwrap();
    sweep::run(&s, &designs, &CarlsonJolly::MRF_132DG, &config(), None, &|_, _| {}).unwrap()
}

#[test]
fn a_thin_wide_slit_picks_a_slit_rung_and_the_papers_section_the_duct() {
    let tol = config().tolerance;
    for (gap, width, slit) in [(0.5, 20.0, true), (3.0, 1.0, false)] {
        let run = one(gap, width);
        let d = &run.designs[0];
        let s = d.solved().unwrap_or_else(|| panic!("{gap} × {width} mm: {:?}", d.outcome));
        assert!((d.aspect_ratio - gap / width).abs() <= 4.0 * f64::EPSILON * d.aspect_ratio);
        // the verdicts below hold with the reference's own error (its h/2 check) added
        let reference = s.reference_error.unwrap();
        let (slits, ducts) = map::slit_duct_counts(s);
        let worst = map::best_slit_worst_error(s);
        if slit {
            assert_eq!(ducts, 0, "{gap} × {width} mm chose the duct somewhere: {:#?}", s.currents);
            assert!(worst + reference <= tol, "{gap} × {width} mm: the closest slit is {worst:e} off");
        } else {
            assert_eq!(slits, 0, "{gap} × {width} mm chose a slit somewhere: {:#?}", s.currents);
            // every slit reading misses at every point, by more than thrice the tolerance
            let least = s
                .currents
                .iter()
                .flat_map(|c| {
                    (0..c.choice.len()).map(move |k| {
                        c.models
                            .iter()
                            .filter(|m| map::is_slit(&m.model))
                            .map(|m| m.relative_error[k])
                            .fold(f64::INFINITY, f64::min)
                    })
                })
                .fold(f64::INFINITY, f64::min);
            assert!(least - reference > 3.0 * tol, "{gap} × {width} mm: a slit model comes within {least:e} ({reference:e})");
        }
        // every operating point is on the map, its Bingham number from its own numbers
        let points = map::points(&run);
        assert_eq!(points.len(), s.currents.len() * config().flow_rates.len());
        for c in &s.currents {
            for (k, &q) in config().flow_rates.iter().enumerate() {
                let bi = c.tau0_mean_pa * (width * 1e-3) * (gap * 1e-3).powi(2) / (s.viscosity_pa_s * q);
                assert!((c.bingham[k] - bi).abs() <= 1e-12 * bi.max(1.0), "Bi {} against {bi}", c.bingham[k]);
            }
        }
        assert_eq!(s.currents[0].current_a, 0.0);
        assert!(s.currents[0].bingham.iter().all(|&b| b == 0.0), "no field, Bi = 0");
        // With no field the fluid is Newtonian: the closest slit reading (the thin side as its
        // gap) misses the duct by 1 − Q_rect/Q_slit, the Boussinesq series. The duct's own error
        // bounds the difference: P2 on square cells converges as h^3.7 with 7e-5 at 8 cells
        // across the thin side (flow/duct_newtonian_p2), so 7e-5·(8/6)^3.7 = 2.0e-4 at 6, plus
        // the interior point's tolerance on Q.
        let (thin, wide) = (gap.min(width) * 1e-3, gap.max(width) * 1e-3);
        let series = 1.0 - 12.0 * rectangle_newtonian_flow_rate(thin, wide, 1.0, 1.0) / (wide * thin.powi(3));
        let bound = 7e-5 * (8.0f64 / config().duct_cells as f64).powf(3.7) + config().duct_tolerance;
        for k in 0..config().flow_rates.len() {
            let closest = s.currents[0]
                .models
                .iter()
                .filter(|m| map::is_slit(&m.model))
                .map(|m| m.relative_error[k])
                .fold(f64::INFINITY, f64::min);
            assert!(
                (closest - series).abs() <= bound,
                "{gap} × {width} mm, no field: the closest slit is {closest:e} off, the series says {series:e} (bound {bound:e})"
            );
        }
    }
}

#[test]
fn designs_are_every_combination_in_index_order_and_bad_keys_are_named() {
    let base = Base::defaults(&root());
    let s = spec(vec![axis("channel.gap_mm", &[1.0, 2.0, 3.0]), axis("channel.width_mm", &[1.0, 2.0])]);
    let designs = sweep::designs(&base, &s, &root()).unwrap();
    assert_eq!(designs.len(), 6);
    for (i, d) in designs.iter().enumerate() {
        let mrbench::valve::design::Family::Planar(p) = &d.family else { panic!("planar") };
        let v = s.values_of(i);
        assert_eq!((p.g, p.wc), (v[0] * 1e-3, v[1] * 1e-3), "design {i}");
        // the gap's element size follows the gap, as the file's would
        assert_eq!(p.hf, p.g / 30.0);
    }
    assert_eq!(s.values_of(3), vec![2.0, 2.0]);
    let err = |keys: &[(&str, f64)]| base.design(keys, &root()).unwrap_err();
    assert!(err(&[("channel.gapmm", 1.0)]).contains("unknown field `gapmm`"), "{}", err(&[("channel.gapmm", 1.0)]));
    assert!(err(&[("gap_mm", 1.0)]).contains("TABLE.KEY"));
    assert!(err(&[("channel.gap_mm", -1.0)]).starts_with("channel.gap_mm: expected a number of mm"));
    assert!(err(&[("coil.turns", 140.5)]).contains("expected a whole number") || err(&[("coil.turns", 140.5)]).contains("i64"));
    // a width the default core's 10 mm limb cannot hold
    assert!(err(&[("channel.width_mm", 20.0)]).starts_with("channel.width_mm: the channel (20 mm)"));
}
