//! LAMMPS interchange: data files, dumps, the input deck of a scene, and running it.
//!
//! **The same physics in LAMMPS** (checked against LAMMPS 29 Sep 2021 – Update 2, the Debian
//! package 20220106, DIPOLE and GRANULAR): `units si`, `atom_style hybrid sphere dipole`,
//!
//! * dipoles: `lj/cut/dipole/cut` with ε = 0 (no Lennard-Jones). LAMMPS' dipole–dipole force
//!   is qqr2e·[3((pᵢ·pⱼ) r + (pⱼ·r) pᵢ + (pᵢ·r) pⱼ)/r⁵ − 15 (pᵢ·r)(pⱼ·r) r/r⁷] with r = xᵢ − xⱼ,
//!   the paper's eq. 12 ([`super::dipole`]) with 3μ0/4π·mᵢmⱼ in place of 3·qqr2e·pᵢpⱼ. So a
//!   magnetic moment m (A·m²) is written as the electric dipole p = m·√((μ0/4π)/qqr2e) with
//!   LAMMPS' own SI constant qqr2e = [`QQR2E_SI`] = 8.9876e9 (`Update::set_units("si")` in
//!   LAMMPS' `src/update.cpp`; a two-dipole run of that LAMMPS gives 6·qqr2e·p²/d⁴ to 1e-15).
//!   The cutoff test is r² < rc² in both codes.
//! * contacts: `gran/hooke Kn 0 γn 0 0 0 limit_damping`: F = k_n g − m_eff γn (v_ij·n̂) with
//!   m_eff = mᵢmⱼ/(mᵢ + mⱼ) and no tangential force (xmu = 0), so our c_n = ξ·2√(m_eff k_n)
//!   is γn = 2ξ√(k_n/m_eff). `limit_damping` clips the total normal force at zero: our
//!   `no_tension` (measured: a separating overlap at 100 m/s gives 0 N with it, −7.6e-4 N
//!   without, as [`super::contact::ContactLaw::force`]).
//! * walls: `fix wall/gran hooke Kn 0 γn 0 0 0 limit_damping {x,y,z}plane lo hi`, whose
//!   damping uses m_eff = mᵢ: γn,wall = 2ξ√(k_n/m) (this LAMMPS wants `limit_damping` before the
//!   wall style).
//! * drag: `fix viscous 6πμR` (F = −6πμR v, immobile fluid), applied after the pair forces with
//!   the half-step velocity, as in [`super::integrate::VelocityVerlet`].
//! * `fix nve` (velocity Verlet, same order as ours; no rotation, so the dipoles keep their
//!   direction: the fixed-dipole model), `comm_modify vel yes` (the dashpots need the ghosts'
//!   velocities), the scene's Verlet skin and `neigh_modify delay 0 every 1 check yes`.
//!
//! What LAMMPS cannot run faithfully is refused with the reason ([`exportable`]): the mutual
//! dipole model (LAMMPS' dipoles do not respond to each other's field), several radii or masses
//! (one γn per type pair cannot give ξ·2√(m_eff k_n) for every pair, nor one `fix viscous` γ
//! for every radius), the overdamped integrator, and all pairs with a periodic axis (a cutoff
//! beyond half the period counts images twice).
//!
//! Numbers are written with 17 significant digits in data files and `%.17g` in dumps, and the
//! deck's parameters in the shortest form that parses back to the same double, so positions
//! and parameters round-trip exactly.

use super::analysis::Metrics;
use super::dipole::MU0_4PI;
use super::particles::{Faces, Particles, SimBox, Vec3};
use super::scene::{IntegratorKind, Scene};
use super::system::{DipoleModel, System};
use crate::error::{Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// LAMMPS' Coulomb constant qqr2e in `units si`, N·m²/C² (`src/update.cpp`, `Update::set_units`).
pub const QQR2E_SI: f64 = 8.9876e9;

/// The factor that turns a magnetic moment (A·m²) into LAMMPS' electric dipole (C·m):
/// p = m·√((μ0/4π)/qqr2e), so that qqr2e·pᵢpⱼ = (μ0/4π)·mᵢmⱼ.
pub fn moment_to_dipole() -> f64 {
    (MU0_4PI / QQR2E_SI).sqrt()
}

// ------------------------------------------------------------------ data files

/// A LAMMPS data file as mrbench reads it: the particles (moments back in A·m²), the box
/// bounds, and each atom's density and the line it came from.
#[derive(Clone, Debug)]
pub struct DataFile {
    pub particles: Particles,
    pub lo: Vec3,
    pub hi: Vec3,
    /// Density of each atom, kg/m³.
    pub density: Vec<f64>,
    /// The line of each atom in the Atoms section (1-based).
    pub lines: Vec<usize>,
}

/// The atom styles read: `hybrid sphere dipole` (id type x y z diameter density q mux muy muz)
/// and `sphere` (id type diameter density x y z), each optionally followed by image flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Style {
    HybridSphereDipole,
    Sphere,
}

