//! The annular family: a damper piston's annular valve as gmsh/annular_valve.geo draws it,
//! axisymmetric (x = r ≥ 0, y = z): a steel piston with a coil in a groove of its outer face
//! between two pole flanges, the radial MR gap to the steel housing, MR fluid in the chambers
//! above and below the piston, air out to an open boundary on a sphere about the origin.
//! Every key is optional; its default is annular_valve.geo's.
//!
//! ```toml
//! family = "annular"
//! [piston]
//! radius_mm = 20.0            # the piston's outer face
//! pole_length_mm = 8.0        # axial length of each flange beside the coil
//! gap_mm = 1.0                # radial, piston to bore (the bore's radius is radius + gap)
//! [coil]
//! turns = 200
//! current_A = 1.0
//! depth_mm = 6.0              # radial depth of the groove, in from the piston's face
//! height_mm = 10.0            # axial length of the groove
//! [housing]
//! wall_mm = 5.0               # radial
//! length_mm = 60.0            # axial, centred on the piston
//! [air]
//! radius_mm = 60.0            # the open boundary's sphere
//! [mesh]
//! gap_divisions = 4           # element size in the gap: gap / 4
//! steel_size_mm = 1.0         # in the piston, coil, housing and chambers
//! air_size_mm = 6.0           # at the open boundary
//! growth = 0.25               # built-in mesher: size growth per unit distance
//! [materials.steel]           # default: reference/materials/steel_generic_getdp.csv
//! [materials.fluid]           # default: mu_r = 5.0
//! [fluid]                     # law (as --fluid) and viscosity_pa_s
//! ```

use super::planar::rect_distance;
use super::{FluidFile, MaterialFile, MaterialSpec};
use crate::mesh::PhysicalGroup;
use crate::mesh::builtin::{Layout, Rect};
use crate::units::MM;
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct AnnularFile {
    #[allow(dead_code)]
    family: String,
    #[serde(default)]
    piston: PistonFile,
    #[serde(default)]
    coil: CoilFile,
    #[serde(default)]
    housing: HousingFile,
    #[serde(default)]
    air: AirFile,
    #[serde(default)]
    mesh: MeshFile,
    #[serde(default)]
    materials: MaterialsFile,
    #[serde(default)]
    pub(crate) fluid: FluidFile,
}

super::section! {
    PistonFile {
        radius_mm: f64 = 20.0,
        pole_length_mm: f64 = 8.0,
        gap_mm: f64 = 1.0,
    }
}

super::section! {
    CoilFile {
        turns: i64 = 200,
        #[serde(rename = "current_A")] current_a: f64 = 1.0,
        depth_mm: f64 = 6.0,
        height_mm: f64 = 10.0,
    }
}

super::section! {
    HousingFile {
        wall_mm: f64 = 5.0,
        length_mm: f64 = 60.0,
    }
}

super::section! {
    AirFile {
        radius_mm: f64 = 60.0,
    }
}

super::section! {
    MeshFile {
        gap_divisions: i64 = 4,
        steel_size_mm: f64 = 1.0,
        air_size_mm: f64 = 6.0,
        growth: f64 = 0.25,
    }
}

#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
struct MaterialsFile {
    #[serde(default)]
    steel: MaterialFile,
    #[serde(default)]
    fluid: MaterialFile,
}

/// An annular valve, SI (m, A); the names are gmsh/annular_valve.geo's.
#[derive(Clone, Debug, PartialEq)]
pub struct Annular {
    /// Piston radius, the groove's inner radius, the groove's and the piston's half lengths.
    pub rp: f64,
    pub rg: f64,
    pub zg: f64,
    pub zp: f64,
    /// Bore (housing inner) radius, housing outer radius and half length, air sphere radius.
    pub rh: f64,
    pub rw: f64,
    pub zh: f64,
    pub rb: f64,
    pub turns: u64,
    pub current: f64,
    /// Mesh sizes: in the gap (gap / divisions), the steel, the air at the sphere; growth.
    pub gap_divisions: u64,
    pub lg: f64,
    pub lc: f64,
    pub lb: f64,
    pub growth: f64,
    pub steel: MaterialSpec,
    pub fluid: MaterialSpec,
}

impl Annular {
    /// gmsh/annular_valve.geo's valve with the materials of reference/scenes/annular_valve.toml.
    pub fn default_in(root: &Path) -> Annular {
        Annular::from_file(AnnularFile::default(), root, root).expect("annular_valve.geo's parameters are a valid design")
    }

