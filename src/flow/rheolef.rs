//! Rheolef beside the duct solver: Saramito's augmented Lagrangian for the Mosolov problem (the
//! fully developed Bingham flow in a duct), as Debian's `rheolef-doc` 7.2 ships it in
//! `mosolov_augmented_lagrangian.h` and its two `.icc` files, built at run time against
//! `librheolef-dev` and run on mrbench's own meshes.
//!
//! **The problem in Rheolef's units.** The example minimises
//!   J(u) = ∫Ω [ ½|∇u|² + Bi_R |∇u| − 2u ] dΩ,   u = 0 on the domain named `boundary`,
//! (viscosity 1, the load `lh = integrate(2*v)`), with lengths in the unit of its `.geo`. mrbench's
//! duct, −∇·(μ∇u + τ0 ∇u/|∇u|) = G, becomes it with x = H x_R and u = (G H²/2μ) u_R, so
//!   Bi_R = 2τ0/(G H) = 2 Bi,   Q* = Qμ/(G H⁴) = Q_R/2,   u* = uμ/(G H²) = u_R/2,
//! where Bi = τ0/(G H) is mrbench's Bingham number and H the side of the square or the short side
//! (the gap) of the rectangle. [`write_geo`] writes a mesh in units of H with its wall named
//! `boundary` and converts it with `msh2geo`; [`Rheolef::run`] reports Q* and u* in mrbench's
//! numbers.
//!
//! **What is run.** The example's class is used as shipped (`reset`, `initial`: the Newtonian
//! solution, `solve`: ALG2 with the multiplier σ and the strain rate γ at the nodes of the
//! discontinuous P(k−1) space); its `main` fixes r = 100, the stopping tolerance 1e-10 on
//! max|Δσ| and adapts the mesh, so a driver of ours ([`DRIVER`]) includes the class and takes
//! r, the tolerance and the iteration cap as arguments, with no adaptation. On P1 the example
//! and mrbench's ALG2 discretise the same problem (u in P1, ∇u and the yield projection per
//! triangle, the load ∫φ_i exact): the two agree to the solvers' stopping errors. On P2
//! Rheolef projects at the vertices (P1d) where mrbench projects at the three quadrature
//! points, and overestimates Q* on coarse meshes.

use crate::error::{Error, Result};
use crate::fem::Order;
use crate::io::write_atomic;
use crate::mesh::{Mesh, write_msh22};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The Debian packages that provide Rheolef, its headers and the example.
pub const PACKAGES: &str = "rheolef librheolef-dev rheolef-doc";

/// The example's solver class, in `rheolef-config --exampledir`.
pub const EXAMPLE: &str = "mosolov_augmented_lagrangian.h";

/// The driver: the example's class with r, the tolerance and the iteration cap from the command
/// line (`GEO P1|P2 BI_R R TOL MAX_ITER`). It prints Q_R = ∫u_R (as (lh, u)/2, lh = ∫2φ_i),
/// the DOF count and, for P1, whose DOFs are the vertices in the `.geo`'s order, x, y and u_R
/// at every vertex; the solver writes `k residue` per iteration on stderr.
pub const DRIVER: &str = r#"// mrbench's driver of Rheolef's Mosolov augmented-Lagrangian example (rheolef-doc).
#include "rheolef.h"
using namespace std;
using namespace rheolef;
#include "mosolov_augmented_lagrangian.h"
int main(int argc, char** argv) {
  environment rheolef(argc, argv);
  if (argc != 7) { derr << "usage: GEO P1|P2 BI R TOL MAX_ITER" << endl; return 2; }
  geo omega(argv[1]);
  string approx = argv[2];
  mosolov_augmented_lagrangian pb;
  pb.Bi = atof(argv[3]);
  pb.n = 1;
  pb.r = atof(argv[4]);
  pb.tol = atof(argv[5]);
  pb.max_iter = atoi(argv[6]);
  field sigma_h, uh;
  pb.reset(omega, approx);
  pb.initial(sigma_h, uh);
  pb.solve(sigma_h, uh);
  dout << setprecision(17) << "flow_rate " << dual(pb.lh, uh) / 2 << endl << "dofs " << uh.ndof() << endl;
  if (approx == "P1") {
    dout << "vertices " << omega.n_node() << endl;
    for (size_t i = 0; i < omega.n_node(); ++i) {
      point x = omega.node(i);
      dout << x[0] << " " << x[1] << " " << uh.dof(i) << endl;
    }
  }
}
"#;

