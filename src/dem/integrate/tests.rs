/// The Verlet halves of every instruction set the CPU has (AVX from AVX2 on) give the
/// portable loops' bits.
#[test]
fn verlet_halves_give_the_same_bits_on_every_instruction_set() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let sc = crate::dem::scene::Scene::read(path).unwrap();
    let mut a = crate::dem::run::build(&sc, None).unwrap();
    a.compute_forces(crate::dem::system::ForceTerms { drag: true, contact_damping: true }).unwrap();
    // Spheres of different masses, moving: every lane its own factor.
    for i in 0..a.p.len() {
        a.p.mass[i] *= 1.0 + 0.37 * ((i * 7) % 11) as f64;
        for k in 0..3 {
            a.p.v[k][i] = 1e-3 * (((i + k) * 13) % 17) as f64 - 8e-3;
        }
    }
    for isa in crate::dem::isa::Isa::available() {
        let (mut a, mut b) = (a.clone(), a.clone());
        b.set_isa(isa);
        for _ in 0..3 {
            super::verlet::kick_drift_loop(&mut a, sc.dt);
            super::kick_drift(&mut b, sc.dt);
            assert!(a.p.x == b.p.x && a.p.v == b.p.v, "kick and drift, {isa}");
            super::verlet::kick_loop(&mut a, sc.dt);
            super::kick(&mut b, sc.dt);
            assert!(a.p.v == b.p.v, "kick, {isa}");
        }
    }
    assert!(a.p.v[0].iter().any(|&v| v != 0.0) && a.f.iter().any(|f| f[0] != 0.0));
}

#[test]
fn all_finite_sees_every_nan_and_infinity() {
    let ok = [0.0, -0.0, 1.0, -3.5e300, f64::MIN_POSITIVE / 8.0, f64::MAX, f64::MIN];
    // Lengths below, at and past the vector chunks of eight, a bad value at every place.
    for len in 0..=21 {
        let v: Vec<f64> = ok.iter().copied().cycle().take(len).collect();
        assert!(super::all_finite(&v), "length {len}");
        for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in 0..len {
                let mut w = v.clone();
                w[at] = bad;
                assert!(!super::all_finite(&w), "{bad} at {at} of {len}");
            }
        }
    }
}

#[test]
fn max_speed2_is_the_largest_at_every_place() {
    for n in 0..=11 {
        for at in 0..n {
            let v: Vec<f64> = (0..n).map(|i| if i == at { -7.0 } else { 0.5 + 0.1 * i as f64 }).collect();
            let (vy, vz): (Vec<f64>, Vec<f64>) = ((0..n).map(|i| 0.01 * i as f64).collect(), vec![0.2; n]);
            let want = (0..n).map(|i| v[i] * v[i] + vy[i] * vy[i] + vz[i] * vz[i]).fold(0.0, f64::max);
            assert_eq!(super::max_speed2(&v, &vy, &vz), want, "n {n}, fastest at {at}");
        }
    }
    assert_eq!(super::max_speed2(&[], &[], &[]), 0.0);
}
