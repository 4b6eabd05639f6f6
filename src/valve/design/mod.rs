//! Valves as parameters (`mrbench valve --design FILE.toml`): two families of valve, each a
//! TOML file of dimensions (millimetres, the unit in every key's name), coil, materials, mesh
//! sizes and fluid, whose defaults are the committed geometries; the mesh is made on the fly,
//! by gmsh from a `.geo` template filled with the parameters or by the built-in mesher
//! ([`crate::mesh::builtin`]), and the field scene is built in memory for the pipeline.
//!
//! * [`planar`]: the flow-mode valve of the paper, the planar cross-section of
//!   gmsh/valve.geo (channel, pole tips, C-core, coil, aluminium plates, air box);
//! * [`annular`]: the annular piston valve of a damper, the axisymmetric section of
//!   gmsh/annular_valve.geo (piston with its coil groove, gap, housing, open boundary).
//!
//! The element size near the gap is the gap over `mesh.gap_divisions` (valve.geo's 0.1 mm for
//! its 3 mm gap, annular_valve.geo's 0.25 mm for its 1 mm gap), growing away from it. A
//! design's mesh error is measured by meshing it again at half the sizes ([`study`]).
//!
//! ```toml
//! family = "planar"           # or "annular" (keys in src/valve/design/annular.rs)
//! [channel]
//! gap_mm = 3.0                # pole to pole, along the field
//! width_mm = 1.0              # across the field, = the pole tips' width
//! length_mm = 20.0            # active length along the flow, the planar depth
//! [materials.iron]            # as a field scene's: mu_r, or bh_curve (+ fill_factor)
//! bh_curve = "m19.csv"        # relative to this file
//! [fluid]
//! law = "mrf-132dg"           # as --fluid
//! viscosity_pa_s = 0.112
//! ```

