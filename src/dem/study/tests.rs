#[test]
fn a_whole_test_record_keeps_one_run_per_model_and_start() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dem/paper_8ms.json");
    let run = |model: &str, seed: u64, wall_s: f64| WholeTestRun {
        model: model.into(),
        seed,
        steps: 500_000,
        wall_s,
        score: Some(1.0),
        threshold: 2.5,
        within_spread: true,
        worst: "w".into(),
        date: "d".into(),
        machine: "m".into(),
    };
    record_whole_test_run(&path, run("b", 2, 1.0)).unwrap();
    record_whole_test_run(&path, run("a", 1, 2.0)).unwrap();
    let all = record_whole_test_run(&path, run("b", 2, 3.0)).unwrap();
    assert_eq!(all, vec![run("a", 1, 2.0), run("b", 2, 3.0)]);
    std::fs::write(&path, "{").unwrap();
    let e = record_whole_test_run(&path, run("a", 1, 2.0)).unwrap_err().to_string();
    assert!(e.contains("paper_8ms.json") && e.contains("not a list of whole-test runs"), "{e}");
}

use super::*;

fn paper() -> Scene {
    Scene::read(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/dem/paper.toml")).unwrap()
}

/// `start_shift_m` moves sphere 0 of the start along x by that much and nothing else, and
/// the run goes on from there.
#[test]
fn a_shifted_start_moves_sphere_zero_alone() {
    let scene = paper();
    let guard = study_guard(&scene, &Material::of(&scene), 10.0);
    let plain = ModelSpec::verlet("plain".into(), &scene, 1, 20);
    let shift = 1e-9;
    let moved = ModelSpec { start_shift_m: shift, ..plain.clone() };
    let (a, b) = (model_run(&scene, &guard, &plain, 10).unwrap(), model_run(&scene, &guard, &moved, 10).unwrap());
    let (pa, pb) = (a.initial_state.unwrap(), b.initial_state.unwrap());
    assert_eq!(pb.x[0][0], pa.x[0][0] + shift);
    assert_eq!((&pb.x[1], &pb.x[2], &pb.x[0][1..]), (&pa.x[1], &pa.x[2], &pa.x[0][1..]));
    assert_eq!((a.steps_done, b.steps_done), (20, 20));
    assert!(b.stopped.is_none());
}

#[test]
fn a_chain_is_stable_well_below_its_estimate_and_not_far_above() {
    let scene = paper();
    let mat = Material::of(&scene);
    let guard = study_guard(&scene, &mat, 10.0);
    let law = scene.inter.contact;
    let est = mat.chain_limits(&law, 4, false);
    let make = || chain_system(&scene, 4, false, law, mat.v_ref, 1);
    assert!(probe(make(), IntegratorKind::Verlet, 0.5 * est.verlet_stable_s, 1000, &guard).stable);
    assert!(!probe(make(), IntegratorKind::Verlet, 2.0 * est.verlet_stable_s, 1000, &guard).stable);
    assert!(probe(make(), IntegratorKind::Overdamped, 0.5 * est.overdamped_stable_s, 1000, &guard).stable);
    assert!(!probe(make(), IntegratorKind::Overdamped, 2.0 * est.overdamped_stable_s, 1000, &guard).stable);
}