/// Writes `p` (moments in A·m², converted to LAMMPS dipoles) as a data file of atom style
/// `hybrid sphere dipole`, one atom type, every number with 17 significant digits; a
/// Velocities section when any velocity is not zero.
pub fn write_data(path: &Path, p: &Particles, sbox: &SimBox, density: f64, title: &str) -> Result<()> {
    crate::io::write_atomic(path, data_text(p, sbox, density, title).as_bytes())
}

fn data_text(p: &Particles, sbox: &SimBox, density: f64, title: &str) -> String {
    let s = moment_to_dipole();
    let mut t = String::new();
    let title = title.lines().next().unwrap_or("");
    let _ = writeln!(t, "{title}\n\n{} atoms\n1 atom types\n", p.len());
    for (k, (lo, hi)) in ["xlo xhi", "ylo yhi", "zlo zhi"].iter().map(|a| a.split_once(' ').unwrap()).enumerate() {
        let _ = writeln!(t, "{:.16e} {:.16e} {lo} {hi}", sbox.lo[k], sbox.hi[k]);
    }
    t.push_str("\nAtoms # hybrid\n\n");
    for i in 0..p.len() {
        let _ = writeln!(
            t,
            "{} 1 {:.16e} {:.16e} {:.16e} {:.16e} {:.16e} 0 {:.16e} {:.16e} {:.16e}",
            i + 1,
            p.x[0][i],
            p.x[1][i],
            p.x[2][i],
            2.0 * p.radius[i],
            density,
            s * p.m[0][i],
            s * p.m[1][i],
            s * p.m[2][i]
        );
    }
    if (0..3).any(|k| p.v[k].iter().any(|&v| v != 0.0)) {
        t.push_str("\nVelocities\n\n");
        for i in 0..p.len() {
            let _ = writeln!(t, "{} {:.16e} {:.16e} {:.16e} 0 0 0", i + 1, p.v[0][i], p.v[1][i], p.v[2][i]);
        }
    }
    t
}

/// Reads a data file of atom style `hybrid sphere dipole` or `sphere` (header counts and box,
/// Masses skipped, Atoms, Velocities). Errors name the file, the line and what was expected.
pub fn read_data_file(path: &Path) -> Result<DataFile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_data(&text, path)
}

/// The particles of a data file whose atoms all have the scene's `density` (kg/m³).
pub fn read_data(path: &Path, density: f64) -> Result<Particles> {
    let d = read_data_file(path)?;
    for (i, &rho) in d.density.iter().enumerate() {
        if (rho - density).abs() > 1e-12 * density {
            return Err(Error::input(
                path,
                format!("line {}: density {rho} kg/m³ differs from the scene's {density} kg/m³", d.lines[i]),
            ));
        }
    }
    Ok(d.particles)
}

