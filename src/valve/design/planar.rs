//! The planar family: the flow-mode valve of the paper as gmsh/valve.geo draws it, a C-core
//! of silicon iron whose gap limb is cut by a slot holding two pole tips, the MR channel
//! between them (the field crosses it along y, pole to pole), an aluminium plate on either
//! side of the channel, a coil about the back limb and an air box, all in the plane z = 0 with
//! the channel centred on the origin. Every key is optional; its default is valve.geo's.
//!
//! ```toml
//! family = "planar"
//! [channel]
//! gap_mm = 3.0                # pole to pole (y)
//! width_mm = 1.0              # x, = the pole tips' width
//! length_mm = 20.0            # active length along the flow = the planar depth
//! [core]
//! pole_tip_length_mm = 4.0    # y, from the gap face to the limb
//! limb_mm = 10.0              # limb and yoke thickness
//! outer_width_mm = 50.0       # x
//! outer_height_mm = 50.0      # y
//! [coil]                      # one side in the window, the other outside the back limb
//! turns = 140
//! current_A = 2.0             # the scene's current (the valve run sweeps its own)
//! width_mm = 5.0
//! height_mm = 20.0
//! clearance_mm = 1.0          # between each side and the back limb
//! [aluminium]
//! plate_width_mm = 2.0        # x, beside the channel
//! [air_box]                   # coordinates from the channel centre
//! x_min_mm = -50.0
//! x_max_mm = 95.0
//! half_height_mm = 75.0
//! [mesh]
//! gap_divisions = 30          # element size in the channel and at the pole faces: gap / 30
//! core_size_mm = 1.5          # in the core and coils
//! air_size_mm = 8.0           # at the air box
//! growth = 0.25               # built-in mesher: size growth per unit distance from the gap
//! [materials.iron]            # default: reference/materials/m19_steel_femm.csv
//! [materials.fluid]           # default: reference/materials/mrf132dg_carlson_jolly_bh.csv
//! [fluid]                     # law (as --fluid) and viscosity_pa_s
//! ```

use super::{FluidFile, MaterialFile, MaterialSpec, coordinate, length};
use crate::limits;
use crate::mesh::PhysicalGroup;
use crate::mesh::builtin::{Layout, Rect};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct PlanarFile {
    #[allow(dead_code)]
    family: String,
    #[serde(default)]
    channel: ChannelFile,
    #[serde(default)]
    core: CoreFile,
    #[serde(default)]
    coil: CoilFile,
    #[serde(default)]
    aluminium: AluminiumFile,
    #[serde(default)]
    air_box: AirBoxFile,
    #[serde(default)]
    mesh: MeshFile,
    #[serde(default)]
    materials: MaterialsFile,
    #[serde(default)]
    pub(crate) fluid: FluidFile,
}

super::section! {
    ChannelFile {
        gap_mm: f64 = 3.0,
        width_mm: f64 = 1.0,
        length_mm: f64 = 20.0,
    }
}

super::section! {
    CoreFile {
        pole_tip_length_mm: f64 = 4.0,
        limb_mm: f64 = 10.0,
        outer_width_mm: f64 = 50.0,
        outer_height_mm: f64 = 50.0,
    }
}

super::section! {
    CoilFile {
        turns: i64 = 140,
        #[serde(rename = "current_A")] current_a: f64 = 2.0,
        width_mm: f64 = 5.0,
        height_mm: f64 = 20.0,
        clearance_mm: f64 = 1.0,
    }
}

super::section! {
    AluminiumFile {
        plate_width_mm: f64 = 2.0,
    }
}

super::section! {
    AirBoxFile {
        x_min_mm: f64 = -50.0,
        x_max_mm: f64 = 95.0,
        half_height_mm: f64 = 75.0,
    }
}

super::section! {
    MeshFile {
        gap_divisions: i64 = 30,
        core_size_mm: f64 = 1.5,
        air_size_mm: f64 = 8.0,
        growth: f64 = 0.25,
    }
}

