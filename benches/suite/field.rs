//! Speed of the field solver (criterion): the nonlinear valve scene at 5 A, Newton to 1e-10,
//! on the committed coarse, default and fine meshes (gmsh/valve*.msh); the problem set-up
//! (DOF map, pattern, symbolic factorisation) and the solve timed apart. `mrbench bench
//! field` times the same against GetDP on meshes up to ~800k DOFs.

use criterion::{Criterion, criterion_group};
use mrbench::field::FieldParams;
use mrbench::field::scene::Scene;
use std::hint::black_box;
use std::path::Path;

fn valve(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene_path = root.join("reference/scenes/valve_nonlinear.toml");
    let mut g = c.benchmark_group("field_valve_nonlinear_5A");
    g.sample_size(10);
    for m in ["valve_coarse", "valve", "valve_fine"] {
        let scene = Scene::read_with_mesh(&scene_path, Some(&root.join(format!("gmsh/{m}.msh")))).unwrap();
        let scale = 5.0 / scene.max_current();
        g.bench_function(format!("{m}/setup"), |b| b.iter(|| black_box(scene.problem().unwrap().dofs())));
        let p = scene.problem().unwrap();
        let mut chol = p.solver().unwrap();
        g.bench_function(format!("{m}/newton"), |b| {
            b.iter(|| black_box(p.solve_with(&mut chol, scale, &FieldParams::default(), None).unwrap().info.iterations))
        });
    }
    g.finish();
}

criterion_group!(benches, valve);
