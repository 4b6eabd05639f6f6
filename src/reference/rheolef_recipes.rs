//! The records of Rheolef's Mosolov augmented Lagrangian (`reference/rheolef/*`,
//! [`crate::flow::rheolef`]) on mrbench's own duct meshes: the square of `gmsh/duct_square.msh`
//! at Bi = 0 and 0.2, the valve channel's 3 × 1 rectangle (`Mesh::structured_rectangle`, 48 × 16
//! cells) at Bi = 0.2, all P1 with the example's own r, tolerance and iteration cap, and the
//! rectangle under P2 over a ladder of meshes (which mesh Rheolef needs for Q* within 1e-3).

use super::{Made, Recipe, Tolerance};
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::rheolef::{PACKAGES, Rheolef, RheolefRun, SHIPPED, Settings, write_geo};
use crate::mesh::{Mesh, ReadOptions, read_msh};
use std::collections::BTreeMap;
use std::path::Path;

/// The valve channel's section: 3 mm wide, 1 mm gap (H).
pub const WIDTH: f64 = 3e-3;
pub const GAP: f64 = 1e-3;

/// The ALG2 tolerance mrbench is held to the P1 records at. Its rule is relative to the
/// Newtonian solution, so it leaves errors of order t·Q_N in Q* and t·‖u_N‖ in u*: at
/// t = 1e-7 and Bi = 0.2, against Rheolef run to 10 000 iterations (its Q* within 2e-11 of its
/// limit), 1.9 t Q_N (square) and 1.8 t Q_N (3 × 1) in Q*, 2.6 t ‖u_N‖ in u* on both.
pub const ALG2_TOLERANCE: f64 = 1e-7;

/// How many times t·Q_N and t·‖u_N‖ (t = [`ALG2_TOLERANCE`]) the P1 records allow between
/// the two codes: 1.5 times the largest factor measured, for ALG2's rule estimates its error
/// from the contraction of its increments and bounds none.
pub const ALG2_FACTOR: f64 = 4.0;

/// The P2 mesh ladder of the rectangle, cells across the gap (h = H/n).
pub const P2_LADDER: [usize; 4] = [8, 16, 32, 48];

/// The P2 ladder's solver settings: r = 10, the tolerance 1e-6 on max|Δσ|, at most 1500
/// iterations (r = 100 as shipped needs thousands of iterations more on the finest mesh).
pub const P2_SETTINGS: Settings = Settings { order: Order::P2, bingham: 0.2, r: 10.0, tolerance: 1e-6, max_iterations: 1500 };

/// A duct mesh of the records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DuctMesh {
    /// A committed gmsh mesh (metres); H is its bounding box's shorter side.
    File(&'static str),
    /// The 3H × H rectangle, `Mesh::structured_rectangle` with 3n × n cells, H = [`GAP`].
    Rectangle { cells: usize },
}

impl DuctMesh {
    /// The mesh (metres) and its length H.
    pub fn load(&self, root: &Path) -> Result<(Mesh, f64)> {
        match *self {
            DuctMesh::File(rel) => {
                let m = read_msh(&root.join(rel), ReadOptions::default())?;
                let b = m.bounding_box();
                let h = (b.max[0] - b.min[0]).min(b.max[1] - b.min[1]);
                Ok((m, h))
            }
            DuctMesh::Rectangle { cells } => Ok((Mesh::structured_rectangle(WIDTH, GAP, 3 * cells, cells), GAP)),
        }
    }

    /// How the record's command names the mesh.
    pub fn describe(&self) -> String {
        match *self {
            DuctMesh::File(rel) => rel.to_string(),
            DuctMesh::Rectangle { cells } => {
                format!("Mesh::structured_rectangle(3e-3, 1e-3, {}, {cells})", 3 * cells)
            }
        }
    }
}

/// A P1 record on one of mrbench's meshes: the same discrete problem in both codes.
#[derive(Clone, Copy, Debug)]
pub struct SameMesh {
    pub id: &'static str,
    pub mesh: DuctMesh,
    /// mrbench's Bi = τ0/(G H).
    pub bingham: f64,
}

/// The P1 records.
pub const SAME_MESH: [SameMesh; 3] = [
    SameMesh { id: "rheolef/duct_square_newtonian", mesh: DuctMesh::File("gmsh/duct_square.msh"), bingham: 0.0 },
    SameMesh { id: "rheolef/duct_square_bi02", mesh: DuctMesh::File("gmsh/duct_square.msh"), bingham: 0.2 },
    SameMesh { id: "rheolef/duct_1x3_bi02_p1", mesh: DuctMesh::Rectangle { cells: 16 }, bingham: 0.2 },
];