/// A table of a design file whose every key has a default (the committed geometry's value):
/// `Name { key: type = default, … }`, a field's attributes before it.
macro_rules! section {
    ($name:ident { $($(#[$m:meta])* $field:ident: $ty:ty = $default:expr),* $(,)? }) => {
        #[derive(serde::Deserialize, Debug, Clone)]
        #[serde(default, deny_unknown_fields)]
        pub(crate) struct $name {
            $($(#[$m])* pub(crate) $field: $ty),*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $($field: $default),* }
            }
        }
    };
}
pub(crate) use section;

pub mod annular;
pub mod planar;
pub mod study;

use crate::error::{Error, Result};
use crate::field::scene::Scene;
use crate::limits;
use crate::mesh::Mesh;
use crate::mesh::builtin::{BuiltinInfo, BuiltinParams, Layout};
use crate::mesh::gmsh::GmshInfo;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Which program makes a design's mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mesher {
    /// gmsh on the family's `.geo` template filled with the design (gmsh/templates/).
    Gmsh,
    /// The built-in mesher ([`crate::mesh::builtin`]), no external program.
    Builtin,
}

impl Mesher {
    pub fn name(self) -> &'static str {
        match self {
            Mesher::Gmsh => "gmsh",
            Mesher::Builtin => "builtin",
        }
    }
}

/// A valve of one of the families.
#[derive(Clone, Debug, PartialEq)]
pub enum Family {
    Planar(planar::Planar),
    Annular(annular::Annular),
}

/// A material as a design gives it: a relative permeability, or a B–H table (with the
/// lamination's fill factor), as a field scene's `[materials]` entries.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MaterialSpec {
    MuR(f64),
    BhCurve { path: PathBuf, fill_factor: Option<f64> },
}

/// `[materials.NAME]` of a design file.
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct MaterialFile {
    mu_r: Option<f64>,
    bh_curve: Option<PathBuf>,
    fill_factor: Option<f64>,
}

impl MaterialFile {
    /// The material, paths relative to `dir`, or `default` when the file gives none.
    pub(crate) fn spec(&self, dir: &Path, key: &str, default: MaterialSpec) -> std::result::Result<MaterialSpec, String> {
        match (self.mu_r, &self.bh_curve, self.fill_factor) {
            (None, None, None) => Ok(default),
            (Some(mu), None, None) => {
                limits::MU_R.check(mu).map_err(|m| format!("{key}.mu_r: {m}"))?;
                Ok(MaterialSpec::MuR(mu))
            }
            (None, Some(p), f) => {
                if let Some(f) = f.filter(|f| !(*f > 0.0 && *f <= 1.0)) {
                    return Err(format!(
                        "{key}.fill_factor: expected a fraction of iron in the lamination stack, 0 < f ≤ 1, found {}",
                        limits::num(f)
                    ));
                }
                Ok(MaterialSpec::BhCurve { path: crate::io::normalise(&dir.join(p)), fill_factor: f })
            }
            (Some(_), None, Some(_)) => Err(format!("{key}: fill_factor needs bh_curve (a linear material has none)")),
            (Some(_), Some(_), _) => Err(format!("{key}: give one of mu_r and bh_curve")),
            (None, None, Some(_)) => Err(format!("{key}: fill_factor needs bh_curve")),
        }
    }
}

impl MaterialSpec {
    /// The entry's lines of a field scene file.
    fn scene_lines(&self) -> String {
        match self {
            MaterialSpec::MuR(mu) => format!("mu_r = {mu:?}\n"),
            MaterialSpec::BhCurve { path, fill_factor } => {
                // absolute: the scene file may be written anywhere (--write-mesh)
                let path = crate::io::normalise(&std::path::absolute(path).unwrap_or_else(|_| path.clone()));
                let mut s = format!("bh_curve = {}\n", toml_string(&path.display().to_string()));
                if let Some(f) = fill_factor {
                    s += &format!("fill_factor = {f:?}\n");
                }
                s
            }
        }
    }
}

/// A TOML basic string of `s`, quoted and escaped.
fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// `[fluid]` of a design file: the law τ0(B) by the name `--fluid` takes, and the plastic
/// viscosity.
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FluidFile {
    law: Option<String>,
    viscosity_pa_s: Option<f64>,
}

/// The first pass over a design file: its family, which says how to read the rest.
#[derive(Deserialize)]
struct Head {
    family: Option<FamilyName>,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum FamilyName {
    Planar,
    Annular,
}

/// A valve design: the file it came from, its family's parameters (SI), and its fluid.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The design file (errors name it), or `(planar defaults: valve.geo)` for the defaults.
    pub path: PathBuf,
    pub family: Family,
    /// The fluid law's name (`--fluid` takes the same), if the design gives one.
    pub fluid_law: Option<String>,
    /// Plastic viscosity, Pa·s, if the design gives one.
    pub viscosity: Option<f64>,
}

/// A design's mesh and how it was made.
#[derive(Clone, Debug)]
pub struct DesignMesh {
    pub mesh: Mesh,
    pub record: MeshRecord,
}

/// How a mesh was made, for the run's outputs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshRecord {
    pub mesher: Mesher,
    /// Every mesh size over the design's (0.5: the h/2 mesh of a refinement study).
    pub size_scale: f64,
    pub nodes: usize,
    pub triangles: usize,
    /// Wall time of the meshing, s.
    pub seconds: f64,
    pub builtin: Option<BuiltinInfo>,
    pub gmsh: Option<GmshInfo>,
}

/// What a design run records of its design: the parameters, how its mesh was made and the
/// mesh's error (`design.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignRecord {
    pub design: String,
    pub family: &'static str,
    /// The filled template's parameters: (name, value in m, what it is).
    pub parameters: Vec<(&'static str, f64, &'static str)>,
    pub check: study::MeshCheck,
}

