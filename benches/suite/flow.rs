//! Speed of the flow models (criterion): a 200-point slit Δp(Q) curve for each yield
//! profile kind (the goal: well under a millisecond), and the 1 × 3 mm valve duct at
//! yield number τ0/(G H) = 0.2 by ALG2 at the two meshes that reach 1e-3 accuracy in Q
//! (P2 h = H/8 and P1 h = H/64, see the report's cost-against-accuracy chart; the bound is
//! one second), with the regularised Picard solver on the same P2 mesh beside it.

use criterion::{Criterion, criterion_group};
use mrbench::fem::Order;
use mrbench::flow::duct::{Alg2Params, Duct, PicardParams, Viscous, solve_regularised};
use mrbench::flow::rheology::BiViscous;
use mrbench::flow::slit::{Slit, YieldProfile};
use mrbench::mesh::Mesh;
use std::hint::black_box;

const GAP: f64 = 1e-3;
const WIDTH: f64 = 3e-3;
const LENGTH: f64 = 20e-3;
const MU: f64 = 0.112;
const TAU: f64 = 19.1e3;

fn slit_curves(c: &mut Criterion) {
    let slit = Slit { gap: GAP, width: WIDTH, length: LENGTH, viscosity: MU };
    let table: Vec<(f64, f64)> =
        (0..=20).map(|k| (0.5 * GAP * k as f64 / 20.0, TAU * (0.8 + 0.2 * (k as f64 / 20.0).powi(2)))).collect();
    let profiles = [
        ("constant", YieldProfile::constant(TAU)),
        ("quadratic", YieldProfile::quadratic(0.8 * TAU, TAU, GAP)),
        ("table_21_points", YieldProfile::table(&table).unwrap()),
    ];
    let mut g = c.benchmark_group("slit_dp_of_q_200_points");
    for (name, p) in &profiles {
        g.bench_function(*name, |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for k in 0..200 {
                    sum += slit.pressure_drop(p, 2.5e-5 * k as f64 / 199.0).unwrap();
                }
                black_box(sum)
            })
        });
    }
    g.finish();
}

fn duct(c: &mut Criterion) {
    let g_pa_m = TAU / (0.2 * GAP);
    let mut g = c.benchmark_group("duct_yield_number_0.2");
    g.sample_size(10);
    for (name, order, n) in [("alg2_p2_h8", Order::P2, 8usize), ("alg2_p1_h64", Order::P1, 64)] {
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 3 * n, n);
        g.bench_function(name, |b| {
            b.iter(|| {
                let d = Duct::new(&mesh, order, Viscous::Bingham { viscosity: MU }, |_, _| TAU).unwrap();
                black_box(d.solve_alg2(g_pa_m, &Alg2Params::default(), None).unwrap().flow_rate)
            })
        });
    }
    let mesh = Mesh::structured_rectangle(WIDTH, GAP, 24, 8);
    let law = BiViscous { viscosity: MU, yield_stress: TAU, ratio: 1e3 };
    g.bench_function("biviscous_1e3_picard_p2_h8", |b| {
        b.iter(|| {
            let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, |_, _| TAU).unwrap();
            black_box(solve_regularised(&d, &law, g_pa_m, &PicardParams::default()).unwrap().flow_rate)
        })
    });
    g.finish();
}

criterion_group!(benches, slit_curves, duct);