#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
struct MaterialsFile {
    #[serde(default)]
    iron: MaterialFile,
    #[serde(default)]
    fluid: MaterialFile,
}

/// A planar valve, SI (m, A); the names are gmsh/valve.geo's.
#[derive(Clone, Debug, PartialEq)]
pub struct Planar {
    /// Pole-to-pole gap (y), channel width (x), active length along the flow (the depth).
    pub g: f64,
    pub wc: f64,
    pub length: f64,
    /// Pole tip length, limb thickness, core outer width and height.
    pub tp: f64,
    pub t: f64,
    pub lc: f64,
    pub hc_outer: f64,
    /// Aluminium plate width.
    pub ap: f64,
    /// Coil turns and current (A), cross-section width and height, clearance to the limb.
    pub turns: u64,
    pub current: f64,
    pub cw: f64,
    pub ch: f64,
    pub cg: f64,
    /// Air box: x from bx0 to bx1, y within ±by.
    pub bx0: f64,
    pub bx1: f64,
    pub by: f64,
    /// Mesh sizes: in the channel and at the pole faces (gap / divisions), core and coils,
    /// air box; the built-in mesher's growth of the size per unit distance.
    pub gap_divisions: u64,
    pub hf: f64,
    pub hcore: f64,
    pub hb: f64,
    pub growth: f64,
    pub iron: MaterialSpec,
    pub fluid: MaterialSpec,
}

/// Divisions across the gap (`mesh.gap_divisions`).
pub(crate) const GAP_DIVISIONS: limits::Count = limits::Count::new(
    "divisions",
    1,
    1000,
    "the element size in the gap is the gap over this; 1000 across the gap is a million elements in the channel alone",
);

/// The size growth per unit distance (`mesh.growth`).
pub(crate) const GROWTH: limits::Range = limits::Range::new(
    "",
    0.01,
    2.0,
    "neighbouring elements differ by about this fraction of their size: at 2 a size triples from one element to the next",
);

impl Planar {
    /// gmsh/valve.geo's valve with the materials of reference/scenes/valve.toml under `root`.
    pub fn default_in(root: &Path) -> Planar {
        Planar::from_file(PlanarFile::default(), root, root).expect("valve.geo's parameters are a valid design")
    }

    pub(crate) fn from_file(f: PlanarFile, dir: &Path, root: &Path) -> Result<Planar, String> {
        let (turns, current, divisions, growth) =
            super::coil_and_mesh(f.coil.turns, f.coil.current_a, f.mesh.gap_divisions, f.mesh.growth)?;
        let g = length("channel.gap_mm", f.channel.gap_mm)?;
        let tables = root.join("reference/materials");
        Ok(Planar {
            g,
            wc: length("channel.width_mm", f.channel.width_mm)?,
            length: length("channel.length_mm", f.channel.length_mm)?,
            tp: length("core.pole_tip_length_mm", f.core.pole_tip_length_mm)?,
            t: length("core.limb_mm", f.core.limb_mm)?,
            lc: length("core.outer_width_mm", f.core.outer_width_mm)?,
            hc_outer: length("core.outer_height_mm", f.core.outer_height_mm)?,
            ap: length("aluminium.plate_width_mm", f.aluminium.plate_width_mm)?,
            turns,
            current,
            cw: length("coil.width_mm", f.coil.width_mm)?,
            ch: length("coil.height_mm", f.coil.height_mm)?,
            cg: length("coil.clearance_mm", f.coil.clearance_mm)?,
            bx0: coordinate("air_box.x_min_mm", f.air_box.x_min_mm)?,
            bx1: coordinate("air_box.x_max_mm", f.air_box.x_max_mm)?,
            by: length("air_box.half_height_mm", f.air_box.half_height_mm)?,
            gap_divisions: divisions,
            hf: g / divisions as f64,
            hcore: length("mesh.core_size_mm", f.mesh.core_size_mm)?,
            hb: length("mesh.air_size_mm", f.mesh.air_size_mm)?,
            growth,
            iron: f.materials.iron.spec(
                dir,
                "materials.iron",
                MaterialSpec::BhCurve { path: tables.join("m19_steel_femm.csv"), fill_factor: None },
            )?,
            fluid: f.materials.fluid.spec(
                dir,
                "materials.fluid",
                MaterialSpec::BhCurve { path: tables.join("mrf132dg_carlson_jolly_bh.csv"), fill_factor: None },
            )?,
        })
    }