impl Design {
    /// The run's record of the design on `scene` (its mesh `mesh`): the mesh error of |B| at
    /// the probe point at `current` (A), by meshing again at half the sizes.
    pub fn record(&self, scene: &Scene, mesh: &MeshRecord, current: f64) -> Result<DesignRecord> {
        let parameters = match &self.family {
            Family::Planar(p) => p.geo_parameters(),
            Family::Annular(a) => a.geo_parameters(),
        };
        Ok(DesignRecord {
            design: self.path.display().to_string(),
            family: self.family_name(),
            parameters,
            check: study::refinement_check(self, scene, mesh, current)?,
        })
    }

    /// The paper's planar valve, gmsh/valve.geo's parameters, with the materials of
    /// reference/scenes/valve.toml under `root`.
    pub fn planar_default(root: &Path) -> Design {
        Design::of(PathBuf::from("(planar defaults: valve.geo)"), Family::Planar(planar::Planar::default_in(root)))
    }

    /// The damper's annular valve, gmsh/annular_valve.geo's parameters and the materials of
    /// reference/scenes/annular_valve.toml under `root`.
    pub fn annular_default(root: &Path) -> Design {
        Design::of(PathBuf::from("(annular defaults: annular_valve.geo)"), Family::Annular(annular::Annular::default_in(root)))
    }

    fn of(path: PathBuf, family: Family) -> Design {
        Design { path, family, fluid_law: None, viscosity: None }
    }

    /// Reads a design file: `family` first, then that family's keys (any left out take the
    /// family's defaults, material tables found under `root`). Every error names the file
    /// and the key.
    pub fn read(path: &Path, root: &Path) -> Result<Design> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let head: Head = crate::toml_file::parse_toml(&text, path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let bad = |m: String| Error::input(path, m);
        let (family, fluid) = match head.family {
            Some(FamilyName::Planar) => {
                let f: planar::PlanarFile = crate::toml_file::parse_toml(&text, path)?;
                let fluid = f.fluid.clone();
                (Family::Planar(planar::Planar::from_file(f, dir, root).map_err(bad)?), fluid)
            }
            Some(FamilyName::Annular) => {
                let f: annular::AnnularFile = crate::toml_file::parse_toml(&text, path)?;
                let fluid = f.fluid.clone();
                (Family::Annular(annular::Annular::from_file(f, dir, root).map_err(bad)?), fluid)
            }
            None => return Err(bad("family: missing; expected family = \"planar\" or family = \"annular\"".into())),
        };
        if let Some(mu) = fluid.viscosity_pa_s {
            limits::VISCOSITY.check(mu).map_err(|m| bad(format!("fluid.viscosity_pa_s: {m}")))?;
        }
        let d = Design { path: path.to_path_buf(), family, fluid_law: fluid.law, viscosity: fluid.viscosity_pa_s };
        d.check()?;
        Ok(d)
    }

