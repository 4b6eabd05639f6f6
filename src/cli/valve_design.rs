//! `mrbench valve --design FILE.toml` and the channel flags: a valve design (src/valve/design)
//! meshed on the fly by gmsh or the built-in mesher, its scene built in memory and run by the
//! valve pipeline; `design.json` records the mesh and its error.

use super::Common;
use crate::error::{Error, Result};
use crate::field::scene::Scene;
use crate::io::write_atomic;
use crate::valve::design::{Design, DesignRecord, Family, MeshRecord, Mesher};
use clap::Args;
use std::path::{Path, PathBuf};

/// The design flags of `mrbench valve`.
#[derive(Args, Debug, Clone)]
pub struct DesignArgs {
    /// A valve design: TOML with family = "planar" (the paper's valve) or "annular" (a damper piston), dimensions in
    /// mm, coil, materials, mesh sizes, fluid (reference/designs/); its mesh is made on the fly and its scene built in
    /// memory
    #[arg(long, value_name = "FILE.toml")]
    pub design: Option<PathBuf>,
    /// The design's mesher: gmsh (the family's .geo template, gmsh/templates/, filled with the design), builtin (no
    /// external program) or auto (gmsh when it is on PATH)
    #[arg(long, value_enum, default_value_t = MesherArg::Auto)]
    pub mesher: MesherArg,
    /// The channel's gap, mm: pole to pole (planar), radial (annular); on the --design, or on the planar defaults
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub gap_mm: Option<f64>,
    /// The channel's width across the field, mm (planar)
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub width_mm: Option<f64>,
    /// The channel's active length along the flow, mm (planar: the depth of the section)
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub length_mm: Option<f64>,
    /// Also write the design's mesh (MSH 2.2), the filled .geo and the field scene (.toml) that reads the mesh, beside
    /// one another
    #[arg(long, value_name = "FILE.msh")]
    pub write_mesh: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MesherArg {
    Gmsh,
    Builtin,
    Auto,
}

impl DesignArgs {
    /// Whether the run is a design's.
    pub fn given(&self) -> bool {
        self.design.is_some() || self.gap_mm.is_some() || self.width_mm.is_some() || self.length_mm.is_some()
    }