    /// A new channel (m, each where given): the gap's element size follows the gap.
    pub fn set_channel(&mut self, gap: Option<f64>, width: Option<f64>, length: Option<f64>) {
        if let Some(g) = gap {
            self.g = g;
            self.hf = g / self.gap_divisions as f64;
        }
        self.wc = width.unwrap_or(self.wc);
        self.length = length.unwrap_or(self.length);
    }

    /// The core's left edge (the gap limb is centred on x = 0) and the back limb's inner face.
    fn x0(&self) -> f64 {
        -self.t / 2.0
    }
    fn xb(&self) -> f64 {
        self.x0() + self.lc - self.t
    }

    /// The dimensions against one another: what must fit in what. Each message names the key
    /// and what was expected.
    pub fn check(&self) -> Result<(), String> {
        let mm = super::mm;
        let (window_w, window_h) = (self.lc - 2.0 * self.t, self.hc_outer - 2.0 * self.t);
        if !(window_w > 0.0 && window_h > 0.0) {
            return Err(format!(
                "core.limb_mm: limbs of {} leave no window in a {} × {} core (core.outer_width_mm × core.outer_height_mm): expected twice the limb below each outer size",
                mm(self.t),
                mm(self.lc),
                mm(self.hc_outer)
            ));
        }
        if self.wc + 2.0 * self.ap > self.t {
            return Err(format!(
                "channel.width_mm: the channel ({}) and its aluminium plates (2 × aluminium.plate_width_mm = {}) must fit across the limb's slot, core.limb_mm = {}",
                mm(self.wc),
                mm(2.0 * self.ap),
                mm(self.t)
            ));
        }
        let slot = self.g + 2.0 * self.tp;
        if slot >= window_h {
            return Err(format!(
                "channel.gap_mm: a gap of {} between pole tips of {} (core.pole_tip_length_mm) cuts a {} slot, which leaves nothing of the gap limb within the core's {} between its yokes: expected gap + 2 × pole tip below core.outer_height_mm − 2 × core.limb_mm",
                mm(self.g),
                mm(self.tp),
                mm(slot),
                mm(window_h)
            ));
        }
        if self.cw + self.cg > window_w {
            return Err(format!(
                "coil.width_mm: a coil side of {} with {} clearance (coil.clearance_mm) does not fit the core's {} wide window (core.outer_width_mm − 2 × core.limb_mm)",
                mm(self.cw),
                mm(self.cg),
                mm(window_w)
            ));
        }
        if self.ch > window_h {
            return Err(format!(
                "coil.height_mm: a coil of {} does not fit the core's {} high window (core.outer_height_mm − 2 × core.limb_mm)",
                mm(self.ch),
                mm(window_h)
            ));
        }
        let right = self.xb() + self.t + self.cg + self.cw;
        if !(self.bx0 < self.x0() && self.bx1 > right) {
            return Err(format!(
                "air_box.x_min_mm, air_box.x_max_mm: the air box from {} to {} must hold the core and coil, which span x from {} to {}",
                mm(self.bx0),
                mm(self.bx1),
                mm(self.x0()),
                mm(right)
            ));
        }
        if self.by <= self.hc_outer / 2.0 {
            return Err(format!(
                "air_box.half_height_mm: {} must exceed half the core's height, {}",
                mm(self.by),
                mm(self.hc_outer / 2.0)
            ));
        }
        Ok(())
    }

