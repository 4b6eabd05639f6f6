//! gmsh as a mesher of a `.geo` text made in memory: the text is written to a temporary
//! folder, meshed there by `gmsh -2 -format msh22` (the format GetDP reads, as the committed
//! meshes are) and read back with [`super::read_msh`].

use super::{Mesh, ReadOptions, read_msh};
use crate::error::{Error, Result};
use std::process::Command;
use std::time::Instant;

/// What one gmsh meshing ran and cost.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GmshInfo {
    /// gmsh's `--version` line.
    pub version: String,
    /// The command, with the .geo and .msh as the file names it wrote.
    pub command: String,
    /// Wall time of the gmsh run and the read, s.
    pub seconds: f64,
}

/// Whether gmsh is on PATH.
pub fn available() -> bool {
    crate::io::on_path("gmsh")
}

/// Meshes `geo` (the text of a .geo file) with every mesh size scaled by `clscale` (gmsh's
/// `-clscale`: 0.5 halves every element). `name` names the files in the command and errors.
pub fn mesh_geo(geo: &str, clscale: f64, name: &str) -> Result<(Mesh, GmshInfo)> {
    let t = Instant::now();
    let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    let (geo_file, msh_file) = (format!("{name}.geo"), format!("{name}.msh"));
    std::fs::write(dir.path().join(&geo_file), geo).map_err(|e| Error::io(dir.path().join(&geo_file), e))?;
    let mut args: Vec<String> = vec!["-2".into(), "-format".into(), "msh22".into()];
    if clscale != 1.0 {
        args.extend(["-clscale".into(), format!("{clscale}")]);
    }
    args.extend([geo_file, "-o".into(), msh_file.clone()]);
    let out = Command::new("gmsh")
        .args(&args)
        .current_dir(dir.path())
        .output()
        .map_err(|e| Error::External(format!("cannot run gmsh: {e} (apt-get install -y gmsh, or --mesher builtin)")))?;
    let command = format!("gmsh {}", args.join(" "));
    if !out.status.success() {
        return Err(Error::External(format!("{command} failed ({}):\n{}", out.status, String::from_utf8_lossy(&out.stderr))));
    }
    let mesh = read_msh(&dir.path().join(&msh_file), ReadOptions::default())?;
    let version = version()?;
    Ok((mesh, GmshInfo { version, command, seconds: t.elapsed().as_secs_f64() }))
}

/// gmsh's version line, e.g. `4.8.4`.
pub fn version() -> Result<String> {
    let out = Command::new("gmsh").arg("--version").output().map_err(|e| Error::External(format!("cannot run gmsh: {e}")))?;
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .map(str::to_string)
        .ok_or_else(|| Error::External("gmsh printed no version".into()))
}