    pub(crate) fn from_file(f: AnnularFile, dir: &Path, root: &Path) -> Result<Annular, String> {
        let (turns, current, divisions, growth) =
            super::coil_and_mesh(f.coil.turns, f.coil.current_a, f.mesh.gap_divisions, f.mesh.growth)?;
        // each length is checked in mm and the derived ones summed in mm before the one
        // conversion, so the defaults give annular_valve.geo's numbers to the last bit
        let mm = |key: &str, v: f64| super::length(key, v).map(|_| v);
        let (p, c, h) = (&f.piston, &f.coil, &f.housing);
        let (rp, pole, gap) = (
            mm("piston.radius_mm", p.radius_mm)?,
            mm("piston.pole_length_mm", p.pole_length_mm)?,
            mm("piston.gap_mm", p.gap_mm)?,
        );
        let (depth, height) = (mm("coil.depth_mm", c.depth_mm)?, mm("coil.height_mm", c.height_mm)?);
        let (wall, hl) = (mm("housing.wall_mm", h.wall_mm)?, mm("housing.length_mm", h.length_mm)?);
        let rb = mm("air.radius_mm", f.air.radius_mm)?;
        let (lc, lb) = (mm("mesh.steel_size_mm", f.mesh.steel_size_mm)?, mm("mesh.air_size_mm", f.mesh.air_size_mm)?);
        let tables = root.join("reference/materials");
        Ok(Annular {
            rp: rp * MM,
            rg: (rp - depth) * MM,
            zg: height / 2.0 * MM,
            zp: (height / 2.0 + pole) * MM,
            rh: (rp + gap) * MM,
            rw: (rp + gap + wall) * MM,
            zh: hl / 2.0 * MM,
            rb: rb * MM,
            turns,
            current,
            gap_divisions: divisions,
            lg: gap / divisions as f64 * MM,
            lc: lc * MM,
            lb: lb * MM,
            growth,
            steel: f.materials.steel.spec(
                dir,
                "materials.steel",
                MaterialSpec::BhCurve { path: tables.join("steel_generic_getdp.csv"), fill_factor: None },
            )?,
            fluid: f.materials.fluid.spec(dir, "materials.fluid", MaterialSpec::MuR(5.0))?,
        })
    }

    /// The radial gap, m.
    pub fn gap(&self) -> f64 {
        self.rh - self.rp
    }

    /// The middle of the gap at the upper flange: the point the refinement study reads.
    pub fn flange_point(&self) -> [f64; 2] {
        [0.5 * (self.rp + self.rh), 0.5 * (self.zg + self.zp)]
    }

    /// A new radial gap (m): the bore moves, the housing wall keeps its thickness, the gap's
    /// element size follows the gap.
    pub fn set_gap(&mut self, gap: f64) {
        let wall = self.rw - self.rh;
        self.rh = self.rp + gap;
        self.rw = self.rh + wall;
        self.lg = gap / self.gap_divisions as f64;
    }

    /// The dimensions against one another (each message names the key).
    pub fn check(&self) -> Result<(), String> {
        let mm = super::mm;
        if !(self.rg > 0.0) {
            return Err(format!(
                "coil.depth_mm: a groove {} deep cuts through the axis of a piston of radius {} (piston.radius_mm): expected a depth below the radius",
                mm(self.rp - self.rg),
                mm(self.rp)
            ));
        }
        if !(self.zh > self.zp) {
            return Err(format!(
                "housing.length_mm: a housing {} long does not hold the {} piston (coil.height_mm + 2 × piston.pole_length_mm)",
                mm(2.0 * self.zh),
                mm(2.0 * self.zp)
            ));
        }
        let corner = self.rw.hypot(self.zh);
        if !(self.rb > corner) {
            return Err(format!(
                "air.radius_mm: the open boundary at {} must lie outside the housing, whose corner is {} from the origin",
                mm(self.rb),
                mm(corner)
            ));
        }
        Ok(())
    }

    /// Each region's area in the (r, z) plane from the dimensions (m²), but the air's, whose
    /// outer edge is a circle that each mesh approximates by its chords.
    pub fn exact_areas(&self) -> Vec<(&'static str, f64)> {
        let coil = (self.rp - self.rg) * 2.0 * self.zg;
        vec![
            ("piston", self.rp * 2.0 * self.zp - coil),
            ("coil", coil),
            ("mr_gap", self.gap() * 2.0 * self.zp),
            ("mr_chambers", self.rh * 2.0 * (self.zh - self.zp)),
            ("housing", (self.rw - self.rh) * 2.0 * self.zh),
        ]
    }

    /// gmsh/annular_valve.geo's parameters: (name, value in m, what it is).
    pub fn geo_parameters(&self) -> Vec<(&'static str, f64, &'static str)> {
        vec![
            ("rp", self.rp, "piston radius"),
            ("rg", self.rg, "coil groove inner radius"),
            ("zg", self.zg, "coil groove half length (z)"),
            ("zp", self.zp, "piston half length (z)"),
            ("rh", self.rh, "housing inner radius (the bore)"),
            ("rw", self.rw, "housing outer radius"),
            ("zh", self.zh, "housing half length (z)"),
            ("Rb", self.rb, "outer sphere radius (open boundary)"),
            ("lg", self.lg, "mesh size in the gap (gap / mesh.gap_divisions)"),
            ("lc", self.lc, "mesh size in the piston, coil, housing"),
            ("lb", self.lb, "mesh size at the outer sphere"),
        ]
    }

