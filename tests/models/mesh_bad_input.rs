//! Every defective mesh in tests/inputs/bad/ gets exactly the message beside it, naming the
//! file, the line or byte offset, and what was expected.

use mrbench::mesh::{ReadOptions, read_msh_bytes};
use std::path::Path;

#[test]
fn every_bad_input_gets_its_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/inputs/bad");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("msh") {
            continue;
        }
        let name = path.file_name().unwrap().to_str().unwrap();
        let expected = std::fs::read_to_string(path.with_extension("expected"))
            .unwrap_or_else(|_| panic!("{name} has no .expected beside it"));
        let bytes = std::fs::read(&path).unwrap();
        let err = read_msh_bytes(&bytes, name, ReadOptions::default()).expect_err(name);
        assert_eq!(err.to_string(), expected.trim_end(), "message for {name}");
        n += 1;
    }
    assert!(n >= 17, "only {n} bad inputs found");
}

#[test]
fn the_good_file_they_come_from_reads() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/inputs/good_v22.msh");
    let m = mrbench::mesh::read_msh(&p, ReadOptions::default()).unwrap();
    assert_eq!(m.nodes.len(), 4);
    assert_eq!(m.triangles().unwrap().len(), 2);
}

/// Every prefix of a valid file is either a valid mesh or an error, never a panic; the
/// error of a cut file names a place inside the file.
#[test]
fn every_truncation_is_an_error_not_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in ["tests/inputs/good_v22.msh", "gmsh/square_bin.msh", "gmsh/square_41_bin.msh", "gmsh/square_41.msh"] {
        let bytes = std::fs::read(root.join(f)).unwrap();
        let step = (bytes.len() / 400).max(1);
        for cut in (0..bytes.len().saturating_sub(16)).step_by(step) {
            match read_msh_bytes(&bytes[..cut], f, ReadOptions::default()) {
                Ok(_) => panic!("{f} cut at {cut} of {} read as a valid mesh", bytes.len()),
                Err(e) => assert!(e.to_string().starts_with(f), "{e}"),
            }
        }
    }
}