    /// A planar design from the keys of a design file as a TOML table (a sweep's base design
    /// with swept keys replaced, [`crate::valve::sweep`]), read as [`Design::read`] reads the
    /// file and checked; `path` is the file it came from, `dir` the folder its material
    /// tables are relative to. A message names the key (a table has no lines to name).
    pub fn planar_from_table(table: toml::Table, path: &Path, dir: &Path, root: &Path) -> std::result::Result<Design, String> {
        if table.get("family").and_then(|f| f.as_str()) != Some("planar") {
            return Err("family: expected family = \"planar\" (the design map runs the planar valve's ladder)".into());
        }
        let f: planar::PlanarFile =
            toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| crate::toml_file::in_words(e.message().trim()))?;
        if let Some(mu) = f.fluid.viscosity_pa_s {
            limits::VISCOSITY.check(mu).map_err(|m| format!("fluid.viscosity_pa_s: {m}"))?;
        }
        let fluid = f.fluid.clone();
        let planar = planar::Planar::from_file(f, dir, root)?;
        planar.check()?;
        Ok(Design {
            path: path.to_path_buf(),
            family: Family::Planar(planar),
            fluid_law: fluid.law,
            viscosity: fluid.viscosity_pa_s,
        })
    }

    /// The design's dimensions checked against one another (each error names the key).
    pub fn check(&self) -> Result<()> {
        let r = match &self.family {
            Family::Planar(p) => p.check(),
            Family::Annular(a) => a.check(),
        };
        r.map_err(|m| Error::input(&self.path, m))
    }

    /// The family's name.
    pub fn family_name(&self) -> &'static str {
        match self.family {
            Family::Planar(_) => "planar",
            Family::Annular(_) => "annular",
        }
    }

    /// The 2D group of the fluid the valve pipeline reads (the channel, the annular gap).
    pub fn channel_group(&self) -> &'static str {
        match self.family {
            Family::Planar(_) => "mr",
            Family::Annular(_) => "mr_gap",
        }
    }

    /// The point whose |B| the refinement study compares: the channel centre, or the middle
    /// of the annular gap at the upper flange.
    pub fn probe_point(&self) -> [f64; 2] {
        match &self.family {
            Family::Planar(_) => [0.0, 0.0],
            Family::Annular(a) => a.flange_point(),
        }
    }

    /// Each region's area from the dimensions, m² (the annular air's left out: a circle).
    pub fn exact_areas(&self) -> Vec<(&'static str, f64)> {
        match &self.family {
            Family::Planar(p) => p.exact_areas(),
            Family::Annular(a) => a.exact_areas(),
        }
    }

    /// The filled `.geo` file: a header naming the design, the parameters (m), the family's
    /// template body.
    pub fn geo(&self) -> String {
        let (params, body) = match &self.family {
            Family::Planar(p) => (p.geo_parameters(), include_str!("../../../gmsh/templates/planar_valve.geo")),
            Family::Annular(a) => (a.geo_parameters(), include_str!("../../../gmsh/templates/annular_valve.geo")),
        };
        let mut s = format!(
            "// The {} valve of the design {}, written by mrbench valve --design.\n\
             // Mesh it as mrbench does: gmsh -2 -format msh22 FILE.geo -o FILE.msh\n// Units: metres.\n",
            self.family_name(),
            self.path.display()
        );
        for (name, value, what) in params {
            s += &format!("{name} = {value:?};  // {what}\n");
        }
        s + "\n" + body
    }

    /// The layout the built-in mesher meshes.
    pub fn layout(&self, size_scale: f64) -> Layout {
        match &self.family {
            Family::Planar(p) => p.layout(),
            Family::Annular(a) => a.layout(size_scale),
        }
    }

    /// The element size at `p` (m) at the design's sizes times `size_scale`.
    pub fn size(&self, p: [f64; 2], size_scale: f64) -> f64 {
        size_scale
            * match &self.family {
                Family::Planar(d) => d.size(p),
                Family::Annular(d) => d.size(p),
            }
    }

    /// The design's mesh by `mesher`, every size times `size_scale`.
    pub fn mesh(&self, mesher: Mesher, size_scale: f64) -> Result<DesignMesh> {
        // either mesher is given only sizes of a bounded mesh (the built-in mesher's point
        // count, a few milliseconds), so that neither runs for hours
        let size = |p| self.size(p, size_scale);
        crate::mesh::builtin::point_count(&self.layout(size_scale), &size, &BuiltinParams::default())
            .map_err(|m| Error::input(&self.path, format!("the mesh sizes: {m}")))?;
        let (mesh, builtin, gmsh, seconds) = match mesher {
            Mesher::Builtin => {
                let (m, info) = crate::mesh::builtin::mesh(
                    &self.layout(size_scale),
                    &|p| self.size(p, size_scale),
                    &BuiltinParams::default(),
                )
                .map_err(|m| Error::input(&self.path, format!("the built-in mesher: {m}")))?;
                let s = info.seconds;
                (m, Some(info), None, s)
            }
            Mesher::Gmsh => {
                let (m, info) = crate::mesh::gmsh::mesh_geo(&self.geo(), size_scale, "design")?;
                let s = info.seconds;
                (m, None, Some(info), s)
            }
        };
        let triangles = mesh.triangles().map(|t| t.len()).unwrap_or(0);
        let record = MeshRecord { mesher, size_scale, nodes: mesh.nodes.len(), triangles, seconds, builtin, gmsh };
        Ok(DesignMesh { mesh, record })
    }

    /// The field scene file of the design on the mesh file `mesh_file` (what `--write-mesh`
    /// writes beside the mesh).
    pub fn scene_text(&self, mesh_file: &str) -> String {
        let head = format!(
            "# The field scene of the {} valve design {}, written by mrbench valve --design.\n# Units: SI (m, A, T).\nmesh = {}\n",
            self.family_name(),
            self.path.display(),
            toml_string(mesh_file)
        );
        let body = match &self.family {
            Family::Planar(p) => p.scene_body(),
            Family::Annular(a) => a.scene_body(),
        };
        head + &body
    }

    /// The field scene on `mesh`, in memory; `mesh_file` is the name its text gives the mesh.
    pub fn scene(&self, mesh: Mesh, mesh_file: &str) -> Result<Scene> {
        let label = self.path.with_file_name(mesh_file);
        Scene::from_text(&self.scene_text(mesh_file), &self.path, mesh, label)
    }
}