fn parse_data(text: &str, path: &Path) -> Result<DataFile> {
    let err = |line: usize, msg: String| Error::input(path, format!("line {line}: {msg}"));
    let lines: Vec<&str> = text.lines().collect();
    let strip = |l: &str| l.split('#').next().unwrap_or("").trim().to_string();
    let (mut natoms, mut ntypes) = (None::<usize>, 1usize);
    let (mut lo, mut hi) = ([f64::NAN; 3], [f64::NAN; 3]);
    // the header: the first line is the title; then until the first section keyword
    let mut k = 1;
    while k < lines.len() {
        let l = strip(lines[k]);
        if l.is_empty() {
            k += 1;
            continue;
        }
        if section_name(&l).is_some() {
            break;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        let num = |s: &str, what: &str| -> Result<f64> {
            s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| err(k + 1, format!("expected {what}, found '{s}'")))
        };
        let count =
            |s: &str| -> Result<usize> { s.parse::<usize>().map_err(|_| err(k + 1, format!("expected a count, found '{s}'"))) };
        match f.as_slice() {
            [n, "atoms"] => natoms = Some(count(n)?),
            [n, "atom", "types"] => ntypes = count(n)?,
            [a, b, ax @ ("xlo" | "ylo" | "zlo"), _] => {
                let axis = match *ax {
                    "xlo" => 0,
                    "ylo" => 1,
                    _ => 2,
                };
                lo[axis] = num(a, "a box bound")?;
                hi[axis] = num(b, "a box bound")?;
            }
            [n, "bonds" | "angles" | "dihedrals" | "impropers" | "bond" | "angle" | "dihedral" | "improper", ..] => {
                if count(n)? != 0 {
                    return Err(err(k + 1, format!("'{l}': molecular topology is not supported")));
                }
            }
            [_, _, _, "xy", ..] => return Err(err(k + 1, "a triclinic box is not supported".into())),
            _ => {
                return Err(err(
                    k + 1,
                    format!("unknown header line '{l}'; expected 'N atoms', 'N atom types' or 'lo hi xlo xhi'"),
                ));
            }
        }
        k += 1;
    }
    let natoms = natoms.ok_or_else(|| err((k + 1).min(lines.len()), "no 'N atoms' line in the header".into()))?;
    if let Some(axis) = (0..3).find(|&a| !(lo[a] < hi[a])) {
        return Err(err(
            (k + 1).min(lines.len()),
            format!("no valid '{0}lo {0}hi' box line in the header", ["x", "y", "z"][axis]),
        ));
    }
    let mut x = vec![[f64::NAN; 3]; natoms];
    let mut v = vec![[0.0; 3]; natoms];
    let mut radius = vec![f64::NAN; natoms];
    let mut density = vec![f64::NAN; natoms];
    let mut mom = vec![[0.0; 3]; natoms];
    let mut at = vec![0usize; natoms];
    let mut seen_atoms = false;
    while k < lines.len() {
        let raw = lines[k];
        let l = strip(raw);
        if l.is_empty() {
            k += 1;
            continue;
        }
        let Some(name) = section_name(&l) else {
            return Err(err(k + 1, format!("expected a section keyword (Atoms, Velocities, Masses), found '{l}'")));
        };
        let hint = raw.split_once('#').map(|(_, c)| c.trim().to_string()).unwrap_or_default();
        let count = match name {
            "Masses" => ntypes,
            "Atoms" | "Velocities" => natoms,
            o => return Err(err(k + 1, format!("unsupported section '{o}'; mrbench reads Atoms, Velocities and Masses"))),
        };
        k += 1;
        let mut done = 0;
        while done < count {
            let Some(row) = lines.get(k) else {
                return Err(err(k, format!("the {name} section ends after {done} of {count} lines")));
            };
            let row_s = strip(row);
            k += 1;
            if row_s.is_empty() {
                continue;
            }
            let line = k;
            done += 1;
            if name == "Masses" {
                continue;
            }
            let f: Vec<&str> = row_s.split_whitespace().collect();
            let num = |i: usize, what: &str| -> Result<f64> {
                f[i].parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(line, format!("column {}: expected {what}, found '{}'", i + 1, f[i])))
            };
            let id = f[0]
                .parse::<usize>()
                .ok()
                .filter(|&i| i >= 1 && i <= natoms)
                .ok_or_else(|| err(line, format!("expected an atom id from 1 to {natoms}, found '{}'", f[0])))?;
            let i = id - 1;
            match name {
                "Atoms" => {
                    let style = match (hint.as_str(), f.len()) {
                        ("hybrid" | "hybrid sphere dipole", 11 | 14) | ("", 11 | 14) => Style::HybridSphereDipole,
                        ("sphere", 7 | 10) | ("", 7 | 10) => Style::Sphere,
                        (h, n) => {
                            return Err(err(
                                line,
                                format!(
                                    "expected 11 columns (hybrid sphere dipole: id type x y z diameter density q mux muy muz) \
                                     or 7 (sphere: id type diameter density x y z), each with 3 optional image flags, found {n}{}",
                                    if h.is_empty() { String::new() } else { format!(" for atom style '{h}'") }
                                ),
                            ));
                        }
                    };
                    if at[i] != 0 {
                        return Err(err(line, format!("atom {id} is defined twice (first on line {})", at[i])));
                    }
                    at[i] = line;
                    let (xc, dc, rc) = match style {
                        Style::HybridSphereDipole => (2, 5, 6),
                        Style::Sphere => (4, 2, 3),
                    };
                    x[i] = [num(xc, "x, m")?, num(xc + 1, "y, m")?, num(xc + 2, "z, m")?];
                    let d = num(dc, "a diameter, m")?;
                    if d <= 0.0 {
                        return Err(err(
                            line,
                            format!("column {}: diameter {d} is not positive (point particles are not spheres)", dc + 1),
                        ));
                    }
                    radius[i] = 0.5 * d;
                    density[i] = num(rc, "a density, kg/m³")?;
                    if density[i] <= 0.0 {
                        return Err(err(line, format!("column {}: density {} is not positive", rc + 1, density[i])));
                    }
                    if style == Style::HybridSphereDipole {
                        let s = moment_to_dipole();
                        mom[i] = [num(8, "mux, C·m")? / s, num(9, "muy, C·m")? / s, num(10, "muz, C·m")? / s];
                    }
                }
                _ => {
                    if f.len() != 4 && f.len() != 7 {
                        return Err(err(
                            line,
                            format!("expected 'id vx vy vz' or 'id vx vy vz wx wy wz', found {} columns", f.len()),
                        ));
                    }
                    v[i] = [num(1, "vx, m/s")?, num(2, "vy, m/s")?, num(3, "vz, m/s")?];
                }
            }
        }
        seen_atoms |= name == "Atoms";
    }
    if !seen_atoms {
        return Err(err(lines.len(), "no Atoms section".into()));
    }
    if let Some(i) = at.iter().position(|&l| l == 0) {
        return Err(err(lines.len(), format!("the header says {natoms} atoms but atom {} is not in the Atoms section", i + 1)));
    }
    let mut p = Particles::new(&x, &radius, 1.0);
    for i in 0..natoms {
        p.mass[i] = density[i] * super::particles::sphere_volume(radius[i]);
        for c in 0..3 {
            p.v[c][i] = v[i][c];
            p.m[c][i] = mom[i][c];
        }
    }
    Ok(DataFile { particles: p, lo, hi, density, lines: at })
}

