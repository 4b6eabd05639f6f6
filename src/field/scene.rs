//! Field scenes: a TOML file that names the mesh, the formulation, materials, the regions'
//! materials and coils, Dirichlet boundaries and probes (schema in the README). Names in the
//! file become types here, once; unknown keys are errors naming the key and the file.
//!
//! ```toml
//! mesh = "valve.msh"          # relative to this file; MSH 2.2 or 4.1
//! length_unit = 1.0           # metres per mesh unit
//! formulation = "planar"      # or "axisymmetric"
//! depth = 0.02                # m, planar only
//! order = 1                   # 1 or 2
//! [materials.iron]
//! bh_curve = "m19.csv"        # columns H_A_per_m,B_T
//! fill_factor = 0.95
//! [materials.air]
//! mu_r = 1.0
//! [materials.magnet]          # a permanent magnet: B = μ0 μr (H + H_c), H_c along the angle
//! mu_r = 1.045
//! coercivity_A_per_m = 883310.0
//! magnetization_deg = 90.0    # from +x in the mesh plane (axisymmetric: from +r towards +z)
//! [[regions]]                 # physical group name or tag → material and source
//! group = "coil_plus"
//! material = "air"
//! turns = 70
//! current_A = 2.0             # overridden by --current
//! [[boundaries]]
//! group = "outer"
//! a = 0.0                     # Wb/m (or one of the two forms below)
//! # uniform_field_t = [0.0, 0.1]   # A = the potential of this uniform B (T): planar
//! #                                # A_z = B_x y − B_y x, axisymmetric A_φ = B_z r/2 (B_r = 0)
//! # open = { radius = 0.05 }       # asymptotic boundary on a circle of this radius (m)
//! #                                # about centre = [0, 0], harmonic = 1 (solver module doc)
//! [[forces]]                  # force on a region by the weighted stress tensor
//! name = "armature"
//! group = "armature"
//! [[probes]]
//! name = "gap_centre"
//! point = [0.0, 0.0]
//! [[probes]]
//! name = "pole_to_pole"
//! line = { from = [0.0, -1.5e-3], to = [0.0, 1.5e-3], n = 101 }
//! ```

use super::material::{BhCurve, Material};
use super::post::RegionForce;
use super::solver::{FieldError, FieldProblem, Formulation, OpenBoundary};
use crate::error::{Error, Result};
use crate::fem::{Order, Space};
use crate::limits;
use crate::mesh::{GroupRef, Mesh, ReadOptions, read_msh};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    mesh: PathBuf,
    #[serde(default = "one")]
    length_unit: f64,
    formulation: FormulationName,
    depth: Option<f64>,
    #[serde(default = "order_one")]
    order: OrderFile,
    materials: BTreeMap<String, MaterialFile>,
    regions: Vec<RegionFile>,
    #[serde(default)]
    boundaries: Vec<BoundaryFile>,
    #[serde(default)]
    probes: Vec<ProbeFile>,
    #[serde(default)]
    forces: Vec<ForceFile>,
}

fn one() -> f64 {
    1.0
}
fn order_one() -> OrderFile {
    OrderFile(Order::P1)
}

/// `formulation`: serde's error for any other value lists these, with the line.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
enum FormulationName {
    Planar,
    Axisymmetric,
}

/// `order = 1 | 2`: read as an integer, refused (with the line) unless it is one of them.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(try_from = "i64")]
struct OrderFile(Order);

impl TryFrom<i64> for OrderFile {
    type Error = String;