    /// Each region's area from the dimensions (m²), in the mesh's group order.
    pub fn exact_areas(&self) -> Vec<(&'static str, f64)> {
        let core = self.lc * self.hc_outer
            - (self.lc - 2.0 * self.t) * (self.hc_outer - 2.0 * self.t)
            - self.t * (self.g + 2.0 * self.tp)
            + 2.0 * self.wc * self.tp;
        let (mr, aluminium, coil) = (self.wc * self.g, 2.0 * self.ap * self.g, self.cw * self.ch);
        let air = (self.bx1 - self.bx0) * 2.0 * self.by - core - mr - aluminium - 2.0 * coil;
        vec![("core", core), ("mr", mr), ("aluminium", aluminium), ("coil_plus", coil), ("coil_minus", coil), ("air", air)]
    }

    /// gmsh/valve.geo's parameters, in its order: (name, value in m, what it is).
    pub fn geo_parameters(&self) -> Vec<(&'static str, f64, &'static str)> {
        vec![
            ("g", self.g, "pole-to-pole gap = channel extent along the field (y)"),
            ("wc", self.wc, "channel width along x = pole tip width"),
            ("tp", self.tp, "pole tip length (y), from the gap face to the limb"),
            ("t", self.t, "core limb and yoke thickness in plane"),
            ("Lc", self.lc, "core outer width (x)"),
            ("Hc", self.hc_outer, "core outer height (y)"),
            ("ap", self.ap, "aluminium plate width beside the channel (x)"),
            ("cw", self.cw, "coil cross-section width (x)"),
            ("ch", self.ch, "coil cross-section height (y)"),
            ("cg", self.cg, "clearance between coil and back limb"),
            ("bx0", self.bx0, "air box left edge"),
            ("bx1", self.bx1, "air box right edge"),
            ("by", self.by, "air box half height"),
            ("hf", self.hf, "mesh size in the channel and at the pole faces (gap / mesh.gap_divisions)"),
            ("hc", self.hcore, "mesh size in the core and coils"),
            ("hb", self.hb, "mesh size at the air box"),
        ]
    }

    /// The fine zone (channel and plates), the coarse zone (core frame and the outer coil
    /// side), as rectangles.
    fn zones(&self) -> (Rect, [Rect; 2]) {
        let (h, w) = (self.g / 2.0, self.wc / 2.0 + self.ap);
        let fine = Rect { tag: 0, lo: [-w, -h], hi: [w, h] };
        let frame = Rect { tag: 0, lo: [self.x0(), -self.hc_outer / 2.0], hi: [self.x0() + self.lc, self.hc_outer / 2.0] };
        let outer_coil = self.coil_rects()[1];
        (fine, [frame, outer_coil])
    }

    /// The coil sides: inside the window (current +z), outside the back limb (−z).
    fn coil_rects(&self) -> [Rect; 2] {
        let (xb, h) = (self.xb(), self.ch / 2.0);
        [
            Rect { tag: COIL_PLUS, lo: [xb - self.cg - self.cw, -h], hi: [xb - self.cg, h] },
            Rect { tag: COIL_MINUS, lo: [xb + self.t + self.cg, -h], hi: [xb + self.t + self.cg + self.cw, h] },
        ]
    }

    /// The element size at `p`: the gap's size in the channel and the plates, the core's in
    /// the core and coils, the air box's beyond, each growing by `growth` per unit distance
    /// from its zone (so the size is continuous, as gmsh's interpolation between its points
    /// is), the smallest of the three.
    pub fn size(&self, p: [f64; 2]) -> f64 {
        let (fine, coarse) = self.zones();
        let d_coarse = coarse.iter().map(|r| rect_distance(r, p)).fold(f64::INFINITY, f64::min);
        (self.hf + self.growth * rect_distance(&fine, p)).min(self.hcore + self.growth * d_coarse).min(self.hb)
    }