fn section_name(l: &str) -> Option<&str> {
    let w = l.split_whitespace().next()?;
    let known = [
        "Atoms",
        "Velocities",
        "Masses",
        "Bonds",
        "Angles",
        "Dihedrals",
        "Impropers",
        "Ellipsoids",
        "Lines",
        "Triangles",
        "Bodies",
    ];
    if known.contains(&w) || w.ends_with("Coeffs") { Some(w) } else { None }
}

// ------------------------------------------------------------------ dumps

/// One frame of a LAMMPS text dump (`dump custom`), rows sorted by atom id.
#[derive(Clone, Debug, PartialEq)]
pub struct DumpFrame {
    pub step: u64,
    pub lo: Vec3,
    pub hi: Vec3,
    pub columns: Vec<String>,
    /// One vector per column, in atom-id order.
    data: Vec<Vec<f64>>,
}

impl DumpFrame {
    pub fn len(&self) -> usize {
        self.data.first().map_or(0, |c| c.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of column `name` (e.g. "x", "fz") in atom-id order.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().position(|c| c == name).map(|k| self.data[k].as_slice())
    }

    /// Three columns as vectors, e.g. `vectors(["fx", "fy", "fz"])`.
    pub fn vectors(&self, names: [&str; 3], path: &Path) -> Result<Vec<Vec3>> {
        let c: Vec<&[f64]> = names
            .iter()
            .map(|n| {
                self.column(n).ok_or_else(|| Error::input(path, format!("step {}: the dump has no column '{n}'", self.step)))
            })
            .collect::<Result<_>>()?;
        Ok((0..self.len()).map(|i| [c[0][i], c[1][i], c[2][i]]).collect())
    }

    /// The frame as particles: x y z, vx vy vz when present, `radius` column or `radius`, and
    /// masses from `density`.
    pub fn particles(&self, radius: f64, density: f64, path: &Path) -> Result<Particles> {
        let x = self.vectors(["x", "y", "z"], path)?;
        let r = self.column("radius").map_or_else(|| vec![radius; self.len()], <[f64]>::to_vec);
        let mut p = Particles::new(&x, &r, density);
        if let Ok(v) = self.vectors(["vx", "vy", "vz"], path) {
            for (i, vi) in v.iter().enumerate() {
                for k in 0..3 {
                    p.v[k][i] = vi[k];
                }
            }
        }
        Ok(p)
    }
}

/// Reads every frame of a text dump. Errors name the file and line.
pub fn read_dump(path: &Path) -> Result<Vec<DumpFrame>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let err = |line: usize, msg: String| Error::input(path, format!("line {line}: {msg}"));
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = Vec::new();
    let mut k = 0;
    let expect = |k: usize, item: &str| -> Result<()> {
        match lines.get(k) {
            Some(l) if l.starts_with(item) => Ok(()),
            Some(l) => Err(err(k + 1, format!("expected '{item}', found '{l}'"))),
            None => Err(err(k, format!("unexpected end of file; expected '{item}'"))),
        }
    };
    let value = |k: usize, what: &str| -> Result<&str> {
        lines.get(k).copied().ok_or_else(|| err(k, format!("unexpected end of file; expected {what}")))
    };
    while k < lines.len() {
        if lines[k].trim().is_empty() {
            k += 1;
            continue;
        }
        expect(k, "ITEM: TIMESTEP")?;
        let step = value(k + 1, "the step")?
            .trim()
            .parse::<u64>()
            .map_err(|_| err(k + 2, format!("expected the step, found '{}'", lines[k + 1])))?;
        expect(k + 2, "ITEM: NUMBER OF ATOMS")?;
        let n = value(k + 3, "the number of atoms")?
            .trim()
            .parse::<usize>()
            .map_err(|_| err(k + 4, format!("expected the number of atoms, found '{}'", lines[k + 3])))?;
        expect(k + 4, "ITEM: BOX BOUNDS")?;
        let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
        for a in 0..3 {
            let l = value(k + 5 + a, "box bounds")?;
            let f: Vec<f64> = l.split_whitespace().filter_map(|s| s.parse().ok()).collect();
            if f.len() < 2 {
                return Err(err(k + 6 + a, format!("expected 'lo hi', found '{l}'")));
            }
            lo[a] = f[0];
            hi[a] = f[1];
        }
        expect(k + 8, "ITEM: ATOMS")?;
        let columns: Vec<String> = lines[k + 8]["ITEM: ATOMS".len()..].split_whitespace().map(String::from).collect();
        let id_col =
            columns.iter().position(|c| c == "id").ok_or_else(|| err(k + 9, "the ATOMS line has no 'id' column".into()))?;
        let mut rows: Vec<(u64, Vec<f64>)> = Vec::with_capacity(n);
        for r in 0..n {
            let line = k + 10 + r;
            let l = value(line - 1, "an atom line")?;
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() != columns.len() {
                return Err(err(line, format!("expected {} values ({}), found {}", columns.len(), columns.join(" "), f.len())));
            }
            let vals = f
                .iter()
                .enumerate()
                .map(|(c, s)| {
                    s.parse::<f64>().map_err(|_| err(line, format!("column '{}': expected a number, found '{s}'", columns[c])))
                })
                .collect::<Result<Vec<f64>>>()?;
            rows.push((vals[id_col] as u64, vals));
        }
        rows.sort_by_key(|r| r.0);
        let data = (0..columns.len()).map(|c| rows.iter().map(|r| r.1[c]).collect()).collect();
        frames.push(DumpFrame { step, lo, hi, columns, data });
        k += 9 + n;
    }
    Ok(frames)
}