/// The example's `main` as shipped: r = 100, the tolerance 1e-10 on max|Δσ|, 10 000 iterations.
pub const SHIPPED: Settings = Settings { order: Order::P1, bingham: 0.0, r: 100.0, tolerance: 1e-10, max_iterations: 10_000 };

/// How one run is set: the element order, mrbench's Bingham number Bi = τ0/(G H) (the run
/// passes Bi_R = 2 Bi), and the example's augmentation r, its tolerance on max|Δσ| and its
/// iteration cap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub order: Order,
    pub bingham: f64,
    pub r: f64,
    pub tolerance: f64,
    pub max_iterations: usize,
}

impl Settings {
    /// The driver's arguments after the `.geo`, as the record's command shows them.
    pub fn args(&self) -> Vec<String> {
        vec![
            format!("{:?}", self.order),
            format!("{}", 2.0 * self.bingham),
            format!("{}", self.r),
            format!("{:e}", self.tolerance),
            self.max_iterations.to_string(),
        ]
    }
}

/// What one Rheolef run gave, in mrbench's numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct RheolefRun {
    /// Q* = Qμ/(G H⁴) = Q_R/2.
    pub flow_rate_star: f64,
    pub dofs: usize,
    /// Iterations of `solve` (its last `k`) and its last max|Δσ|.
    pub iterations: usize,
    pub residue: f64,
    /// Wall time of the whole run (start, reading the `.geo`, assembly, factorisation,
    /// iterations, output), s.
    pub wall_s: f64,
    /// P1 only: (x/H, y/H, u*) at every vertex, in the `.geo`'s order.
    pub vertices: Vec<[f64; 3]>,
    /// The driver's stdout and stderr, kept for a record.
    pub stdout: String,
}

/// The driver built against the installed Rheolef.
#[derive(Clone, Debug)]
pub struct Rheolef {
    pub program: PathBuf,
    /// `rheolef-config --version`.
    pub version: String,
    /// Seconds the build took here (0 when an earlier build was reused).
    pub compile_s: f64,
}

/// Whether Rheolef's configuration tool and `msh2geo` are on PATH.
pub fn installed() -> bool {
    let on_path = |p: &str| std::env::var_os("PATH").is_some_and(|d| std::env::split_paths(&d).any(|d| d.join(p).is_file()));
    on_path("rheolef-config") && on_path("msh2geo")
}