    /// The mesher: auto is gmsh where it is on PATH, else the built-in one.
    pub(super) fn mesher(&self) -> Result<Mesher> {
        let gmsh = crate::mesh::gmsh::available();
        match self.mesher {
            MesherArg::Builtin => Ok(Mesher::Builtin),
            MesherArg::Auto if !gmsh => Ok(Mesher::Builtin),
            MesherArg::Gmsh if !gmsh => {
                Err(Error::Usage("--mesher gmsh: gmsh is not on PATH (apt-get install -y gmsh), or --mesher builtin".into()))
            }
            MesherArg::Gmsh | MesherArg::Auto => Ok(Mesher::Gmsh),
        }
    }
}

/// The design with the flags on it, checked: a flag's value is refused naming the flag, a
/// design it breaks naming the key and the flags.
fn design(c: &Common, d: &DesignArgs) -> Result<Design> {
    let mut design = match &d.design {
        Some(p) => Design::read(p, &c.root)?,
        None => Design::planar_default(&c.root),
    };
    let mm = |flag: &str, v: Option<f64>| -> Result<Option<f64>> {
        v.map(|v| {
            crate::limits::LENGTH.check(v * crate::units::MM).map_err(|_| {
                Error::Usage(format!(
                    "{flag} {}: expected a number of mm from {} to {}",
                    crate::limits::num(v),
                    crate::limits::num(crate::limits::LENGTH.min / crate::units::MM),
                    crate::limits::num(crate::limits::LENGTH.max / crate::units::MM)
                ))
            })
        })
        .transpose()
    };
    let (gap, width, length) = (mm("--gap-mm", d.gap_mm)?, mm("--width-mm", d.width_mm)?, mm("--length-mm", d.length_mm)?);
    match &mut design.family {
        Family::Planar(p) => p.set_channel(gap, width, length),
        Family::Annular(a) => {
            if width.is_some() || length.is_some() {
                return Err(Error::Usage(format!(
                    "--width-mm and --length-mm apply to the planar family; {} is an annular design",
                    design.path.display()
                )));
            }
            if let Some(g) = gap {
                a.set_gap(g);
            }
        }
    }
    let flags: Vec<String> = [("--gap-mm", d.gap_mm), ("--width-mm", d.width_mm), ("--length-mm", d.length_mm)]
        .iter()
        .filter_map(|(f, v)| v.map(|v| format!("{f} {v}")))
        .collect();
    design.check().map_err(|e| match flags.is_empty() {
        true => e,
        false => Error::Usage(format!("{e} (with {})", flags.join(", "))),
    })?;
    Ok(design)
}

/// A design made ready for the pipeline: the design, its scene in memory, its mesh's record.
pub struct Prepared {
    pub design: Design,
    pub scene: Scene,
    pub mesh: MeshRecord,
}

/// The design of `mrbench valve --design …` (with `scene`, the `--scene` flag, which must be
/// left at its default): read, changed by the flags, checked, meshed, its mesh (with
/// `--write-mesh`) written, its scene built.
pub fn prepare(c: &Common, d: &DesignArgs, scene: &str) -> Result<Prepared> {
    if scene != "planar" {
        return Err(Error::Usage(format!("--scene {scene} and --design both name the valve: give one")));
    }
    if let Some(p) = &d.write_mesh
        && p.extension().is_none_or(|e| e != "msh")
    {
        return Err(Error::Usage(format!("--write-mesh {}: expected a file name ending in .msh", p.display())));
    }
    let design = design(c, d)?;
    let mesher = d.mesher()?;
    let made = design.mesh(mesher, 1.0)?;
    let mesh_file =
        d.write_mesh.as_ref().and_then(|p| p.file_name()).map_or("design.msh".into(), |n| n.to_string_lossy().into_owned());
    if let Some(path) = &d.write_mesh {
        crate::mesh::write_msh22(path, &made.mesh, &[])?;
        write_atomic(&path.with_extension("geo"), design.geo().as_bytes())?;
        write_atomic(&path.with_extension("toml"), design.scene_text(&mesh_file).as_bytes())?;
    }
    super::output::note(
        c,
        &format!(
            "design {}: the {} mesh, {} nodes and {} triangles, in {:.2} s",
            design.path.display(),
            mesher.name(),
            made.record.nodes,
            made.record.triangles,
            made.record.seconds
        ),
    );
    let scene = design.scene(made.mesh, &mesh_file)?;
    Ok(Prepared { design, scene, mesh: made.record })
}

/// `design.json` of a design run; a previous run's, which this run's outputs must not show,
/// removed otherwise.
pub fn write_record(out: &Path, record: Option<&DesignRecord>) -> Result<()> {
    let path = out.join("design.json");
    match record {
        Some(r) => {
            let json = serde_json::to_string_pretty(r).map_err(|e| Error::encode("design.json", e))?;
            write_atomic(&path, json.as_bytes())
        }
        None => crate::io::remove_if_present(&path),
    }
}

/// The design's mesh and its error, in a line.
pub fn summary(d: &DesignRecord) -> String {
    let k = &d.check;
    format!(
        "design {}: {} mesh of {} nodes; |B| at ({:.3}, {:.3}) mm at {:.3} A is {:.5} T, {:.5} T on the h/2 mesh ({} nodes): mesh error of B ≈ {:.1e} (twice the change: P1's B converges as h); h/2 check {:.1} s",
        d.design,
        k.mesh.mesher.name(),
        k.mesh.nodes,
        k.point_m[0] * 1e3,
        k.point_m[1] * 1e3,
        k.current_a,
        k.b_t,
        k.b_fine_t,
        k.fine_mesh.nodes,
        k.estimated_relative_error,
        k.seconds
    )
}
