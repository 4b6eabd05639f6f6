//! Speed of the gmsh reader (criterion): the committed valve mesh in each encoding, and a
//! generated 200k-node mesh in MSH 2.2 ASCII (the size the foundation issue sets a bound on).

use criterion::{Criterion, criterion_group};
use mrbench::mesh::{Mesh, PointLocator, ReadOptions, read_msh, write_msh22};
use std::hint::black_box;
use std::path::Path;

fn readers(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut g = c.benchmark_group("read_msh");
    for f in ["valve.msh", "valve_bin.msh", "valve_41.msh", "valve_41_bin.msh"] {
        let p = root.join("gmsh").join(f);
        g.bench_function(f, |b| b.iter(|| black_box(read_msh(&p, ReadOptions::default()).unwrap())));
    }
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.msh");
    write_msh22(&big, &Mesh::structured_rectangle(1.0, 1.0, 446, 446), &[]).unwrap();
    g.sample_size(10);
    g.bench_function("generated_200k_nodes.msh", |b| b.iter(|| black_box(read_msh(&big, ReadOptions::default()).unwrap())));
    g.finish();

    let mesh = read_msh(&root.join("gmsh/valve.msh"), ReadOptions::default()).unwrap();
    let tri = mesh.triangles().unwrap();
    c.bench_function("point_locator_build_valve", |b| b.iter(|| black_box(PointLocator::new(&mesh, tri))));
    let loc = PointLocator::new(&mesh, tri);
    c.bench_function("locate_101_points_across_gap", |b| {
        b.iter(|| {
            for k in 0..=100 {
                black_box(loc.locate([0.0, -1.5e-3 + 3e-3 * k as f64 / 100.0]));
            }
        })
    });
}

criterion_group!(benches, readers);