/// Runs `program args`, returning its stdout; an error with its stderr's tail on failure.
fn output(program: &str, args: &[String], cwd: Option<&Path>) -> Result<String> {
    let mut c = Command::new(program);
    c.args(args);
    if let Some(d) = cwd {
        c.current_dir(d);
    }
    let out = c.output().map_err(|e| Error::External(format!("cannot run {program}: {e}")))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(12).collect();
        return Err(Error::External(format!(
            "{program} {} failed ({}):\n{}",
            args.join(" "),
            out.status,
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        )));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn config(flag: &str) -> Result<String> {
    Ok(output("rheolef-config", &[flag.to_string()], None)?.trim().to_string())
}

impl Rheolef {
    /// Builds [`DRIVER`] against the installed Rheolef in a folder of the system's temporary
    /// directory named by the hash of the driver and the version, or reuses the build found
    /// there. Fails, naming the packages, when Rheolef is not installed, and naming the file
    /// when the example is not where `rheolef-config --exampledir` says.
    pub fn build() -> Result<Rheolef> {
        if !installed() {
            return Err(Error::External(format!(
                "Rheolef is not installed: `apt-get install -y {PACKAGES}` provides rheolef-config, msh2geo and the example"
            )));
        }
        let version = config("--version")?;
        let examples = PathBuf::from(config("--exampledir")?);
        if !examples.join(EXAMPLE).is_file() {
            return Err(Error::input(
                examples.join(EXAMPLE),
                "no Mosolov augmented-Lagrangian example here: `apt-get install -y rheolef-doc` provides it",
            ));
        }
        let key = crate::io::sha256_hex(format!("{DRIVER}{version}").as_bytes());
        let dir = std::env::temp_dir().join(format!("mrbench-rheolef-{}", &key[..16]));
        let program = dir.join("mosolov_mrbench");
        if program.is_file() {
            return Ok(Rheolef { program, version, compile_s: 0.0 });
        }
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        write_atomic(&dir.join("mosolov_mrbench.cc"), DRIVER.as_bytes())?;
        let t = Instant::now();
        let mut args: Vec<String> = config("--includes")?.split_whitespace().map(str::to_string).collect();
        args.push(format!("-I{}", examples.display()));
        // a name of this process's own, so that two builds at once do not write one file
        let part = format!("mosolov_mrbench.{}.part", std::process::id());
        args.extend(["mosolov_mrbench.cc".into(), "-o".into(), part.clone()]);
        args.extend(config("--libs")?.split_whitespace().map(str::to_string));
        output(&config("--cxx")?, &args, Some(&dir))?;
        // the finished binary appears under its name only once whole
        std::fs::rename(dir.join(&part), &program).map_err(|e| Error::io(&program, e))?;
        Ok(Rheolef { program, version, compile_s: t.elapsed().as_secs_f64() })
    }

    /// Runs the driver on `geo` with `s` and reads what it printed.
    pub fn run(&self, geo: &Path, s: &Settings) -> Result<RheolefRun> {
        let mut c = Command::new(&self.program);
        c.arg(geo).args(s.args()).current_dir(geo.parent().unwrap_or(Path::new(".")));
        // Open MPI refuses to start as root without these (containers, CI); one thread
        c.env("OMPI_ALLOW_RUN_AS_ROOT", "1").env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1").env("OMP_NUM_THREADS", "1");
        let t = Instant::now();
        let out = c.output().map_err(|e| Error::External(format!("cannot run {}: {e}", self.program.display())))?;
        let wall_s = t.elapsed().as_secs_f64();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        let what = || format!("{} {} {}", self.program.display(), geo.display(), s.args().join(" "));
        if !out.status.success() {
            let tail: Vec<&str> = stderr.lines().rev().take(12).collect();
            return Err(Error::External(format!(
                "{} failed ({}):\n{}",
                what(),
                out.status,
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            )));
        }
        let mut run = parse(&stdout, &stderr).map_err(|m| Error::External(format!("{}: {m}", what())))?;
        run.wall_s = wall_s;
        Ok(run)
    }
}

/// Reads the driver's stdout (`flow_rate`, `dofs`, `vertices` and their lines) and the last
/// `k residue` line of its stderr, converting to mrbench's numbers.
fn parse(stdout: &str, stderr: &str) -> std::result::Result<RheolefRun, String> {
    let mut lines = stdout.lines();
    let mut key = |name: &str| -> std::result::Result<String, String> {
        let l = lines.next().ok_or_else(|| format!("the output ends before `{name}`"))?;
        l.strip_prefix(name).map(|v| v.trim().to_string()).ok_or_else(|| format!("expected `{name} …`, read `{l}`"))
    };
    let number = |s: String, name: &str| s.parse::<f64>().map_err(|_| format!("`{name}` is not a number: `{s}`"));
    let q = number(key("flow_rate")?, "flow_rate")?;
    let dofs = number(key("dofs")?, "dofs")? as usize;
    let mut vertices = Vec::new();
    if let Ok(n) = key("vertices") {
        let n = number(n, "vertices")? as usize;
        for k in 0..n {
            let l = lines.next().ok_or_else(|| format!("{n} vertices announced, {k} given"))?;
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|t| t.parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| format!("vertex {k}: `{l}` is not three numbers"))?;
            let &[x, y, u] = v.as_slice() else { return Err(format!("vertex {k}: `{l}` is not three numbers")) };
            vertices.push([x, y, u / 2.0]);
        }
    }
    let last = stderr
        .lines()
        .rev()
        .find_map(|l| {
            let mut f = l.split_whitespace();
            let (k, r) = (f.next()?.parse::<usize>().ok()?, f.next()?.parse::<f64>().ok()?);
            f.next().is_none().then_some((k, r))
        })
        .ok_or("no `k residue` line on stderr")?;
    Ok(RheolefRun {
        flow_rate_star: q / 2.0,
        dofs,
        iterations: last.0,
        residue: last.1,
        wall_s: 0.0,
        vertices,
        stdout: stdout.to_string(),
    })
}

