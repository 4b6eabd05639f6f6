//! The slit models against independent high-order quadrature, their inverse, and their
//! limits.

use mrbench::flow::slit::{Slit, YieldProfile, Zone};

fn slit() -> Slit {
    Slit { gap: 1e-3, width: 3e-3, length: 20e-3, viscosity: 0.1 }
}

/// Reference Q: split [0, h/2] at `knots` and at every sign change of G s − τ0(s) (found by
/// dense sampling and bisection), then 10-point Gauss–Legendre on each piece — an
/// implementation independent of the model's closed-form roots.
fn reference_q(s: &Slit, tau: &dyn Fn(f64) -> f64, dp: f64, knots: &[f64]) -> f64 {
    let g = dp / s.length;
    let half = 0.5 * s.gap;
    let f = |x: f64| g * x - tau(x);
    let mut cuts: Vec<f64> = knots.iter().copied().filter(|k| *k > 0.0 && *k < half).collect();
    cuts.push(0.0);
    cuts.push(half);
    let n = 20_000;
    for i in 0..n {
        let (a, b) = (half * i as f64 / n as f64, half * (i + 1) as f64 / n as f64);
        if f(a) == 0.0 {
            cuts.push(a);
        } else if f(a).signum() != f(b).signum() {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if f(m).signum() == f(lo).signum() { lo = m } else { hi = m }
            }
            cuts.push(0.5 * (lo + hi));
        }
    }
    cuts.sort_by(f64::total_cmp);
    let (x, w) = gauss_legendre_10();
    let mut total = 0.0;
    for c in cuts.windows(2) {
        let (m, h) = (0.5 * (c[0] + c[1]), 0.5 * (c[1] - c[0]));
        for k in 0..10 {
            let t = m + h * x[k];
            total += h * w[k] * t * f(t).max(0.0);
        }
    }
    2.0 * s.width / s.viscosity * total
}

fn gauss_legendre_10() -> ([f64; 10], [f64; 10]) {
    let p = [0.1488743389816312, 0.4333953941292472, 0.6794095682990244, 0.8650633666889845, 0.9739065285171717];
    let w = [0.2955242247147529, 0.2692667193099963, 0.219086362515982, 0.1494513491505806, 0.0666713443086881];
    let mut xs = [0.0; 10];
    let mut ws = [0.0; 10];
    for i in 0..5 {
        xs[2 * i] = -p[i];
        xs[2 * i + 1] = p[i];
        ws[2 * i] = w[i];
        ws[2 * i + 1] = w[i];
    }
    (xs, ws)
}

/// Round-off of the closed forms: a few dozen operations on numbers of one scale.
const REL: f64 = 1e-12;

#[test]
fn closed_forms_match_quadrature() {
    let s = slit();
    for dp in [4.5e5, 6e5, 1e6, 3e6, 1e8] {
        let c = YieldProfile::constant(1e4);
        let r = reference_q(&s, &|_| 1e4, dp, &[]);
        let q = s.flow_rate(&c, dp);
        assert!((q - r).abs() <= REL * r, "constant dp={dp}: {q} vs {r}");

        let quad = YieldProfile::quadratic(6e3, 1.4e4, s.gap);
        let k = (1.4e4 - 6e3) / (0.5 * s.gap).powi(2);
        let r = reference_q(&s, &|x| 6e3 + k * x * x, dp, &[]);
        let q = s.flow_rate(&quad, dp);
        assert!((q - r).abs() <= REL * r.max(1e-300), "quadratic dp={dp}: {q} vs {r}");

        let pts = [(0.0, 1.2e4), (1e-4, 1.1e4), (2.5e-4, 6e3), (4e-4, 9e3), (5e-4, 1.6e4)];
        let table = YieldProfile::table(&pts).unwrap();
        let lin = |x: f64| {
            let w = pts.windows(2).find(|w| x <= w[1].0).unwrap();
            w[0].1 + (x - w[0].0) * (w[1].1 - w[0].1) / (w[1].0 - w[0].0)
        };
        let knots: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let r = reference_q(&s, &lin, dp, &knots);
        let q = s.flow_rate(&table, dp);
        assert!((q - r).abs() <= REL * r.max(1e-300), "table dp={dp}: {q} vs {r}");
    }
}