    /// The element size at `p`: the gap's in the gap, the steel's over the housing's extent,
    /// the air's beyond, each growing by `growth` per unit distance from its zone.
    pub fn size(&self, p: [f64; 2]) -> f64 {
        let gap = Rect { tag: 0, lo: [self.rp, -self.zp], hi: [self.rh, self.zp] };
        let body = Rect { tag: 0, lo: [0.0, -self.zh], hi: [self.rw, self.zh] };
        (self.lg + self.growth * rect_distance(&gap, p)).min(self.lc + self.growth * rect_distance(&body, p)).min(self.lb)
    }

    /// The regions as painted rectangles inside the half disc of the open boundary, its arc
    /// cut into chords of about the air's size times `size_scale`.
    pub fn layout(&self, size_scale: f64) -> Layout {
        let n = ((std::f64::consts::PI * self.rb / (self.lb * size_scale)).ceil() as usize).max(8);
        let mut outline: Vec<[f64; 2]> = (0..=n)
            .map(|k| {
                let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / n as f64;
                [self.rb * a.cos(), self.rb * a.sin()]
            })
            .collect();
        // the ends on the axis exactly
        outline[0] = [0.0, -self.rb];
        outline[n] = [0.0, self.rb];
        let mut outline_groups = vec![OUTER; n];
        outline_groups.push(AXIS);
        let named = |dim, tag, name: &str| PhysicalGroup { dim, tag, name: Some(name.into()) };
        Layout {
            outline,
            outline_groups,
            rects: vec![
                Rect { tag: HOUSING, lo: [self.rh, -self.zh], hi: [self.rw, self.zh] },
                Rect { tag: CHAMBERS, lo: [0.0, -self.zh], hi: [self.rh, self.zh] },
                Rect { tag: GAP, lo: [self.rp, -self.zp], hi: [self.rh, self.zp] },
                Rect { tag: PISTON, lo: [0.0, -self.zp], hi: [self.rp, self.zp] },
                Rect { tag: COIL, lo: [self.rg, -self.zg], hi: [self.rp, self.zg] },
            ],
            background: AIR,
            groups: vec![
                named(1, OUTER, "outer"),
                named(1, AXIS, "axis"),
                named(2, PISTON, "piston"),
                named(2, COIL, "coil"),
                named(2, GAP, "mr_gap"),
                named(2, CHAMBERS, "mr_chambers"),
                named(2, HOUSING, "housing"),
                named(2, AIR, "air"),
            ],
            circles: vec![(OUTER, [0.0, 0.0], self.rb)],
        }
    }

    /// The scene file's body after its `mesh` line: reference/scenes/annular_valve.toml's with
    /// the design's coil, materials, open boundary and probes in its gap.
    pub fn scene_body(&self) -> String {
        let mut s = String::from("formulation = \"axisymmetric\"\n\n");
        s += &format!("[materials.steel]\n{}[materials.mr]\n{}", self.steel.scene_lines(), self.fluid.scene_lines());
        s += "[materials.air]\nmu_r = 1.0\n\n";
        for (group, material) in
            [("piston", "steel"), ("housing", "steel"), ("mr_gap", "mr"), ("mr_chambers", "mr"), ("air", "air")]
        {
            s += &super::region(group, material);
        }
        s += &super::coil("coil", self.turns, self.current);
        s += &format!("\n[[boundaries]]\ngroup = \"outer\"\nopen = {{ radius = {:?} }}\n\n", self.rb);
        let [rm, zf] = self.flange_point();
        s += &format!(
            "[[probes]]\nname = \"gap_at_upper_flange\"\nline = {{ from = [{:?}, {zf:?}], to = [{:?}, {zf:?}], n = 11 }}\n",
            self.rp, self.rh
        );
        s += &format!(
            "[[probes]]\nname = \"gap_along_z\"\nline = {{ from = [{rm:?}, {:?}], to = [{rm:?}, {:?}], n = 53 }}\n",
            -self.zp, self.zp
        );
        s
    }
}

/// annular_valve.msh's physical tags.
const PISTON: i32 = 1;
const COIL: i32 = 2;
const GAP: i32 = 3;
const CHAMBERS: i32 = 4;
const HOUSING: i32 = 5;
const AIR: i32 = 6;
const OUTER: i32 = 7;
const AXIS: i32 = 8;