    /// The regions as painted rectangles (valve.geo's Boolean operations in order) and the
    /// air box.
    pub fn layout(&self) -> Layout {
        let (x0, g2, w2) = (self.x0(), self.g / 2.0, self.wc / 2.0);
        let h2 = self.hc_outer / 2.0;
        let slot = g2 + self.tp;
        let mut rects = vec![
            Rect { tag: CORE, lo: [x0, -h2], hi: [x0 + self.lc, h2] },
            Rect { tag: AIR, lo: [x0 + self.t, -h2 + self.t], hi: [x0 + self.lc - self.t, h2 - self.t] },
            Rect { tag: AIR, lo: [x0, -slot], hi: [x0 + self.t, slot] },
            Rect { tag: CORE, lo: [-w2, g2], hi: [w2, slot] },
            Rect { tag: CORE, lo: [-w2, -slot], hi: [w2, -g2] },
            Rect { tag: MR, lo: [-w2, -g2], hi: [w2, g2] },
            Rect { tag: ALUMINIUM, lo: [-w2 - self.ap, -g2], hi: [-w2, g2] },
            Rect { tag: ALUMINIUM, lo: [w2, -g2], hi: [w2 + self.ap, g2] },
        ];
        rects.extend(self.coil_rects());
        let named = |dim, tag, name: &str| PhysicalGroup { dim, tag, name: Some(name.into()) };
        Layout {
            outline: vec![[self.bx0, -self.by], [self.bx1, -self.by], [self.bx1, self.by], [self.bx0, self.by]],
            outline_groups: vec![OUTER; 4],
            rects,
            background: AIR,
            groups: vec![
                named(1, OUTER, "outer"),
                named(2, CORE, "core"),
                named(2, MR, "mr"),
                named(2, ALUMINIUM, "aluminium"),
                named(2, COIL_PLUS, "coil_plus"),
                named(2, COIL_MINUS, "coil_minus"),
                named(2, AIR, "air"),
            ],
            circles: vec![],
        }
    }

    /// The scene file's body after its `mesh` line: reference/scenes/valve.toml's, with the
    /// design's depth, coil, materials and probes across the channel.
    pub fn scene_body(&self) -> String {
        let (g2, w2) = (self.g / 2.0, self.wc / 2.0);
        let mut s = format!("length_unit = 1.0\nformulation = \"planar\"\ndepth = {:?}\norder = 1\n\n", self.length);
        s += &format!("[materials.iron]\n{}[materials.mr]\n{}", self.iron.scene_lines(), self.fluid.scene_lines());
        s += "[materials.aluminium]\nmu_r = 1.0\n[materials.air]\nmu_r = 1.0\n\n";
        for (group, material) in [("core", "iron"), ("mr", "mr"), ("aluminium", "aluminium"), ("air", "air")] {
            s += &super::region(group, material);
        }
        s += &super::coil("coil_plus", self.turns, self.current);
        s += &super::coil("coil_minus", self.turns, -self.current);
        s += "\n[[boundaries]]\ngroup = \"outer\"\na = 0.0\n\n";
        s += "[[probes]]\nname = \"gap_centre\"\npoint = [0.0, 0.0]\n";
        s += &format!("[[probes]]\nname = \"pole_to_pole\"\nline = {{ from = [0.0, {:?}], to = [0.0, {g2:?}], n = 31 }}\n", -g2);
        s += &format!("[[probes]]\nname = \"wall_to_wall\"\nline = {{ from = [{:?}, 0.0], to = [{w2:?}, 0.0], n = 21 }}\n", -w2);
        s
    }
}

/// valve.msh's physical tags.
const CORE: i32 = 1;
const MR: i32 = 2;
const ALUMINIUM: i32 = 3;
const COIL_PLUS: i32 = 4;
const COIL_MINUS: i32 = 5;
const AIR: i32 = 6;
const OUTER: i32 = 7;

/// The distance from `p` to a rectangle (0 inside).
pub(crate) fn rect_distance(r: &Rect, p: [f64; 2]) -> f64 {
    let dx = (r.lo[0] - p[0]).max(p[0] - r.hi[0]).max(0.0);
    let dy = (r.lo[1] - p[1]).max(p[1] - r.hi[1]).max(0.0);
    dx.hypot(dy)
}