#[test]
fn inverse_is_exact_over_twelve_decades_of_flow_rate() {
    let s = slit();
    for profile in [YieldProfile::constant(1e4), YieldProfile::quadratic(6e3, 1.4e4, s.gap), YieldProfile::constant(0.0)] {
        let onset = s.onset_pressure_drop(&profile);
        let mut decades = (f64::INFINITY, 0.0f64);
        // Δp from just above onset to far above it: Q spans > 12 decades
        for k in 0..60 {
            let dp =
                if onset > 0.0 { onset * (1.0 + 10f64.powf(-7.0 + 0.2 * k as f64)) } else { 10f64.powf(-2.0 + 0.25 * k as f64) };
            let q = s.flow_rate(&profile, dp);
            assert!(q > 0.0);
            decades = (decades.0.min(q), decades.1.max(q));
            let back = s.pressure_drop(&profile, q).unwrap();
            assert!((back - dp).abs() <= REL * dp, "{profile:?} dp {dp} → Q {q} → dp {back}");
        }
        assert!(decades.1 / decades.0 > 1e12, "span {:e}", decades.1 / decades.0);
    }
}

#[test]
fn pressure_drop_is_monotone_and_tends_to_newtonian() {
    let s = slit();
    let p = YieldProfile::constant(1e4);
    let mut last = 0.0;
    for k in 0..100 {
        let q = 1e-12 * 10f64.powf(0.1 * k as f64);
        let dp = s.pressure_drop(&p, q).unwrap();
        assert!(dp > last);
        last = dp;
    }
    // huge Q: Δp → Newtonian + 3τ0 L/h (the Buckingham asymptote)
    let q = 1e3;
    let newt = 12.0 * s.viscosity * q * s.length / (s.width * s.gap.powi(3));
    let asym = newt + 3.0 * 1e4 * s.length / s.gap;
    let dp = s.pressure_drop(&p, q).unwrap();
    assert!((dp - asym).abs() <= 1e-9 * asym, "{dp} vs {asym}");
}

#[test]
fn velocity_profile_zones() {
    let s = slit();
    let p = YieldProfile::constant(1e4);
    let dp = 1e6;
    let prof = s.velocity_profile(&p, dp, 201);
    let centre = prof[100];
    assert_eq!(centre.zone, Zone::Plug);
    assert_eq!(prof[0].u_m_s, 0.0);
    assert_eq!(prof[0].zone, Zone::Yielded);
    // plug velocity: G (h/2 − s0)² / 2μ with s0 = τ0/G
    let g = dp / s.length;
    let s0 = 1e4 / g;
    let up = g * (0.5 * s.gap - s0).powi(2) / (2.0 * s.viscosity);
    assert!((centre.u_m_s - up).abs() <= 1e-12 * up);
    let plug = prof.iter().filter(|p| p.zone != Zone::Yielded).count() as f64 / 201.0;
    assert!((plug - s.plug_fraction(&p, dp)).abs() < 2.0 / 201.0);
    // a profile stiff at the walls leaves stagnant layers there
    let walls = YieldProfile::quadratic(1e3, 5e4, s.gap);
    let pr = s.velocity_profile(&walls, 1e6, 101);
    assert_eq!(pr[0].zone, Zone::Stagnant);
    assert_eq!(pr[50].zone, Zone::Plug);
    assert!(pr.iter().any(|p| p.zone == Zone::Yielded));
}

#[test]
fn bad_profiles_are_rejected_with_the_row() {
    assert!(YieldProfile::table(&[(0.0, 1.0)]).unwrap_err().contains("at least 2"));
    assert!(YieldProfile::table(&[(1e-4, 1.0), (2e-4, 1.0)]).unwrap_err().contains("s = 0"));
    let e = YieldProfile::table(&[(0.0, 1.0), (2e-4, 1.0), (1e-4, 2.0)]).unwrap_err();
    assert!(e.contains("row 3"), "{e}");
    let e = YieldProfile::table(&[(0.0, 1.0), (2e-4, f64::NAN)]).unwrap_err();
    assert!(e.contains("row 2"), "{e}");
}