/// The chain metrics of every frame of a LAMMPS dump, measured by mrbench's own analysis
/// ([`super::run::sample`]) on a system built from the frame with the scene's interactions
/// (the elastic and magnetic energies are those of the dumped positions).
pub fn dump_metrics(scene: &Scene, frames: &[DumpFrame], path: &Path) -> Result<Vec<Metrics>> {
    let integ = scene.integrator.integrator();
    frames
        .iter()
        .map(|f| {
            let p = f.particles(scene.radius, scene.density, path)?;
            let mut sys = System::new(p, scene.sbox, scene.inter.clone()).map_err(|e| Error::input(path, e.to_string()))?;
            sys.compute_forces(integ.terms()).map_err(|e| Error::input(path, e.to_string()))?;
            Ok(super::run::sample(&sys, scene, f.step, scene.dt))
        })
        .collect()
}

// ------------------------------------------------------------------ the deck

/// What the deck runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeckOptions {
    /// Steps of the run (0: forces only, `run 0`).
    pub steps: u64,
    /// Dump every this many steps (positions, velocities, forces; step 0 always).
    pub dump_every: u64,
    /// Thermo output every this many steps.
    pub thermo_every: u64,
}

impl DeckOptions {
    /// The scene's own run: its steps, its dump interval (or one dump at the end).
    pub fn of(scene: &Scene) -> Self {
        Self::steps(scene, scene.steps)
    }

    /// `steps` steps of the scene, dumped at the scene's interval if shorter, else at the end.
    pub fn steps(scene: &Scene, steps: u64) -> Self {
        let every = scene.dump_every.unwrap_or(steps).min(steps).max(1);
        DeckOptions { steps, dump_every: every, thermo_every: scene.metrics_every.min(steps).max(1) }
    }
}

