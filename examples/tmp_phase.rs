use mrbench::dem::{bench, run, scene::Scene, system::ForceTerms};
fn main() {
    let s = Scene::read(std::path::Path::new("reference/dem/paper.toml")).unwrap();
    for cut in [4.0, 6.0] {
        let sc = bench::with_cutoff(&s, Some(cut));
        let mut sys = run::build(&sc, None).unwrap();
        let terms = ForceTerms { drag: true, contact_damping: true };
        bench::time_steps(&mut sys, sc.dt, 3000).unwrap();
        let reps = 3000;
        let mut best = [f64::INFINITY; 2];
        for _ in 0..5 {
            let t = std::time::Instant::now();
            for _ in 0..reps {
                sys.compute_forces(terms).unwrap();
            }
            best[0] = best[0].min(t.elapsed().as_secs_f64() / reps as f64 * 1e6);
            let t = std::time::Instant::now();
            for _ in 0..reps {
                sys.magnetic_forces().unwrap();
            }
            best[1] = best[1].min(t.elapsed().as_secs_f64() / reps as f64 * 1e6);
        }
        println!(
            "{cut} d: compute_forces {:.1} µs, magnetic alone {:.1} µs, contacts {} walls {}",
            best[0],
            best[1],
            sys.list.contact.len(),
            sys.list.walls.len()
        );
    }
}
