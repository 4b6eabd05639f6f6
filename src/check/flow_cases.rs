//! Validation cases of the flow models against exact results.

use super::{Case, Ctx, Family, Rows, Source};
use crate::error::Result;
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, Viscous, rectangle_arrest_gradient, rectangle_newtonian_flow_rate};
use crate::flow::slit::{Slit, YieldProfile};
use crate::mesh::{Mesh, ReadOptions, read_msh};
use crate::reference::Tolerance;

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "flow/slit_inverse",
            family: Family::Flow,
            description: "Buckingham and quadratic modified-Buckingham Δp(Q(Δp)) = Δp from 1e-7 above the yield onset to 1e5 times it (Q over > 12 decades).",
            run: slit_inverse,
        },
        Case {
            name: "flow/slit_limits",
            family: Family::Flow,
            description: "Newtonian limit (τ0 = 0) and the Buckingham asymptote Δp → 12μQL/(wh³) + 3τ0L/h at large Q.",
            run: slit_limits,
        },
        Case {
            name: "flow/duct_newtonian_p2",
            family: Family::Flow,
            description: "Newtonian flow rate of the 3 × 1 mm duct, P2 on a 24 × 8 mesh (705 DOFs), against the Boussinesq series.",
            run: duct_newtonian,
        },
        Case {
            name: "flow/duct_arrest_square",
            family: Family::Flow,
            description: "Bingham flow in a square duct (gmsh/duct_square.msh) stops when τ0/(G a) > 1/(2 + √π): Q/Q_N at 0.95 and 1.05 of the critical yield stress.",
            run: duct_arrest,
        },
    ]
}

fn rel(r: f64, why: &str) -> Tolerance {
    Tolerance { abs: None, rel: Some(r), why: why.into() }
}

fn slit() -> Slit {
    Slit { gap: 1e-3, width: 3e-3, length: 20e-3, viscosity: 0.1 }
}

fn slit_inverse(_: &Ctx, rows: &mut Rows) -> Result<()> {
    let s = slit();
    for (name, p) in [("buckingham", YieldProfile::constant(1e4)), ("quadratic", YieldProfile::quadratic(6e3, 1.4e4, s.gap))] {
        let onset = s.onset_pressure_drop(&p);
        let mut worst: f64 = 0.0;
        for k in 0..61 {
            let dp = onset * (1.0 + 10f64.powf(-7.0 + 0.2 * k as f64));
            let back = s.pressure_drop(&p, s.flow_rate(&p, dp))?;
            worst = worst.max((back - dp).abs() / dp);
        }
        rows.compare(
            &format!("{name}: max |Δp(Q(Δp)) − Δp|/Δp"),
            "1",
            worst,
            0.0,
            &Tolerance {
                abs: Some(1e-12),
                rel: None,
                why: "closed forms and a root to the last bit: a few dozen roundings".into(),
            },
            Source::Exact,
        );
    }
    Ok(())
}

fn slit_limits(_: &Ctx, rows: &mut Rows) -> Result<()> {
    let s = slit();
    let dp = 1e5;
    let exact = s.width * s.gap.powi(3) * (dp / s.length) / (12.0 * s.viscosity);
    rows.compare(
        "newtonian Q at Δp = 1e5 Pa",
        "m³/s",
        s.flow_rate(&YieldProfile::constant(0.0), dp),
        exact,
        &rel(4.0 * f64::EPSILON, "same formula, 4ε"),
        Source::Exact,
    );
    let q = 1e3;
    let asym = 12.0 * s.viscosity * q * s.length / (s.width * s.gap.powi(3)) + 3.0 * 1e4 * s.length / s.gap;
    // the next term of the expansion is O(φ³) = O((τ0 / (G h))³) relative: ~1e-20 here
    rows.compare(
        "buckingham Δp at Q = 1e3 m³/s vs asymptote",
        "Pa",
        s.pressure_drop(&YieldProfile::constant(1e4), q)?,
        asym,
        &rel(1e-12, "asymptote exact to O(φ³) ≈ 1e-20; round-off"),
        Source::Exact,
    );
    Ok(())
}

fn duct_newtonian(_: &Ctx, rows: &mut Rows) -> Result<()> {
    let (w, h, mu, g) = (3e-3, 1e-3, 0.1, 1e7);
    let mesh = Mesh::structured_rectangle(w, h, 24, 8);
    let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: mu }, |_, _| 0.0)
        .map_err(|e| crate::Error::solver("duct_newtonian", e))?;
    let q = d.flow_rate_of(&d.newtonian(g, mu).map_err(|e| crate::Error::solver("duct_newtonian", e))?);
    rows.compare(
        "Q, P2, h = H/8",
        "m³/s",
        q,
        rectangle_newtonian_flow_rate(w, h, g, mu),
        &rel(1e-4, "discretisation: P2 error ~h^3.7 (tests/models/flow_duct.rs), 7e-5 at h = H/8"),
        Source::Exact,
    );
    Ok(())
}

fn duct_arrest(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    super::fresh_record(&ctx.root, "gmsh/duct_square")?;
    let mesh = read_msh(&ctx.root.join("gmsh/duct_square.msh"), ReadOptions::default())?;
    let (a, mu) = (1e-3, 0.1);
    let gc = rectangle_arrest_gradient(a, a, 1.0);
    let qn = rectangle_newtonian_flow_rate(a, a, gc, mu);
    let params = Alg2Params { tolerance: 1e-7, ..Default::default() };
    for f in [0.95, 1.05] {
        let d = Duct::new(&mesh, Order::P1, Viscous::Bingham { viscosity: mu }, move |_, _| f)
            .map_err(|e| crate::Error::solver("duct_arrest", e))?;
        let s = d.solve_alg2(gc, &params, None).map_err(|e| crate::Error::solver("duct_arrest", e))?;
        let ratio = s.flow_rate / qn;
        if f > 1.0 {
            rows.compare(
                "Q/Q_N at 1.05 τ0,c (arrested)",
                "1",
                ratio,
                0.0,
                &Tolerance { abs: Some(10.0 * params.tolerance), rel: None, why: "zero to 10× the ALG2 tolerance".into() },
                Source::Exact,
            );
        } else {
            rows.at_least(
                "Q/Q_N at 0.95 τ0,c (flowing), lower bound",
                "1",
                ratio,
                1e-3,
                "flowing: 1e4× above the solver tolerance",
                Source::Exact,
            );
        }
    }
    Ok(())
}