/// Writes `mesh` (metres) into `dir` as Rheolef reads it: `duct.msh` (MSH 2.2) with lengths
/// over `length` (H) and its one line group named `boundary`, the domain the example holds at
/// u = 0, then `duct.geo` by `msh2geo`. Returns the `.geo`'s path. A mesh with other than one
/// line group is refused, naming `what`.
pub fn write_geo(mesh: &Mesh, length: f64, dir: &Path, what: &str) -> Result<PathBuf> {
    let lines: Vec<usize> = (0..mesh.groups.len()).filter(|&i| mesh.groups[i].dim == 1).collect();
    let &[wall] = lines.as_slice() else {
        return Err(Error::input(
            what,
            format!("the duct's wall must be one physical line group (Rheolef's `boundary`), found {}", lines.len()),
        ));
    };
    let mut m = mesh.clone();
    m.groups[wall].name = Some("boundary".into());
    m.nodes.iter_mut().for_each(|p| p.iter_mut().for_each(|c| *c /= length));
    let msh = dir.join("duct.msh");
    write_msh22(&msh, &m, &[])?;
    let geo = output("msh2geo", &["duct.msh".to_string()], Some(dir))?;
    let path = dir.join("duct.geo");
    write_atomic(&path, geo.as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_driver_output_reads_in_mrbench_numbers() {
        let out = "flow_rate 0.5\ndofs 4\nvertices 2\n0 0 0\n0.5 0.25 0.125\n";
        let err = "# k residue\n0 0.3\n1 1e-11\n\n\n";
        let r = parse(out, err).unwrap();
        assert_eq!((r.flow_rate_star, r.dofs, r.iterations, r.residue), (0.25, 4, 1, 1e-11));
        assert_eq!(r.vertices, vec![[0.0, 0.0, 0.0], [0.5, 0.25, 0.0625]]);
    }

    #[test]
    fn a_short_or_garbled_output_is_an_error_saying_what_is_missing() {
        assert!(parse("flow_rate 1\n", "0 1\n").unwrap_err().contains("dofs"));
        assert!(parse("flow_rate x\ndofs 1\n", "0 1\n").unwrap_err().contains("not a number"));
        assert!(parse("flow_rate 1\ndofs 1\nvertices 2\n0 0 0\n", "0 1\n").unwrap_err().contains("2 vertices announced"));
        assert!(parse("flow_rate 1\ndofs 1\n", "nothing\n").unwrap_err().contains("residue"));
    }

    #[test]
    fn bingham_number_doubles_into_rheolef_units() {
        let s = Settings { bingham: 0.2, ..SHIPPED };
        assert_eq!(s.args(), ["P1", "0.4", "100", "1e-10", "10000"]);
    }
}