pub fn recipes() -> Vec<Recipe> {
    vec![
        recipe(
            SAME_MESH[0].id,
            "Rheolef's Mosolov augmented Lagrangian (rheolef-doc 7.2, the example's class under mrbench's driver) on gmsh/duct_square.msh in units of its side, P1, Bi = 0: the Newtonian solution, Q* and u* at every vertex.",
            |root, tmp| same_mesh(root, tmp, &SAME_MESH[0]),
        ),
        recipe(
            SAME_MESH[1].id,
            "As rheolef/duct_square_newtonian at mrbench's Bi = τ0/(G a) = 0.2 (Rheolef's Bi = 0.4), with the example's r = 100, tolerance 1e-10 on max|Δσ| and 10 000 iterations.",
            |root, tmp| same_mesh(root, tmp, &SAME_MESH[1]),
        ),
        recipe(
            SAME_MESH[2].id,
            "The valve channel's 3 × 1 section (Mesh::structured_rectangle, 48 × 16 cells, in units of the 1 mm gap H), P1, mrbench's Bi = τ0/(G H) = 0.2, the example's r = 100, tolerance 1e-10 and 10 000 iterations: Q* and u* at every vertex.",
            |root, tmp| same_mesh(root, tmp, &SAME_MESH[2]),
        ),
        recipe(
            "rheolef/duct_1x3_bi02_p2",
            "The 3 × 1 section under P2 at Bi = 0.2 on Mesh::structured_rectangle with h = H/8, H/16, H/32, H/48 (r = 10, tolerance 1e-6 on max|Δσ|, at most 1500 iterations): Rheolef's Q* per mesh, which its yield projection at the vertices overestimates on coarse meshes.",
            p2_ladder,
        ),
    ]
}

/// A recipe run by Rheolef's driver ([`Rheolef::build`] needs `rheolef-config`).
fn recipe(id: &'static str, description: &'static str, run: fn(&Path, &Path) -> Result<Made>) -> Recipe {
    Recipe { id, program: "rheolef-config", package: PACKAGES, description, run }
}

fn exact(why: &str) -> Tolerance {
    Tolerance { abs: Some(0.0), rel: None, why: why.into() }
}

/// The command a record shows: the conversion, the build and the run.
fn command(mesh: &DuctMesh, s: &Settings) -> String {
    format!(
        "mrbench writes {} over H, its wall as `boundary`, to duct.msh && msh2geo duct.msh > duct.geo && \
         $(rheolef-config --cxx) $(rheolef-config --includes) -I$(rheolef-config --exampledir) mosolov_mrbench.cc \
         -o mosolov_mrbench $(rheolef-config --libs) && ./mosolov_mrbench duct.geo {}",
        mesh.describe(),
        s.args().join(" ")
    )
}

/// Converts the case's mesh in `dir` and runs Rheolef on it.
fn run_on(root: &Path, dir: &Path, mesh: &DuctMesh, s: &Settings) -> Result<(RheolefRun, std::path::PathBuf)> {
    let (m, h) = mesh.load(root)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let geo = write_geo(&m, h, dir, &mesh.describe())?;
    Ok((Rheolef::build()?.run(&geo, s)?, geo))
}

/// u* at the vertices as `u.txt`: x/H, y/H, u* per line (shortest round-trip digits).
fn write_vertices(path: &Path, run: &RheolefRun) -> Result<()> {
    let mut s = String::from("x_over_h,y_over_h,u_star\n");
    for v in &run.vertices {
        s += &format!("{:e},{:e},{:e}\n", v[0], v[1], v[2]);
    }
    crate::io::write_atomic(path, s.as_bytes())
}

/// Reads a record's `u.txt`: (x/H, y/H, u*) per vertex, errors naming the file and line.
pub fn read_vertices(path: &Path) -> Result<Vec<[f64; 3]>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines();
    if lines.next() != Some("x_over_h,y_over_h,u_star") {
        return Err(Error::input(path, "line 1: expected the header x_over_h,y_over_h,u_star"));
    }
    lines
        .enumerate()
        .map(|(k, l)| {
            let v: Vec<f64> = l
                .split(',')
                .map(|t| t.trim().parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| Error::input(path, format!("line {}: `{l}` is not three numbers", k + 2)))?;
            match v.as_slice() {
                &[x, y, u] => Ok([x, y, u]),
                _ => Err(Error::input(path, format!("line {}: `{l}` is not three numbers", k + 2))),
            }
        })
        .collect()
}

