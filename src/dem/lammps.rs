//! LAMMPS interchange: data files, dumps and the input deck of a scene.

use super::particles::Particles;
use crate::error::{Error, Result};
use std::path::Path;

/// Read positions (and radii) from a LAMMPS data file.
pub fn read_data(path: &Path, _density: f64) -> Result<Particles> {
    Err(Error::input(path, "reading LAMMPS data files is not built yet"))
}

/// A LAMMPS-style text dump (`.lammpstrj`, opens in OVITO), written to a temporary file and
/// renamed over the target when finished, so that a failed run leaves the last good dump.
pub struct DumpWriter {
    path: std::path::PathBuf,
    tmp: std::path::PathBuf,
    w: std::io::BufWriter<std::fs::File>,
}

impl DumpWriter {
    pub fn new(path: &Path) -> Result<Self> {
        let dir = path.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "dump".into());
        let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
        let f = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(DumpWriter { path: path.to_path_buf(), tmp, w: std::io::BufWriter::new(f) })
    }

    /// One frame: id type x y z vx vy vz radius mux muy muz fx fy fz (SI).
    pub fn frame(&mut self, step: u64, sys: &super::system::System) -> Result<()> {
        use std::io::Write;
        let p = &sys.p;
        let b = &sys.sbox;
        let bc = |k: usize| if b.faces[k] == super::particles::Faces::Periodic { "pp" } else { "ff" };
        let mut s = String::new();
        s.push_str(&format!("ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{}\n", p.len()));
        s.push_str(&format!("ITEM: BOX BOUNDS {} {} {}\n", bc(0), bc(1), bc(2)));
        for k in 0..3 {
            s.push_str(&format!("{:e} {:e}\n", b.lo[k], b.hi[k]));
        }
        s.push_str("ITEM: ATOMS id type x y z vx vy vz radius mux muy muz fx fy fz\n");
        for i in 0..p.len() {
            s.push_str(&format!(
                "{} 1 {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}\n",
                i + 1,
                p.x[0][i],
                p.x[1][i],
                p.x[2][i],
                p.v[0][i],
                p.v[1][i],
                p.v[2][i],
                p.radius[i],
                p.m[0][i],
                p.m[1][i],
                p.m[2][i],
                sys.f[i][0],
                sys.f[i][1],
                sys.f[i][2]
            ));
        }
        self.w.write_all(s.as_bytes()).map_err(|e| Error::io(&self.tmp, e))
    }

    /// Flush and move the dump into place.
    pub fn finish(self) -> Result<()> {
        let f = self.w.into_inner().map_err(|e| Error::io(&self.tmp, e.into_error()))?;
        f.sync_all().map_err(|e| Error::io(&self.tmp, e))?;
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))
    }
}
