//! What each subcommand does, on top of the library.

use super::output::{Format, Table, emit, note, out_dir, progress};
use super::{CheckArgs, Cli, Command, Common, EXIT_CHECK_FAILED, FamilyArg, MeshCommand, ReferenceCommand};
use crate::check::{self, CheckReport, Family};
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::mesh::{BoundingBox, GroupSummary, Mesh, PointLocator, ReadOptions, read_msh, write_msh22, write_vtu};
use crate::reference::{self, HashStatus, LoadedRecord};
use serde::Serialize;
use std::path::Path;
use std::process::ExitCode;

pub fn run(cli: Cli) -> Result<ExitCode> {
    let c = &cli.common;
    match cli.command {
        Command::Mesh(m) => mesh(c, m),
        Command::Field(f) => super::field_cmd::run(c, f),
        Command::Flow(f) => super::flow_cmd::run(c, f),
        Command::Dem(d) => super::dem_cmd::run(c, d),
        Command::Valve(a) => super::valve_cmd::run(c, *a),
        Command::Check(a) => check_cmd(c, a),
        Command::Report => report(c),
        Command::Bench(a) => super::bench_cmd::run(c, a),
        Command::Reference(r) => reference_cmd(c, r),
    }
}

// ---------------------------------------------------------------- mesh

#[derive(Serialize)]
struct MeshInfo<'a> {
    file: String,
    format: &'a crate::mesh::MeshFormat,
    nodes: usize,
    elements: std::collections::BTreeMap<String, usize>,
    regions: Vec<GroupSummary>,
    bounding_box_m: BoundingBox,
}

/// The mesh of a `mesh` command; elements in no physical group, which its region list
/// leaves out, are said on stderr.
fn read_mesh(c: &Common, file: &Path, length_unit: f64) -> Result<Mesh> {
    crate::limits::LENGTH_UNIT.check(length_unit).map_err(|m| Error::Usage(format!("--length-unit: {m}")))?;
    let mesh = read_msh(file, ReadOptions { length_unit })?;
    if let Some(w) = mesh.untagged_warning() {
        note(c, &format!("warning: {}: {w}", file.display()));
    }
    Ok(mesh)
}