/// Whether LAMMPS can run `scene` with these particles faithfully; the error says why not.
pub fn exportable(scene: &Scene, p: &Particles) -> Result<()> {
    let no = |why: String| Err(Error::input(&scene.path, format!("cannot export to LAMMPS faithfully: {why}")));
    if let DipoleModel::Mutual(_) = scene.inter.dipoles {
        return no("the mutual dipole model solves each moment in the others' fields every step; LAMMPS' point dipoles \
                   (lj/cut/dipole/cut) keep the moments they are given (use model = \"fixed\")"
            .into());
    }
    if scene.gradient.is_some() {
        return no("the scene's external field has a gradient; the deck's dipoles sit in a uniform field (LAMMPS would need \
                   a per-atom force μ0 G m and moments that follow H(x))"
            .into());
    }
    if scene.integrator != IntegratorKind::Verlet {
        return no("the overdamped integrators have no equivalent in this LAMMPS deck, which integrates Newton's law with \
                   fix nve (use integrator = \"verlet\")"
            .into());
    }
    if let Some(i) = (0..p.len()).find(|&i| p.radius[i] != p.radius[0] || p.mass[i] != p.mass[0]) {
        return no(format!(
            "particle {} has radius {:e} m and mass {:e} kg, particle 1 {:e} m and {:e} kg: polydisperse spheres need a contact \
             damping ξ·2√(m_eff k_n) per pair and a drag 6πμR per radius, which gran/hooke's single γn and one fix viscous γ \
             cannot give",
            i + 1,
            p.radius[i],
            p.mass[i],
            p.radius[0],
            p.mass[0]
        ));
    }
    if scene.inter.cutoff.is_none() && scene.sbox.faces.contains(&Faces::Periodic) {
        return no("all pairs with a periodic axis: LAMMPS would need a cutoff beyond half the period and would count images \
                   that mrbench's minimum-image sum does not (give cutoff_diameters)"
            .into());
    }
    if let Some(far) = scene.inter.far {
        return no(format!(
            "multiple time stepping (near_diameters, far_every = {}): lj/cut/dipole/cut has no r-RESPA levels and LAMMPS \
             holds no force between steps; export the scene without it (the same physics with every pair every step)",
            far.every
        ));
    }
    if p.is_empty() {
        return no("the scene has no particles".into());
    }
    Ok(())
}

/// The cutoff LAMMPS uses: the scene's, or for all pairs the box diagonal (no two centres
/// inside a walled box are farther apart), m.
pub fn deck_cutoff(scene: &Scene) -> f64 {
    scene.inter.cutoff.unwrap_or_else(|| (0..3).map(|k| scene.sbox.length(k).powi(2)).sum::<f64>().sqrt())
}

/// A parameter in the shortest text that parses back to the same double.
fn num(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) { format!("{x}") } else { format!("{x:e}") }
}

