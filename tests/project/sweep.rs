//! The design map's shards as a batch scheduler runs them (`mrbench valve --sweep … --shard
//! K/N`, then `--merge-sweep`): two shards in folders of their own, merged, are the run of
//! every design — the same designs, choices and numbers, timings aside — and a set of shard
//! files that is not one sweep's whole is refused naming the file.

use mrbench::valve::sweep::{Outcome, SweepRun};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn mrbench(args: &[&str], out: &Path) -> Output {
    let mut all = vec!["-q", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    Command::new(env!("CARGO_BIN_EXE_mrbench")).args(&all).current_dir(root()).env("CI", "true").output().unwrap()
}

fn ok(o: &Output, what: &str) {
    assert_eq!(o.status.code(), Some(0), "{what}: {}", String::from_utf8_lossy(&o.stderr));
}

/// The first line of stderr without mrbench's `error:` prefix, and the exit code 2.
fn refused(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let e = String::from_utf8_lossy(&o.stderr);
    e.lines().next().unwrap_or("").trim_start_matches("mrbench: error: ").to_string()
}

fn read(path: &Path) -> SweepRun {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Three designs of the paper's valve, gap 1, 2, 3 mm, at 0 and 3 A and one flow rate, on a
/// coarse duct: a few seconds a run.
const SWEEP: &[&str] = &[
    "valve",
    "--sweep",
    "channel.gap_mm=1,2,3",
    "--currents",
    "0,3",
    "--flow-rates",
    "1e-5",
    "--duct-cells",
    "4",
    "--mesher",
    "builtin",
];

/// The run with its timings (wall times, the models' costs) zeroed: what two runs of the same
/// designs share.
fn without_timings(mut r: SweepRun) -> SweepRun {
    r.seconds = 0.0;
    r.merged_shards = None;
    for d in &mut r.designs {
        d.seconds = 0.0;
        if let Outcome::Solved(s) = &mut d.outcome {
            s.valve_s = 0.0;
            s.currents.iter_mut().flat_map(|c| c.models.iter_mut()).for_each(|m| m.cost_s = 0.0);
        }
    }
    r
}

/// Every number of `a` and `b` equal to round-off (1e-12 relative), everything else equal.
fn assert_same(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12 * x.abs().max(y.abs()), "{at}: {x} against {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}: lengths");
            for (k, (x, y)) in x.iter().zip(y).enumerate() {
                assert_same(x, y, &format!("{at}[{k}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}: keys");
            for (k, v) in x {
                assert_same(v, &y[k], &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

#[test]
fn two_shards_merged_are_the_run_of_every_design_and_bad_shard_sets_are_refused() {
    let dirs: Vec<tempfile::TempDir> = (0..4).map(|_| tempfile::tempdir().unwrap()).collect();
    let [whole, a, b, merged] = [0, 1, 2, 3].map(|k| dirs[k].path());
    ok(&mrbench(SWEEP, whole), "the whole sweep");
    for (k, dir) in [(0, a), (1, b)] {
        let shard = format!("{k}/2");
        let args: Vec<&str> = SWEEP.iter().copied().chain(["--shard", shard.as_str()]).collect();
        ok(&mrbench(&args, dir), &format!("shard {shard}"));
        let run = read(&dir.join(format!("sweep-shard-{k}-of-2.json")));
        assert_eq!(run.designs.iter().map(|d| d.index).collect::<Vec<_>>(), if k == 0 { vec![0, 2] } else { vec![1] });
        assert!(!dir.join("sweep.json").exists(), "a shard writes its shard file only");
    }
    let (a_s, b_s) = (a.to_str().unwrap(), b.to_str().unwrap());
    ok(&mrbench(&["valve", "--merge-sweep", a_s, b_s], merged), "the merge");
    let (one, joined) = (read(&whole.join("sweep.json")), read(&merged.join("sweep.json")));
    assert_eq!(joined.merged_shards, Some(2));
    assert_eq!((&joined.spec, &joined.sweep_id, joined.shard), (&one.spec, &one.sweep_id, None));
    assert!(one.designs.iter().all(|d| d.solved().is_some()), "{:#?}", one.designs);
    let (one, joined) = (without_timings(one), without_timings(joined));
    assert_same(&serde_json::to_value(&one).unwrap(), &serde_json::to_value(&joined).unwrap(), "sweep");
    // the points table is the same file, but for its cost columns
    let points = |d: &Path| -> Vec<String> {
        let text = std::fs::read_to_string(d.join("sweep_points.csv")).unwrap();
        let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let keep: Vec<usize> = (0..head.len()).filter(|&k| !head[k].starts_with("cost_")).collect();
        text.lines().map(|l| keep.iter().map(|&k| l.split(',').nth(k).unwrap()).collect::<Vec<_>>().join(",")).collect()
    };
    assert_eq!(points(whole), points(merged));
    let page = std::fs::read_to_string(merged.join("sweep.html")).unwrap();
    for part in ["What the map finds", "sweep_map.png", "sweep_dp_off.png", "The designs", "merged from 2 shards"] {
        assert!(page.contains(part), "sweep.html has no {part:?}");
    }
    assert!(merged.join("sweep_map.png").exists());

    // a shard missing, a shard twice, a shard of another sweep
    let a0 = a.join("sweep-shard-0-of-2.json");
    let b1 = b.join("sweep-shard-1-of-2.json");
    let out = tempfile::tempdir().unwrap();
    let message = refused(&mrbench(&["valve", "--merge-sweep", a0.to_str().unwrap()], out.path()));
    assert_eq!(
        message,
        format!("{}: shard 1/2 of its sweep is missing (sweep-shard-1-of-2.json): every shard is needed", a0.display())
    );
    let twice = out.path().join("again-sweep-shard-0-of-2.json");
    std::fs::copy(&a0, &twice).unwrap();
    let message = refused(&mrbench(&["valve", "--merge-sweep", a0.to_str().unwrap(), twice.to_str().unwrap()], out.path()));
    assert_eq!(message, format!("{}: shard 0/2 is also {}", twice.display(), a0.display()));
    // the other sweep: the same designs at another tolerance
    let c = tempfile::tempdir().unwrap();
    let args: Vec<&str> = SWEEP.iter().copied().chain(["--shard", "1/2", "--tolerance", "0.1"]).collect();
    ok(&mrbench(&args, c.path()), "shard 1/2 of another sweep");
    let other = c.path().join("sweep-shard-1-of-2.json");
    let message = refused(&mrbench(&["valve", "--merge-sweep", a0.to_str().unwrap(), other.to_str().unwrap()], out.path()));
    assert!(
        message.starts_with(&format!("{}: a shard of another sweep than {} (sweep ", other.display(), a0.display())),
        "{message}"
    );
    // a file whose spec was edited after the run: its hash no longer names it
    let edited = out.path().join("sweep-shard-1-of-2.json");
    std::fs::write(&edited, std::fs::read_to_string(&b1).unwrap().replace("\"tolerance\": 0.05", "\"tolerance\": 0.06")).unwrap();
    let message = refused(&mrbench(&["valve", "--merge-sweep", a0.to_str().unwrap(), edited.to_str().unwrap()], out.path()));
    assert_eq!(message, format!("{}: its sweep_id is not the hash of its spec: the file was edited", edited.display()));
    assert!(!out.path().join("sweep.json").exists(), "a refused merge writes nothing");
}