    fn try_from(o: i64) -> std::result::Result<Self, String> {
        match o {
            1 => Ok(OrderFile(Order::P1)),
            2 => Ok(OrderFile(Order::P2)),
            o => Err(format!("order = {o}: expected 1 or 2")),
        }
    }
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct MaterialFile {
    mu_r: Option<f64>,
    bh_curve: Option<PathBuf>,
    fill_factor: Option<f64>,
    /// A permanent magnet: the coercivity H_c (A/m) of B = μ0 μr (H + H_c) and its direction
    /// in the mesh plane (degrees from +x; axisymmetric: from +r towards +z).
    #[serde(rename = "coercivity_A_per_m")]
    coercivity: Option<f64>,
    magnetization_deg: Option<f64>,
}

#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(untagged)]
enum GroupFile {
    Tag(i32),
    Name(String),
}

impl GroupFile {
    fn to_ref(&self) -> GroupRef {
        match self {
            GroupFile::Tag(t) => GroupRef::Tag(*t),
            GroupFile::Name(n) => GroupRef::Name(n.clone()),
        }
    }
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct RegionFile {
    group: GroupFile,
    material: String,
    turns: Option<f64>,
    #[serde(rename = "current_A")]
    current_a: Option<f64>,
    #[serde(rename = "current_density_A_m2")]
    current_density: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct BoundaryFile {
    group: GroupFile,
    a: Option<f64>,
    uniform_field_t: Option<[f64; 2]>,
    open: Option<OpenFile>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct OpenFile {
    radius: f64,
    harmonic: Option<f64>,
    centre: Option<[f64; 2]>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct ForceFile {
    name: String,
    group: GroupFile,
}

/// What a `[[boundaries]]` entry imposes.
#[derive(Clone, Debug, PartialEq)]
pub enum BoundaryKind {
    /// A = value (Wb/m planar, T·m axisymmetric).
    Value(f64),
    /// A = the potential of the uniform field B (T): planar A_z = B_x y − B_y x,
    /// axisymmetric A_φ = B_z r/2 (B_r must be 0).
    UniformField([f64; 2]),
    /// The asymptotic boundary on a circle (m) with the exterior's lowest harmonic.
    Open { radius: f64, harmonic: f64, centre: [f64; 2] },
}

impl BoundaryKind {
    /// The Dirichlet value at `x` (m), `None` for an open boundary.
    pub fn value_at(&self, formulation: Formulation, x: [f64; 2]) -> Option<f64> {
        match (self, formulation) {
            (BoundaryKind::Value(a), _) => Some(*a),
            (BoundaryKind::UniformField(b), Formulation::Planar { .. }) => Some(b[0] * x[1] - b[1] * x[0]),
            (BoundaryKind::UniformField(b), Formulation::Axisymmetric) => Some(0.5 * b[1] * x[0]),
            (BoundaryKind::Open { .. }, _) => None,
        }
    }
}

/// A boundary of the scene: the line group (tag, name) and what it imposes.
#[derive(Clone, Debug, PartialEq)]
pub struct Boundary {
    pub tag: i32,
    pub name: String,
    pub kind: BoundaryKind,
}

/// A `[[forces]]` entry: the force on a 2D group.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceSpec {
    pub name: String,
    pub tag: i32,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct ProbeFile {
    name: String,
    point: Option<[f64; 2]>,
    line: Option<LineFile>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct LineFile {
    from: [f64; 2],
    to: [f64; 2],
    n: i64,
}

/// A probe: a point or a line of `n` points (m).
#[derive(Clone, Debug, PartialEq)]
pub enum Probe {
    Point { name: String, at: [f64; 2] },
    Line { name: String, from: [f64; 2], to: [f64; 2], n: usize },
}

impl Probe {
    pub fn name(&self) -> &str {
        match self {
            Probe::Point { name, .. } | Probe::Line { name, .. } => name,
        }
    }

    /// The points and their distance s along the probe (m).
    pub fn points(&self) -> Vec<(f64, [f64; 2])> {
        match self {
            Probe::Point { at, .. } => vec![(0.0, *at)],
            Probe::Line { from, to, n, .. } => {
                let len = (to[0] - from[0]).hypot(to[1] - from[1]);
                (0..*n)
                    .map(|k| {
                        let t = if *n > 1 { k as f64 / (*n - 1) as f64 } else { 0.0 };
                        (t * len, [from[0] + t * (to[0] - from[0]), from[1] + t * (to[1] - from[1])])
                    })
                    .collect()
            }
        }
    }
}

/// A coil side: region, turns, current (A) and its cross-section (m²).
#[derive(Clone, Debug, PartialEq)]
pub struct CoilSide {
    pub group: String,
    pub tag: i32,
    pub turns: f64,
    pub current: f64,
    pub area: f64,
}

/// A material as the scene defines it (kept for exporting the same problem to GetDP).
#[derive(Clone, Debug, PartialEq)]
pub struct NamedMaterial {
    pub name: String,
    pub material: Material,
    /// A permanent magnet's H_c vector in the mesh plane, A/m ([0, 0] for none).
    pub coercivity: [f64; 2],
}

impl NamedMaterial {
    /// Whether it is a permanent magnet (a nonzero H_c).
    pub fn is_magnet(&self) -> bool {
        self.coercivity != [0.0; 2]
    }
}

/// A loaded scene: the mesh and everything needed to build the problem at any current.
#[derive(Clone, Debug)]
pub struct Scene {
    pub path: PathBuf,
    pub mesh_path: PathBuf,
    pub mesh: Mesh,
    pub formulation: Formulation,
    pub order: Order,
    pub materials: Vec<NamedMaterial>,
    /// Physical tag → material index, for every 2D group of the mesh.
    pub region_material: BTreeMap<i32, usize>,
    /// Physical tag → source current density (A/m²) at the scene's currents.
    pub region_current_density: BTreeMap<i32, f64>,
    pub coils: Vec<CoilSide>,
    pub boundaries: Vec<Boundary>,
    pub probes: Vec<Probe>,
    pub forces: Vec<ForceSpec>,
    /// Files the materials were read from (B–H tables), for reference records.
    pub material_files: Vec<PathBuf>,
}

impl Scene {
    /// Reads a scene file and its mesh and B–H tables (paths relative to the scene file).
    pub fn read(path: &Path) -> Result<Scene> {
        Scene::read_with_mesh(path, None)
    }

    /// [`Scene::read`] with another mesh of the same geometry in place of the scene's own
    /// (a refinement study): its regions must satisfy the scene as the original does.
    pub fn read_with_mesh(path: &Path, mesh_override: Option<&Path>) -> Result<Scene> {
        let f: SceneFile = crate::toml_file::read_toml(path)?;
        let formulation = header(&f, path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let mesh_path = mesh_override.map(Path::to_path_buf).unwrap_or_else(|| dir.join(&f.mesh));
        let mesh = read_msh(&mesh_path, ReadOptions { length_unit: f.length_unit })?;
        Scene::assemble(path, f, formulation, mesh_path, mesh)
    }

    /// A scene from the text of a scene file and a mesh made in memory (a valve design's):
    /// `origin` is the file the text stands for (errors name it; B–H tables are relative to
    /// its folder), `mesh_path` what errors call the mesh. The text's `mesh` key names the
    /// file the mesh would be written to; `length_unit` must be 1 (the mesh is in metres).
    pub fn from_text(text: &str, origin: &Path, mesh: Mesh, mesh_path: PathBuf) -> Result<Scene> {
        let f: SceneFile = crate::toml_file::parse_toml(text, origin)?;
        let formulation = header(&f, origin)?;
        if f.length_unit != 1.0 {
            return Err(Error::input(origin, "length_unit: a mesh made in memory is in metres: expected 1"));
        }
        Scene::assemble(origin, f, formulation, mesh_path, mesh)
    }

    /// The scene of the file `f` (read from `path`) on its mesh.
    fn assemble(path: &Path, f: SceneFile, formulation: Formulation, mesh_path: PathBuf, mesh: Mesh) -> Result<Scene> {
        let bad = |msg: String| Error::input(path, msg);
        let dir = path.parent().unwrap_or(Path::new("."));
        let OrderFile(order) = f.order;
        let mut materials = Vec::new();
        let mut material_files = Vec::new();
        let mut index = BTreeMap::new();
        for (name, m) in &f.materials {
            let material = match (m.mu_r, &m.bh_curve) {
                (Some(mu), None) => {
                    if m.fill_factor.is_some() {
                        return Err(bad(format!("materials.{name}: fill_factor needs bh_curve (a linear material has none)")));
                    }
                    limits::MU_R.check(mu).map_err(|e| bad(format!("materials.{name}.mu_r: {e}")))?;
                    Material::Linear { mu_r: mu }
                }
                (None, Some(csv)) => {
                    // the factor is the scene's, checked here, so that its error names this key
                    let fill = m.fill_factor.unwrap_or(1.0);
                    if !(fill > 0.0 && fill <= 1.0) {
                        return Err(bad(format!(
                            "materials.{name}.fill_factor: expected a fraction of iron in the lamination stack, 0 < f ≤ 1, found {}",
                            limits::num(fill)
                        )));
                    }
                    material_files.push(dir.join(csv));
                    Material::Nonlinear(BhCurve::read(&dir.join(csv), fill)?)
                }
                _ => return Err(bad(format!("materials.{name}: give exactly one of mu_r and bh_curve"))),
            };
            let coercivity = match (m.coercivity, m.magnetization_deg) {
                (None, None) => [0.0; 2],
                (Some(hc), Some(deg)) => {
                    if !(hc.is_finite() && hc >= 0.0) {
                        return Err(bad(format!("materials.{name}.coercivity_A_per_m must be ≥ 0 and finite, got {hc}")));
                    }
                    if !(deg.is_finite() && deg.abs() <= 360.0) {
                        return Err(bad(format!(
                            "materials.{name}.magnetization_deg: expected an angle from -360 to 360 degrees from +x, found {}",
                            limits::num(deg)
                        )));
                    }
                    if !material.is_linear() {
                        return Err(bad(format!(
                            "materials.{name}: a magnet (coercivity_A_per_m) needs a linear recoil law, mu_r, not bh_curve"
                        )));
                    }
                    let t = deg.to_radians();
                    [hc * t.cos(), hc * t.sin()]
                }
                _ => {
                    return Err(bad(format!(
                        "materials.{name}: a magnet needs both coercivity_A_per_m (A/m) and magnetization_deg (degrees from +x)"
                    )));
                }
            };
            index.insert(name.clone(), materials.len());
            materials.push(NamedMaterial { name: name.clone(), material, coercivity });
        }
        let group_of = |g: &GroupFile, dim: u8, what: &str| -> Result<(i32, String)> {
            let r = g.to_ref();
            let found = mesh.groups.iter().find(|p| {
                p.dim == dim
                    && (matches!(&r, GroupRef::Tag(t) if *t == p.tag)
                        || matches!(&r, GroupRef::Name(n) if p.name.as_deref() == Some(n)))
            });
            match found {
                Some(p) => Ok((p.tag, p.name.clone().unwrap_or_else(|| p.tag.to_string()))),
                None => {
                    let have: Vec<String> = mesh
                        .groups
                        .iter()
                        .filter(|p| p.dim == dim)
                        .map(|p| p.name.clone().unwrap_or_else(|| p.tag.to_string()))
                        .collect();
                    Err(bad(format!(
                        "{what} group {r} is not a {dim}D physical group of {}; it has: {}",
                        mesh_path.display(),
                        have.join(", ")
                    )))
                }
            }
        };
        let tri = mesh.triangles().map_err(|e| Error::input(&mesh_path, e))?;
        let mut region_material = BTreeMap::new();
        let mut region_current_density = BTreeMap::new();
        let mut coils = Vec::new();
        for r in &f.regions {
            let (tag, name) = group_of(&r.group, 2, "regions")?;
            let &m = index.get(&r.material).ok_or_else(|| {
                bad(format!(
                    "regions: material \"{}\" is not defined; [materials] has: {}",
                    r.material,
                    f.materials.keys().cloned().collect::<Vec<_>>().join(", ")
                ))
            })?;
            if region_material.insert(tag, m).is_some() {
                return Err(bad(format!("regions: group {name} is listed twice")));
            }
            let area: f64 = (0..tri.len()).filter(|&e| tri.physical[e] == tag).map(|e| mesh.element_measure(tri, e)).sum();
            let j = match (r.turns, r.current_a, r.current_density) {
                (Some(n), Some(i), None) => {
                    if n.fract() != 0.0 || limits::TURNS.check_u64(n as u64).is_err() {
                        return Err(bad(format!(
                            "regions: group {name}: turns: {}, found {}",
                            limits::TURNS.expected(),
                            limits::num(n)
                        )));
                    }
                    if !(i.abs() <= limits::CURRENT.max) {
                        return Err(bad(format!(
                            "regions: group {name}: current_A: {}, found {}",
                            signed(&limits::CURRENT),
                            limits::num(i)
                        )));
                    }
                    coils.push(CoilSide { group: name.clone(), tag, turns: n, current: i, area });
                    let j = n * i / area;
                    if !(j.abs() <= limits::CURRENT_DENSITY.max) {
                        return Err(bad(format!(
                            "regions: group {name}: turns × current_A over the group's {area:e} m² is {j:e} A/m²: {}",
                            signed(&limits::CURRENT_DENSITY)
                        )));
                    }
                    j
                }
                (None, None, Some(j)) => {
                    if !(j.abs() <= limits::CURRENT_DENSITY.max) {
                        return Err(bad(format!(
                            "regions: group {name}: current_density_A_m2: {}, found {}",
                            signed(&limits::CURRENT_DENSITY),
                            limits::num(j)
                        )));
                    }
                    j
                }
                (None, None, None) => 0.0,
                _ => {
                    return Err(bad(format!(
                        "regions: group {name}: give turns and current_A together, or current_density_A_m2, or neither"
                    )));
                }
            };
            region_current_density.insert(tag, j);
        }
        for g in mesh.groups.iter().filter(|g| g.dim == 2) {
            if !region_material.contains_key(&g.tag) {
                return Err(bad(format!(
                    "the mesh's 2D group {} has no [[regions]] entry: every region needs a material",
                    g.name.clone().unwrap_or_else(|| g.tag.to_string())
                )));
            }
        }
        let mut boundaries = Vec::new();
        for b in &f.boundaries {
            let (tag, name) = group_of(&b.group, 1, "boundaries")?;
            let kind = match (b.a, b.uniform_field_t, &b.open) {
                (Some(a), None, None) if a.is_finite() => BoundaryKind::Value(a),
                (Some(_), None, None) => return Err(bad(format!("boundaries: group {name}: a must be finite"))),
                (None, Some(u), None) => {
                    if !u.iter().all(|v| v.is_finite()) {
                        return Err(bad(format!("boundaries: group {name}: uniform_field_t must be finite (T)")));
                    }
                    if formulation == Formulation::Axisymmetric && u[0] != 0.0 {
                        return Err(bad(format!(
                            "boundaries: group {name}: uniform_field_t = [{}, {}]: an axisymmetric uniform field is axial, [0, B_z] (a uniform B_r is not divergence-free)",
                            u[0], u[1]
                        )));
                    }
                    BoundaryKind::UniformField(u)
                }
                (None, None, Some(o)) => {
                    let harmonic = o.harmonic.unwrap_or(1.0);
                    let centre = o.centre.unwrap_or([0.0, 0.0]);
                    if !(o.radius.is_finite() && o.radius > 0.0 && harmonic.is_finite() && harmonic >= 0.0) {
                        return Err(bad(format!(
                            "boundaries: group {name}: open needs radius > 0 (m) and harmonic ≥ 0, got {} and {harmonic}",
                            o.radius
                        )));
                    }
                    if formulation == Formulation::Axisymmetric && centre[0] != 0.0 {
                        return Err(bad(format!(
                            "boundaries: group {name}: an axisymmetric open boundary is a sphere about a point of the axis: centre = [0, z]"
                        )));
                    }
                    BoundaryKind::Open { radius: o.radius, harmonic, centre }
                }
                _ => {
                    return Err(bad(format!("boundaries: group {name}: give exactly one of a, uniform_field_t and open")));
                }
            };
            if let BoundaryKind::Open { radius, centre, .. } = kind {
                // the asymptotic condition holds on a circle: every node of the group on it
                let worst = line_nodes(&mesh, tag)
                    .map(|n| ((mesh.nodes[n][0] - centre[0]).hypot(mesh.nodes[n][1] - centre[1]) - radius).abs())
                    .fold(0.0f64, f64::max);
                if worst > 1e-6 * radius {
                    return Err(bad(format!(
                        "boundaries: group {name}: open = {{ radius = {radius} }}: a node of the group is {worst:e} m off the circle of that radius about ({}, {}) m",
                        centre[0], centre[1]
                    )));
                }
            }
            boundaries.push(Boundary { tag, name, kind });
        }
        let mut forces = Vec::new();
        for fo in &f.forces {
            let (tag, _) = group_of(&fo.group, 2, "forces")?;
            forces.push(ForceSpec { name: fo.name.clone(), tag });
        }
        if let Some(name) = first_repeat(f.forces.iter().map(|fo| fo.name.as_str())) {
            return Err(bad(format!("forces: the name {name:?} is given twice; each force is printed under its name")));
        }
        if let Some(name) = first_repeat(f.probes.iter().map(|p| p.name.as_str())) {
            return Err(bad(format!(
                "probes: the name {name:?} is given twice; each probe is printed and looked up by its name"
            )));
        }
        let mut probes = Vec::new();
        for p in &f.probes {
            let finite = |key: &str, x: &[f64; 2]| -> Result<()> {
                match x.iter().all(|v| v.is_finite()) {
                    true => Ok(()),
                    false => {
                        Err(bad(format!("probes: {}: {key} = [{}, {}]: expected finite coordinates in m", p.name, x[0], x[1])))
                    }
                }
            };
            probes.push(match (&p.point, &p.line) {
                (Some(at), None) => {
                    finite("point", at)?;
                    Probe::Point { name: p.name.clone(), at: *at }
                }
                (None, Some(l)) => {
                    finite("line.from", &l.from)?;
                    finite("line.to", &l.to)?;
                    // 10^5 points at most: the limit and its reason are limits::LINE_POINTS
                    let n = limits::LINE_POINTS.check(l.n).map_err(|m| bad(format!("probes: {}: line.n: {m}", p.name)))?;
                    Probe::Line { name: p.name.clone(), from: l.from, to: l.to, n: n as usize }
                }
                _ => return Err(bad(format!("probes: {}: give exactly one of point and line", p.name))),
            });
        }
        Ok(Scene {
            path: path.to_path_buf(),
            mesh_path,
            mesh,
            formulation,
            order,
            materials,
            region_material,
            region_current_density,
            coils,
            boundaries,
            probes,
            forces,
            material_files,
        })
    }

    /// The largest |coil current| (A), 0 without coils.
    pub fn max_current(&self) -> f64 {
        self.coils.iter().fold(0.0, |m, c| m.max(c.current.abs()))
    }

    /// The discretised problem at the scene's currents (scale them in the solve).
    pub fn problem(&self) -> Result<FieldProblem> {
        let space = Space::new(&self.mesh, self.order).map_err(|e| Error::input(&self.mesh_path, e))?;
        let ne = space.n_elements();
        let mut element_material = Vec::with_capacity(ne);
        let mut element_j = Vec::with_capacity(ne);
        for e in 0..ne {
            let tag = space.physical[e];
            match (self.region_material.get(&tag), self.region_current_density.get(&tag)) {
                (Some(&m), Some(&j)) => {
                    element_material.push(m);
                    element_j.push(j);
                }
                _ => {
                    let scene = self.path.display();
                    let message = match tag {
                        0 => {
                            format!("triangle {e} is in no physical group (tag 0), so no [[regions]] entry of {scene} covers it")
                        }
                        _ => format!("triangle {e} is in physical group {tag}, which no [[regions]] entry of {scene} covers"),
                    };
                    return Err(Error::input(&self.mesh_path, message));
                }
            }
        }
        let mut fixed = Vec::new();
        let mut open = Vec::new();
        for b in &self.boundaries {
            match b.kind {
                BoundaryKind::Open { radius, harmonic, .. } => {
                    open.push(OpenBoundary { edges: space.group_edges(&self.mesh, b.tag), radius, harmonic })
                }
                _ => fixed.extend(
                    space
                        .group_dofs(&self.mesh, b.tag)
                        .into_iter()
                        .filter_map(|d| b.kind.value_at(self.formulation, space.coords[d as usize]).map(|v| (d, v))),
                ),
            }
        }
        let materials = self.materials.iter().map(|m| m.material.clone()).collect();
        let hc: Vec<[f64; 2]> = element_material.iter().map(|&m| self.materials[m].coercivity).collect();
        let p = FieldProblem::with_open(space, self.formulation, materials, element_material, element_j, fixed, &open).map_err(
            |e| match e {
                FieldError::Input(m) => Error::input(&self.path, m),
                other => Error::solver(self.path.display().to_string(), other),
            },
        )?;
        // (with_magnets keeps no table when every H_c is zero)
        Ok(p.with_magnets(hc))
    }

    /// The `[[forces]]` of the scene on the solution `a` at current scale `scale`: (name,
    /// force); a region whose layer carries current is an error naming the scene.
    pub fn forces(&self, p: &FieldProblem, a: &[f64], scale: f64) -> Result<Vec<(String, RegionForce)>> {
        self.forces
            .iter()
            .map(|f| {
                p.force_on(a, scale, |e| p.space.physical[e] == f.tag)
                    .map(|r| (f.name.clone(), r))
                    .map_err(|m| Error::input(&self.path, format!("forces: {}: {m}", f.name)))
            })
            .collect()
    }

    /// Flux linkage of all coil sides together (Wb) for the solution `a` at current scale
    /// `scale`: λ = Σ ± (N/S) ∫ A dV, the sign of each side's current; per ampere of the
    /// largest current this is the inductance.
    pub fn flux_linkage(&self, p: &FieldProblem, a: &[f64]) -> f64 {
        let imax = self.max_current();
        if imax == 0.0 {
            return 0.0;
        }
        let w: BTreeMap<i32, f64> = self.coils.iter().map(|c| (c.tag, c.turns / c.area * c.current / imax)).collect();
        p.weighted_integral_of_a(a, |e| w.get(&p.space.physical[e]).copied().unwrap_or(0.0))
    }
}

/// The checks of a scene file's head (length unit, formulation and depth), made before its
/// mesh is read.
fn header(f: &SceneFile, path: &Path) -> Result<Formulation> {
    let bad = |msg: String| Error::input(path, msg);
    limits::LENGTH_UNIT.check(f.length_unit).map_err(|m| bad(format!("length_unit: {m}")))?;
    Ok(match f.formulation {
        FormulationName::Planar => {
            let depth = f.depth.ok_or_else(|| bad("formulation = \"planar\" needs depth (m)".into()))?;
            limits::LENGTH.check(depth).map_err(|m| bad(format!("depth: {m}")))?;
            Formulation::Planar { depth }
        }
        FormulationName::Axisymmetric => {
            if f.depth.is_some() {
                return Err(bad("depth applies to formulation = \"planar\" only".into()));
            }
            Formulation::Axisymmetric
        }
    })
}

/// The first name that comes twice.
fn first_repeat<'a>(names: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let mut seen = std::collections::BTreeSet::new();
    names.into_iter().find(|n| !seen.insert(*n))
}

/// What a signed quantity's range expects: its magnitude at most the range's end.
fn signed(r: &limits::Range) -> String {
    format!("expected a number of {} within ±{} ({})", r.unit, limits::num(r.max), r.why)
}

/// The nodes of the line elements of physical group `tag`.
fn line_nodes(mesh: &Mesh, tag: i32) -> impl Iterator<Item = usize> + '_ {
    [crate::mesh::ElementKind::Line2, crate::mesh::ElementKind::Line3]
        .into_iter()
        .filter_map(|k| mesh.block(k))
        .flat_map(move |b| (0..b.len()).filter(move |&e| b.physical[e] == tag).flat_map(move |e| b.element(e).to_vec()))
        .map(|n| n as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(formulation: &str, order: &str) -> Result<SceneFile> {
        let text = format!(
            "mesh = \"m.msh\"\nformulation = \"{formulation}\"\ndepth = 0.02\norder = {order}\n[materials.air]\nmu_r = 1.0\n\
             [[regions]]\ngroup = \"air\"\nmaterial = \"air\"\n"
        );
        crate::toml_file::parse_toml(&text, Path::new("s.toml"))
    }

    #[test]
    fn formulation_and_order_are_read_into_their_types() {
        let f = parse("axisymmetric", "2").unwrap();
        assert_eq!((f.formulation, f.order), (FormulationName::Axisymmetric, OrderFile(Order::P2)));
        assert_eq!(parse("planar", "1").unwrap().formulation, FormulationName::Planar);
    }

    #[test]
    fn an_unknown_formulation_or_order_names_the_file_the_line_and_the_valid_values() {
        let e = parse("planer", "1").unwrap_err().to_string();
        assert!(e.starts_with("s.toml: line 2, column 15:"), "{e}");
        assert!(e.contains("planer") && e.contains("`planar`") && e.contains("`axisymmetric`"), "{e}");
        let e = parse("planar", "3").unwrap_err().to_string();
        assert!(e.starts_with("s.toml: line 4, column 9:") && e.contains("order = 3: expected 1 or 2"), "{e}");
    }
}