/// The input deck (`in.deck`) that runs `scene` in LAMMPS from `start.data`.
pub fn deck(scene: &Scene, p: &Particles, opts: &DeckOptions, seed: Option<u64>) -> Result<String> {
    exportable(scene, p)?;
    let r = p.radius[0];
    let m = p.mass[0];
    let kn = scene.inter.contact.kn;
    let xi = scene.inter.contact.xi;
    let meff_pair = m * m / (m + m);
    let gamma_pair = 2.0 * xi * (kn / meff_pair).sqrt();
    let gamma_wall = 2.0 * xi * (kn / m).sqrt();
    let drag = 6.0 * std::f64::consts::PI * scene.inter.viscosity * r;
    let rc = deck_cutoff(scene);
    let mom = scene.inter.fixed_moment(r);
    let mabs = (mom[0] * mom[0] + mom[1] * mom[1] + mom[2] * mom[2]).sqrt();
    let limit = if scene.inter.contact.no_tension { " limit_damping" } else { "" };
    let name = scene.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let h = scene.inter.h_ext;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# {name}{}: the same scene in LAMMPS, written by `mrbench dem export-lammps`.",
        seed.map(|s| format!(" (seed {s})")).unwrap_or_default()
    );
    let _ = writeln!(
        t,
        "# {} spheres of R = {} m, {} kg; H = [{}, {}, {}] A/m; fixed moments |m| = {} A·m²",
        p.len(),
        num(r),
        num(m),
        num(h[0]),
        num(h[1]),
        num(h[2]),
        num(mabs)
    );
    let _ = writeln!(
        t,
        "# written as electric dipoles p = m·√((μ0/4π)/qqr2e) = m·{} C·m per A·m² (qqr2e = {} in units si).",
        num(moment_to_dipole()),
        num(QQR2E_SI)
    );
    let _ = writeln!(t, "# Run: lmp -in in.deck   (or mpirun -np N lmp -in in.deck)");
    t.push_str("units           si\natom_style      hybrid sphere dipole\n");
    let bc: Vec<&str> = scene.sbox.faces.iter().map(|f| if *f == Faces::Periodic { "p" } else { "f" }).collect();
    let _ = writeln!(t, "boundary        {}", bc.join(" "));
    t.push_str("read_data       start.data\n");
    let _ = writeln!(t, "neighbor        {} bin", num(scene.inter.skin));
    t.push_str("neigh_modify    delay 0 every 1 check yes\ncomm_modify     vel yes\n");
    match scene.inter.cutoff {
        Some(_) => {
            let _ = writeln!(
                t,
                "# dipoles within r < {} m ({} diameters), no Lennard-Jones (epsilon = 0);",
                num(rc),
                num(rc / (2.0 * r))
            );
        }
        None => {
            let _ = writeln!(
                t,
                "# dipoles: all pairs (the cutoff {} m is the box diagonal), no Lennard-Jones (epsilon = 0);",
                num(rc)
            );
        }
    }
    let _ = writeln!(
        t,
        "# normal Hooke contacts k_n = {} N/m, gamma_n = 2 xi sqrt(k_n/m_eff), xi = {}, m_eff = m/2; no tangential force",
        num(kn),
        num(xi)
    );
    if scene.inter.contact.no_tension {
        t.push_str("# limit_damping: the total normal force is clipped at zero (no tension)\n");
    }
    let _ = writeln!(
        t,
        "pair_style      hybrid/overlay lj/cut/dipole/cut {} gran/hooke {} 0 {} 0 0 0{limit}",
        num(rc),
        num(kn),
        num(gamma_pair)
    );
    t.push_str("pair_coeff      * * lj/cut/dipole/cut 0.0 1.0\npair_coeff      * * gran/hooke\n");
    if scene.sbox.faces.contains(&Faces::Walls) {
        t.push_str("# walls: the same law with m_eff = m (gamma_n = 2 xi sqrt(k_n/m))\n");
    }
    for k in 0..3 {
        if scene.sbox.faces[k] == Faces::Walls {
            let _ = writeln!(
                t,
                "fix             wall_{a} all wall/gran hooke {} 0 {} 0 0 0{limit} {a}plane {} {}",
                num(kn),
                num(gamma_wall),
                num(scene.sbox.lo[k]),
                num(scene.sbox.hi[k]),
                a = ["x", "y", "z"][k]
            );
        }
    }
    let _ = writeln!(t, "# Stokes drag 6 pi mu R, mu = {} Pa s (immobile fluid)", num(scene.inter.viscosity));
    let _ = writeln!(t, "fix             drag all viscous {}", num(drag));
    t.push_str("# velocity Verlet without rotation: the dipoles keep their direction\nfix             integrate all nve\n");
    let _ = writeln!(t, "timestep        {}", num(scene.dt));
    let _ = writeln!(t, "thermo          {}\nthermo_style    custom step atoms ke", opts.thermo_every.max(1));
    let _ = writeln!(
        t,
        "dump            traj all custom {} dump.lammpstrj id type x y z vx vy vz radius fx fy fz",
        opts.dump_every.max(1)
    );
    t.push_str("dump_modify     traj format float %.17g sort id\n");
    let _ = writeln!(t, "run             {}", opts.steps);
    if !opts.steps.is_multiple_of(opts.dump_every.max(1)) {
        t.push_str("# the last step is not a multiple of the dump interval: write it separately\n");
        t.push_str(
            "write_dump      all custom final.lammpstrj id type x y z vx vy vz radius fx fy fz modify format float %.17g sort id\n",
        );
    }
    Ok(t)
}

/// What [`export`] wrote.
#[derive(Clone, Debug)]
pub struct Exported {
    pub deck: PathBuf,
    pub data: PathBuf,
}

/// Writes `dir/in.deck` and `dir/start.data` for `scene` starting from `p` (moments set by
/// the scene's fixed model; `p`'s own are ignored). `cd dir && lmp -in in.deck` runs it.
pub fn export(scene: &Scene, p: &Particles, dir: &Path, opts: &DeckOptions, seed: Option<u64>) -> Result<Exported> {
    let text = deck(scene, p, opts, seed)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut q = p.clone();
    for i in 0..q.len() {
        let m = scene.inter.fixed_moment(q.radius[i]);
        for k in 0..3 {
            q.m[k][i] = m[k];
        }
    }
    let name = scene.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let title = format!(
        "LAMMPS data file of {name}{} by mrbench (atom style hybrid sphere dipole, SI)",
        seed.map(|s| format!(", seed {s},")).unwrap_or_default()
    );
    let out = Exported { deck: dir.join("in.deck"), data: dir.join("start.data") };
    crate::io::write_atomic(&out.deck, text.as_bytes())?;
    write_data(&out.data, &q, &scene.sbox, scene.density, &title)?;
    Ok(out)
}