/// A TOML `[[regions]]` entry.
fn region(group: &str, material: &str) -> String {
    format!("[[regions]]\ngroup = \"{group}\"\nmaterial = \"{material}\"\n")
}

/// A TOML `[[regions]]` entry of a coil side.
fn coil(group: &str, turns: u64, current: f64) -> String {
    format!("[[regions]]\ngroup = \"{group}\"\nmaterial = \"air\"\nturns = {turns}\ncurrent_A = {current:?}\n")
}

/// The coil's turns and current (A) and the mesh's gap divisions and growth, checked: each
/// family's `coil.turns`, `coil.current_A`, `mesh.gap_divisions`, `mesh.growth`.
fn coil_and_mesh(turns: i64, current: f64, divisions: i64, growth: f64) -> std::result::Result<(u64, f64, u64, f64), String> {
    let turns = limits::TURNS.check(turns).map_err(|m| format!("coil.turns: {m}"))?;
    if !(current > 0.0 && current <= limits::CURRENT.max) {
        return Err(format!(
            "coil.current_A: expected a current above 0 and at most {} A ({}), found {}",
            limits::num(limits::CURRENT.max),
            limits::CURRENT.why,
            limits::num(current)
        ));
    }
    let divisions = planar::GAP_DIVISIONS.check(divisions).map_err(|m| format!("mesh.gap_divisions: {m}"))?;
    let growth = planar::GROWTH.check(growth).map_err(|m| format!("mesh.growth: {m}"))?;
    Ok((turns, current, divisions, growth))
}

/// A length (m) as a message gives it: in mm, to a nanometre (30 mm, not 30.000000000000004).
fn mm(v: f64) -> String {
    format!("{} mm", (v * 1e9).round() / 1e6)
}

/// A length key's value (mm) in metres, or what the key expects: a number within
/// [`limits::LENGTH`], said in millimetres.
fn length(key: &str, mm: f64) -> std::result::Result<f64, String> {
    let m = mm * crate::units::MM;
    match limits::LENGTH.check(m) {
        Ok(m) => Ok(m),
        Err(_) => Err(format!(
            "{key}: expected a number of mm from {} to {} ({}), found {}",
            limits::num(limits::LENGTH.min / crate::units::MM),
            limits::num(limits::LENGTH.max / crate::units::MM),
            limits::LENGTH.why,
            limits::num(mm)
        )),
    }
}

/// A coordinate key's value (mm) in metres: any finite number within ±[`limits::LENGTH`]'s
/// largest.
fn coordinate(key: &str, mm: f64) -> std::result::Result<f64, String> {
    let m = mm * crate::units::MM;
    if m.is_finite() && m.abs() <= limits::LENGTH.max {
        Ok(m)
    } else {
        Err(format!(
            "{key}: expected a coordinate in mm within ±{}, found {}",
            limits::num(limits::LENGTH.max / crate::units::MM),
            limits::num(mm)
        ))
    }
}