fn same_mesh(root: &Path, tmp: &Path, case: &SameMesh) -> Result<Made> {
    let s = Settings { bingham: case.bingham, ..SHIPPED };
    let (run, geo) = run_on(root, tmp, &case.mesh, &s)?;
    let (newtonian, _) = run_on(root, &tmp.join("newtonian"), &case.mesh, &Settings { bingham: 0.0, ..SHIPPED })?;
    let u = tmp.join("u.txt");
    write_vertices(&u, &run)?;
    let case_dir = format!("reference/{}", case.id);
    let mut values = BTreeMap::new();
    let mut tolerances = BTreeMap::new();
    let mut put = |k: &str, v: f64, t: Tolerance| {
        values.insert(k.to_string(), v);
        tolerances.insert(k.to_string(), t);
    };
    put("bingham_number", case.bingham, exact("mrbench's Bi = τ0/(G H) of the case; Rheolef ran at 2 Bi (exact)"));
    put("iterations", run.iterations as f64, exact("Rheolef's iterations as it reported them (not compared)"));
    put("final_residue", run.residue, exact("Rheolef's last max|Δσ| as it reported it (not compared)"));
    put(
        "newtonian_flow_rate_star",
        newtonian.flow_rate_star,
        exact("Rheolef's Q* at Bi = 0 on the same mesh: the scale of the tolerances (not compared)"),
    );
    let umax = newtonian.vertices.iter().map(|v| v[2].abs()).fold(0.0, f64::max);
    if case.bingham == 0.0 {
        let why = "both codes solve the same linear P1 system directly (Rheolef stops at its first iteration, \
                   max|Δσ| at round-off): they differ by the solves' round-off, κ·ε with κ ≈ 1e3 for the \
                   stiffness matrix at h = a/32, and by msh2geo's 15-digit coordinates; 1e-10 is 100 times that";
        put("flow_rate_star", run.flow_rate_star, Tolerance { abs: None, rel: Some(1e-10), why: why.into() });
        put("u_difference_over_newtonian", 0.0, Tolerance { abs: Some(1e-10), rel: None, why: why.into() });
    } else {
        let t = ALG2_TOLERANCE;
        let why = format!(
            "the same discrete problem in both codes; ALG2 in mrbench stopped at t = {t:e} (relative to the Newtonian \
             solution), Rheolef at 10 000 iterations (its Q* within 2e-11 of its limit): {ALG2_FACTOR}·t·Q_N*"
        );
        put(
            "flow_rate_star",
            run.flow_rate_star,
            Tolerance { abs: Some(ALG2_FACTOR * t * newtonian.flow_rate_star), rel: None, why },
        );
        let why = format!(
            "‖u* − u*_Rheolef‖ over ‖u*_N‖ in the lumped L2 norm of ALG2's rule (∫φ_i at the vertices): the same rule \
             as Q*, {ALG2_FACTOR}·t"
        );
        put("u_difference_over_newtonian", 0.0, Tolerance { abs: Some(ALG2_FACTOR * t), rel: None, why });
    }
    put(
        "max_newtonian_u_star",
        umax,
        exact("the largest Newtonian u* on the mesh (the scale of the largest vertex difference, a note)"),
    );
    Ok(Made {
        command: command(&case.mesh, &s),
        inputs: match case.mesh {
            DuctMesh::File(rel) => vec![rel.to_string()],
            DuctMesh::Rectangle { .. } => vec![],
        },
        outputs: vec![(geo, format!("{case_dir}/duct.geo")), (u, format!("{case_dir}/u.txt"))],
        values,
        tolerances,
    })
}

/// Rheolef's P2 Q* on the rectangle per mesh of [`P2_LADDER`].
fn p2_ladder(root: &Path, tmp: &Path) -> Result<Made> {
    let mut values = BTreeMap::new();
    let mut tolerances = BTreeMap::new();
    let mut commands = Vec::new();
    for n in P2_LADDER {
        let mesh = DuctMesh::Rectangle { cells: n };
        let (run, _) = run_on(root, &tmp.join(format!("h{n}")), &mesh, &P2_SETTINGS)?;
        commands.push(command(&mesh, &P2_SETTINGS));
        for (k, v, why) in [
            (
                format!("flow_rate_star_h{n}"),
                run.flow_rate_star,
                "Rheolef's P2 Q* on this mesh (its discretisation, read by the bench and the page)",
            ),
            (format!("iterations_h{n}"), run.iterations as f64, "Rheolef's iterations as it reported them"),
            (format!("final_residue_h{n}"), run.residue, "Rheolef's last max|Δσ| as it reported it"),
        ] {
            values.insert(k.clone(), v);
            tolerances.insert(k, exact(why));
        }
    }
    values.insert("bingham_number".into(), P2_SETTINGS.bingham);
    tolerances.insert("bingham_number".into(), exact("mrbench's Bi = τ0/(G H); Rheolef ran at 2 Bi (exact)"));
    Ok(Made { command: commands.join(" ; "), inputs: vec![], outputs: vec![], values, tolerances })
}