// ------------------------------------------------------------------ running LAMMPS

/// A finished LAMMPS run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LammpsRun {
    /// The folder it ran in (outputs: dump.lammpstrj, log.lammps).
    pub dir: PathBuf,
    /// MPI ranks (1: serial, no mpirun).
    pub procs: usize,
    pub steps: u64,
    /// Wall time of the whole command (start-up, reading, set-up and the loop), s.
    pub wall_s: f64,
    /// LAMMPS' own "Loop time" of the run, s.
    pub loop_s: f64,
    /// Steps per second of the loop (steps / loop time).
    pub steps_per_s: f64,
}

/// Runs `lmp -in in.deck` in `dir` (under `mpirun -np N` for `np` > 1, one OpenMP thread per
/// rank) and reads LAMMPS' loop time from its output.
pub fn run_in(dir: &Path, np: usize) -> Result<LammpsRun> {
    let np = np.max(1);
    let mut cmd = if np > 1 {
        let mut c = std::process::Command::new("mpirun");
        c.arg("-np").arg(np.to_string());
        if np > std::thread::available_parallelism().map_or(1, |n| n.get()) {
            c.arg("--oversubscribe");
        }
        c.arg("lmp");
        // Open MPI refuses to start as root without these (containers, CI)
        c.env("OMPI_ALLOW_RUN_AS_ROOT", "1").env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
        c
    } else {
        std::process::Command::new("lmp")
    };
    cmd.args(["-in", "in.deck", "-nocite"]).current_dir(dir).env("OMP_NUM_THREADS", "1");
    let t0 = Instant::now();
    let out =
        cmd.output().map_err(|e| Error::External(format!("cannot run lmp{}: {e}", if np > 1 { " under mpirun" } else { "" })))?;
    let wall_s = t0.elapsed().as_secs_f64();
    let screen = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let tail = || screen.lines().rev().take(15).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n");
    if !out.status.success() || screen.contains("ERROR") {
        return Err(Error::External(format!("lmp -in in.deck in {} failed ({}):\n{}", dir.display(), out.status, tail())));
    }
    // "Loop time of 1.234 on 2 procs for 2000 steps with 1000 atoms"
    let (loop_s, steps) = screen
        .lines()
        .rev()
        .filter_map(|l| {
            let f: Vec<&str> = l.strip_prefix("Loop time of ")?.split_whitespace().collect();
            Some((f.first()?.parse::<f64>().ok()?, f.get(5)?.parse::<u64>().ok()?))
        })
        .next()
        .ok_or_else(|| Error::External(format!("lmp printed no 'Loop time' line in {}:\n{}", dir.display(), tail())))?;
    Ok(LammpsRun { dir: dir.to_path_buf(), procs: np, steps, wall_s, loop_s, steps_per_s: steps as f64 / loop_s.max(1e-12) })
}

/// Exports `scene` from `p` into a new temporary folder and runs it there (`np` ranks); the
/// folder lives as long as the returned handle.
pub fn run_scene(
    scene: &Scene,
    p: &Particles,
    opts: &DeckOptions,
    seed: Option<u64>,
    np: usize,
) -> Result<(tempfile::TempDir, LammpsRun)> {
    let tmp = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    export(scene, p, tmp.path(), opts, seed)?;
    let run = run_in(tmp.path(), np)?;
    Ok((tmp, run))
}

// ------------------------------------------------------------------ mrbench's own dumps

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dipole_scale_reproduces_the_magnetic_prefactor() {
        let s = moment_to_dipole();
        let m = 6.09e-11;
        let lhs = QQR2E_SI * (m * s) * (m * s);
        assert!((lhs - MU0_4PI * m * m).abs() <= 4.0 * f64::EPSILON * MU0_4PI * m * m);
    }

    #[test]
    fn numbers_in_the_deck_parse_back_exactly() {
        for x in [1.6e-8, 200.0, 3.0000000000000004e-5, 0.3, 1.1780972450961724e-5, 12345678.9, 0.0, -2e5] {
            assert_eq!(num(x).parse::<f64>().unwrap(), x, "{}", num(x));
        }
    }
}