fn mesh(c: &Common, m: MeshCommand) -> Result<ExitCode> {
    match m {
        MeshCommand::Info { file, length_unit } => {
            let mesh = read_mesh(c, &file, length_unit)?;
            let info = MeshInfo {
                file: file.display().to_string(),
                format: &mesh.format,
                nodes: mesh.nodes.len(),
                elements: mesh.element_counts().into_iter().map(|(k, n)| (k.name().to_string(), n)).collect(),
                regions: mesh.group_summaries(),
                bounding_box_m: mesh.bounding_box(),
            };
            let mut t = Table::new(&["region", "tag", "dim", "elements", "measure", "unit"]);
            for g in &info.regions {
                t.row(vec![
                    g.name.clone().unwrap_or_default(),
                    g.tag.to_string(),
                    g.dim.to_string(),
                    g.elements.to_string(),
                    format!("{:.9e}", g.measure),
                    ["", "m", "m²", "m³"][g.dim as usize].to_string(),
                ]);
            }
            if c.format == Format::Table {
                let counts: Vec<String> = info.elements.iter().map(|(k, n)| format!("{n} {k}")).collect();
                let b = info.bounding_box_m;
                println!("file      {}", info.file);
                println!("format    MSH {} {}", mesh.format.version, if mesh.format.binary { "binary" } else { "ASCII" });
                println!("nodes     {}", info.nodes);
                println!("elements  {}", counts.join(", "));
                println!(
                    "bbox (m)  x [{:.6e}, {:.6e}]  y [{:.6e}, {:.6e}]  z [{:.6e}, {:.6e}]\n",
                    b.min[0], b.max[0], b.min[1], b.max[1], b.min[2], b.max[2]
                );
            }
            emit(c.format, &info, &t)?;
        }
        MeshCommand::Convert { input, output, length_unit } => {
            let mesh = read_mesh(c, &input, length_unit)?;
            match output.extension().and_then(|e| e.to_str()) {
                Some("msh") => write_msh22(&output, &mesh, &[])?,
                Some("vtu") => write_vtu(&output, &mesh, &[])?,
                _ => {
                    return Err(Error::Usage(format!(
                        "{}: the output extension must be .msh (MSH 2.2) or .vtu (VTK)",
                        output.display()
                    )));
                }
            }
            note(c, &format!("wrote {}", output.display()));
        }
        MeshCommand::Locate { file, point, length_unit } => {
            let mesh = read_mesh(c, &file, length_unit)?;
            let tri = mesh.triangles().map_err(|e| Error::input(&file, e))?;
            let loc = PointLocator::new(&mesh, tri);
            #[derive(Serialize)]
            struct Found {
                point_m: [f64; 2],
                element_tag: u64,
                region: Option<String>,
                physical_tag: i32,
                barycentric: [f64; 3],
            }
            let Some(l) = loc.locate(point) else {
                return Err(Error::Usage(format!("--point {},{}: outside the mesh {}", point[0], point[1], file.display())));
            };
            let phys = tri.physical[l.element];
            let found = Found {
                point_m: point,
                element_tag: tri.tags[l.element],
                region: mesh.groups.iter().find(|g| g.dim == 2 && g.tag == phys).and_then(|g| g.name.clone()),
                physical_tag: phys,
                barycentric: l.barycentric,
            };
            let mut t = Table::new(&["x_m", "y_m", "element", "region", "l0", "l1", "l2"]);
            t.row(vec![
                point[0].to_string(),
                point[1].to_string(),
                found.element_tag.to_string(),
                found.region.clone().unwrap_or_else(|| format!("tag {phys}")),
                format!("{:.6}", l.barycentric[0]),
                format!("{:.6}", l.barycentric[1]),
                format!("{:.6}", l.barycentric[2]),
            ]);
            emit(c.format, &found, &t)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

// ---------------------------------------------------------------- check

fn family_of(f: FamilyArg) -> Family {
    match f {
        FamilyArg::Mesh => Family::Mesh,
        FamilyArg::Field => Family::Field,
        FamilyArg::Flow => Family::Flow,
        FamilyArg::Dem => Family::Dem,
        FamilyArg::Valve => Family::Valve,
    }
}

fn run_checks(c: &Common, family: Option<Family>, live: bool, quick: bool) -> CheckReport {
    let ctx = check::Ctx { root: c.root.clone(), live, quick, data_dir: super::output::data_dir(c) };
    let cases: Vec<_> = check::registry().into_iter().filter(|k| family.is_none_or(|f| f == k.family)).collect();
    let pb = progress(c, cases.len() as u64, "checks");
    let report = check::run_with(&ctx, &cases, |name| {
        pb.set_message(name.to_string());
        pb.inc(1);
    });
    pb.finish_and_clear();
    report
}

fn check_table(report: &CheckReport) -> Table {
    let mut t = Table::new(&["case", "quantity", "value", "reference", "error", "tolerance", "unit", "verdict"]);
    for r in &report.rows {
        t.row(vec![
            r.case.clone(),
            r.quantity.clone(),
            format!("{:.6e}", r.value),
            r.cells()[0].clone(),
            r.cells()[1].clone(),
            r.cells()[2].clone(),
            r.unit.clone(),
            if r.pass { "pass".into() } else { "FAIL".into() },
        ]);
    }
    for e in &report.errors {
        t.row(vec![
            e.case.clone(),
            "(case could not run)".into(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            "FAIL".into(),
        ]);
    }
    t
}

fn check_cmd(c: &Common, a: CheckArgs) -> Result<ExitCode> {
    let family = a.family.map(family_of);
    let report = run_checks(c, family, a.live, a.quick);
    let out = out_dir(c, "check");
    let json = serde_json::to_string_pretty(&report).map_err(|e| Error::encode("check.json", e))?;
    write_atomic(&out.join("check.json"), json.as_bytes())?;
    emit(c.format, &report, &check_table(&report))?;
    for e in &report.errors {
        eprintln!("mrbench check: case {} could not run: {}", e.case, e.message);
    }
    for n in &report.notes {
        note(c, n);
    }
    if report.rows.is_empty() && report.errors.is_empty() {
        note(c, "no validation case is registered for this family yet");
    }
    let failed = report.failures();
    note(c, &format!("{} quantities checked, {failed} failing; wrote {}", report.rows.len(), out.join("check.json").display()));
    if let Some(readme) = &a.readme {
        super::readme::write_family_block(readme, "check", &super::readme::check_table(&report))?;
        note(c, &format!("rewrote the accuracy table of {}", readme.display()));
    }
    Ok(if report.passed() { ExitCode::SUCCESS } else { ExitCode::from(EXIT_CHECK_FAILED) })
}

// ---------------------------------------------------------------- report

fn report(c: &Common) -> Result<ExitCode> {
    // the quick gate: the report is rebuilt often; `mrbench check` runs the expensive cases in full
    let checks = run_checks(c, None, false, true);
    let out = c.out.clone().unwrap_or_else(|| c.root.join("reports"));
    let index = crate::report::build(&c.root, &out, &checks)?;
    note(c, &format!("wrote {}", index.display()));
    Ok(ExitCode::SUCCESS)
}

// ---------------------------------------------------------------- reference

#[derive(Serialize)]
struct Listed {
    id: String,
    code: String,
    version: String,
    date: String,
    files: usize,
    stale: Vec<HashStatus>,
}

fn reference_cmd(c: &Common, r: ReferenceCommand) -> Result<ExitCode> {
    match r {
        ReferenceCommand::List => {
            let mut listed = Vec::new();
            let mut t = Table::new(&["record", "code", "version", "date", "files", "inputs and outputs"]);
            for id in reference::discover(&c.root)? {
                let rec = LoadedRecord::load(&c.root, &id)?;
                let status = rec.verify(&c.root);
                let stale: Vec<HashStatus> = status.iter().filter(|s| !s.is_match()).cloned().collect();
                t.row(vec![
                    id.clone(),
                    rec.record.code.clone(),
                    rec.record.version.clone(),
                    rec.record.date.clone(),
                    status.len().to_string(),
                    if stale.is_empty() {
                        "match".into()
                    } else {
                        format!("STALE: {}", stale.iter().map(|s| s.to_string()).collect::<Vec<_>>().join("; "))
                    },
                ]);
                listed.push(Listed {
                    id,
                    code: rec.record.code,
                    version: rec.record.version,
                    date: rec.record.date,
                    files: status.len(),
                    stale,
                });
            }
            for r in reference::recipes() {
                if !listed.iter().any(|l| l.id == r.id) {
                    t.row(vec![
                        r.id.into(),
                        r.program.into(),
                        "—".into(),
                        "—".into(),
                        "0".into(),
                        "no record yet: run `mrbench reference regen`".into(),
                    ]);
                }
            }
            emit(c.format, &listed, &t)?;
        }
        ReferenceCommand::Show { case } => {
            let rec = LoadedRecord::load(&c.root, &case)?;
            let text = std::fs::read_to_string(&rec.path).map_err(|e| Error::io(&rec.path, e))?;
            match c.format {
                Format::Json => {
                    println!("{}", serde_json::to_string_pretty(&rec.record).map_err(|e| Error::encode("JSON", e))?)
                }
                _ => print!("{text}"),
            }
        }
        ReferenceCommand::Regen { case } => {
            let ids: Vec<String> =
                if case == "all" { reference::recipes().iter().map(|r| r.id.to_string()).collect() } else { vec![case] };
            for id in ids {
                let path = reference::regen(&c.root, &id)?;
                note(c, &format!("regenerated {id}: wrote {}", path.display()));
            }
        }
        ReferenceCommand::Approve { case } => {
            let ids = if case == "all" { reference::discover(&c.root)? } else { vec![case] };
            for id in ids {
                let changes = reference::approve(&c.root, &id)?;
                if changes.is_empty() {
                    note(c, &format!("{id}: sealed as it is; nothing to approve"));
                } else {
                    let what: Vec<String> = changes.iter().map(|c| c.to_string()).collect();
                    println!("{id}: sealed again ({})", what.join("; "));
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
