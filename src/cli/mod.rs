//! The command line: the only place where names typed by a user become types. Exit codes:
//! 0 success, 1 a check failed, 2 bad usage or bad input (including unknown names, which are
//! rejected with the list of valid ones).

mod bench_cmd;
mod bench_duct;
mod bench_rheolef;
mod commands;
mod dem_cmd;
mod dem_pair;
mod dem_shear;
mod field_cmd;
mod flow_cmd;
pub mod output;
mod readme;
mod valve_cmd;
mod valve_design;
mod valve_sweep;

use crate::error::Error;
use crate::limits;
use clap::{Args, Parser, Subcommand};
use output::Format;
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit code of a failed check.
pub const EXIT_CHECK_FAILED: u8 = 1;
/// Exit code of bad usage or bad input.
pub const EXIT_BAD_INPUT: u8 = 2;

#[derive(Parser, Debug)]
#[command(
    name = "mrbench",
    version,
    about = "Validation and benchmark harness for magnetorheological (MR) fluid models",
    long_about = "mrbench runs Rust solvers for MR devices — 2D finite-element magnetics, Buckingham/Bingham valve flow, \
dipole particle chains — side by side with established codes (gmsh, GetDP, LAMMPS), exact solutions and measurements, \
and reports how accurate each model is, what it costs, and where it breaks.\n\n\
All quantities are SI (m, s, kg, A, T, Pa) unless a flag or key names its unit.\n\n\
Exit codes: 0 ok, 1 a check failed, 2 bad usage or bad input.",
    after_help = "Examples:\n  mrbench mesh info gmsh/valve.msh\n  mrbench check --family mesh\n  mrbench report"
)]
pub struct Cli {
    #[command(flatten)]
    pub common: Common,
    #[command(subcommand)]
    pub command: Command,
}

/// Flags every subcommand takes.
#[derive(Args, Debug, Clone)]
pub struct Common {
    /// Folder for files written by the command. Without it, each command writes under the
    /// root's reports/: `valve` into reports/valve, `dem` into reports/dem, `report` into
    /// reports/ itself; each command's help names its files
    #[arg(long, global = true, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// How results are printed on stdout
    #[arg(long, global = true, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// No progress bars and no notes on stderr (errors are still printed)
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// Project root holding gmsh/ and reference/ (`.`: the folder mrbench is run from)
    #[arg(long, global = true, value_name = "DIR", default_value = ".")]
    pub root: PathBuf,
    /// Folder of the third-party measurements (the damper set that `valve` and `check` read).
    /// Without it: ../shared/data beside the root
    #[arg(long, global = true, value_name = "DIR")]
    pub data_dir: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Read, inspect and convert gmsh meshes (MSH 2.2 and 4.1, ASCII and binary)
    #[command(subcommand)]
    Mesh(MeshCommand),
    /// 2D magnetostatics on a gmsh mesh: B, H, energy and flux linkage from a scene file
    #[command(
        subcommand,
        long_about = "Computes the magnetic vector potential A_z (planar, per metre of depth × depth) or A_φ \
(axisymmetric) on a gmsh mesh with linear and nonlinear B–H materials, stranded coils, Dirichlet and open boundaries, by Newton \
with the exact Jacobian; reports B (T) and |H| (A/m) at the scene's probes, the stored energy and co-energy (J), the coils' \
flux linkage (Wb) and inductance (H). The scene is a TOML file (README).",
        after_help = "Examples:\n  mrbench field solve reference/scenes/valve_linear.toml --current 2 --format json\n  \
mrbench field sweep reference/scenes/valve_linear.toml --currents 0.5,1,1.5,2"
    )]
    Field(FieldCommand),
    /// Valve flow models: Buckingham and modified Buckingham slit, 2D duct Bingham flow
    #[command(
        subcommand,
        long_about = "Pressure drop against flow rate of a Bingham (or Herschel–Bulkley) fluid in a valve channel, SI units \
throughout: `slit` between parallel plates, exact for a constant or varying yield stress across the gap; `duct` in the \
2D cross-section by the ALG2 augmented Lagrangian on finite elements, with the unyielded zones.",
        after_help = "Examples:\n  mrbench flow slit --gap 1e-3 --width 3e-3 --length 20e-3 --viscosity 0.112 --yield-stress 19.1e3 --dp 1e6 --format json\n  \
mrbench flow duct --width 3e-3 --height 1e-3 --length 20e-3 --viscosity 0.112 --yield-stress 19.1e3 --flow-rate 1e-5"
    )]
    Flow(FlowCommand),
    /// Discrete-element chains of magnetised spheres: two-body forces, runs, LAMMPS decks
    #[command(
        subcommand,
        long_about = "Dipole DEM of magnetised spheres in a fluid (paper §V): point dipoles (fixed or mutual moments, \
M = Ms tanh(χH/Ms) or linear), Stokes drag, normal spring–dashpot contacts without tension, walls; velocity Verlet or \
overdamped integration under a stability guard. SI units: m, s, N, A/m, A·m².",
        after_help = "Examples:\n  mrbench dem pair --radius 2.5e-6 --separation 5e-6 --angle-deg 0 --field 2e5 --format json\n  \
mrbench dem run reference/dem/paper.toml --steps 20000 --format json\n  mrbench dem export-lammps reference/dem/paper.toml --out /tmp/deck"
    )]
    Dem(DemCommand),
    /// The valve end to end: field → yield stress → Δp(Q) for each model, against data, cheapest adequate model named
    #[command(
        long_about = "The main job: the paper's MR valve redone. For a current sweep (default: currents giving 0 to 0.6 T at the \
channel centre in four equal steps of B, plus 2.5× the 0.6 T current into saturation) it solves the magnetic field (T), turns |B| \
into the yield stress τ0 (Pa) through the fluid law, and computes Δp (Pa) at the reference flow rates (m³/s) for the model ladder: \
(a) slit with τ0 at the centre B, (b) at the gap-mean B, (c) the paper's modified Buckingham (quadratic τ0), (d) the exact τ0 \
profile — each with the gap read as pole-to-pole and as the thin side — (e) the duct cross-section with uniform τ0 and (f) with \
τ0(x, y) from the field, the reference. Per operating point it names the cheapest model within --tolerance of (f). With --data it \
adds measured points; with --fit it calibrates viscosity and a yield scale on some currents and tests on the others. Writes \
reports/valve/index.html (charts, tables), valve.json, conclusion.json (the run in words) and CSVs under --out.",
        after_help = "Examples:\n  mrbench valve\n  mrbench valve --currents 0,1,2,3 --flow-rates 5e-6,1e-5,2e-5 --format json\n  \
mrbench valve --data my_valve.csv --fit viscosity,yield-scale"
    )]
    Valve(Box<valve_cmd::ValveArgs>),
    /// Run the accuracy gate: every validation case against its reference; exit 1 on any failure
    #[command(
        long_about = "Runs every registered validation case, compares each quantity with its reference (exact solution, \
committed reference record, or a live run of the external code) within its tolerance, prints a table (case, quantity, \
value, reference, error, tolerance, verdict), writes <out>/check.json, and exits 1 if anything fails. Call it from CI.",
        after_help = "Examples:\n  mrbench check\n  mrbench check --family mesh --format json\n  mrbench check --live   # re-run gmsh/GetDP/LAMMPS where installed"
    )]
    Check(CheckArgs),
    /// Build the HTML report (reports/index.html and one page per family)
    #[command(
        long_about = "Runs the checks and writes a self-contained HTML report: reports/index.html (check table), one page \
per family (meshes, field, flow, particles), plots as inline SVG with PNG files beside them, stamped with date, git \
revision and machine.",
        after_help = "Example:\n  mrbench report && xdg-open reports/index.html"
    )]
    Report,
    /// Measure speed: mrbench against the external codes on the same inputs, as ratios
    #[command(
        long_about = "Times mrbench and its comparator on the same input and reports medians (s), accuracy where a \
reference exists, and the ratio comparator time / mrbench time. mesh: the reader on the committed gmsh meshes and a \
generated 200k-node mesh against gmsh loading and re-saving them (when installed). flow: the 200-point slit Δp(Q) curve \
per yield-profile kind (accuracy: worst round trip Q(Δp(Q))); the 3 × 1 mm duct at yield number 0.2 by ALG2 against the \
regularised bi-viscous Picard solver on the same mesh, and the interior point against ALG2 far from arrest and near it \
(accuracy: Q against a refined interior-point solution); the duct beside Rheolef at equal accuracy (when installed). field: the \
nonlinear valve on gmsh meshes of about --field-dofs DOFs against GetDP on the same mesh (wall time, peak memory, B at the \
gap centre from both; mrbench the median of --repeat runs, GetDP one run, minutes at 800k DOFs). valve: the default valve run's field and slit stages against GetDP per current plus the same slit formulas, and the whole run (duct models included). dem comes with its solver (LAMMPS). Results also go to \
OUT/bench.json.",
        after_help = "Examples:\n  mrbench bench --format json\n  mrbench bench flow --repeat 3"
    )]
    Bench(BenchArgs),
    /// List, verify and regenerate the reference records under reference/
    #[command(subcommand)]
    Reference(ReferenceCommand),
}

/// `mrbench dem …`.
#[derive(Subcommand, Debug)]
pub enum DemCommand {
    /// The force on the second of two identical spheres of the paper's material
    #[command(long_about = "Two spheres of radius --radius (m), centres --separation (m) apart, the line of centres at \
--angle-deg from the field (A/m, along −z); prints the dipole force on the second sphere (force_n: [x, y, z], N), the fixed-dipole \
force, their ratio and the moments (A·m²). --model mutual solves each moment in the external field plus the other's; --model \
exact solves two linear spheres at the law's secant susceptibility M/H by multipole re-expansion (force by the co-energy, the \
Maxwell stress beside it, multipoles reported); --model corrected is fixed dipoles times the exact factors, as a run with \
[dipoles] model = \"corrected\" has it.")]
    Pair(DemPairArgs),
    /// Fixed point dipoles and the corrected pair model against the exact pair forces on one configuration
    #[command(
        name = "pair-error",
        long_about = "On a scene's configuration (the last frame of --dump, e.g. the dump.lammpstrj of `mrbench dem run`, or \
the scene's start): the magnetic force on every sphere by fixed point dipoles and by the corrected pair model, against the \
exact two-sphere forces summed over every pair within the scene's cutoff; rms and max over spheres over the touching-pair \
force, and the median and largest relative error of the touching pairs' force. Writes OUT/pair_error.json.",
        after_help = "Example (the paper's scene at 8 ms):\n  mrbench dem run reference/dem/paper.toml --out /tmp/p8 && mrbench dem pair-error reference/dem/paper.toml --dump /tmp/p8/dump.lammpstrj"
    )]
    PairError(DemPairErrorArgs),
    /// Run a scene: chains, metrics CSV, LAMMPS-style dumps
    #[command(long_about = "Runs a DEM scene (TOML, e.g. reference/dem/paper.toml): writes OUT/metrics.csv (chain metrics \
against time), OUT/dump.lammpstrj (positions; opens in OVITO), OUT/run.json; --format json prints the final metrics, the wall \
time, steps per second and pair evaluations per second. The stability guard stops a run that goes unstable and says why (exit 1).")]
    Run(DemRunArgs),
    /// Shear a scene between two rough walls: stress–strain, yield stress against the field
    #[command(
        long_about = "Runs a sheared scene (TOML with [shear], e.g. reference/dem/shear.toml) at each of --fields and \
--rates: the wall and virial shear stresses (dipole, contact, drag, kinetic parts), the peak of the stress–strain curve (the \
static yield stress), the steady stress and its Bingham fit over the rates. Writes OUT/shear.json, OUT/tau0_h.csv, and per run \
shear_K_samples.csv, shear_K_metrics.csv, shear_K.lammpstrj (start and end; OVITO) and snapshot PNGs.",
        after_help = "Example:\n  mrbench dem shear reference/dem/shear.toml --fields 5e4,1e5,2e5 --out /tmp/shear"
    )]
    Shear(dem_shear::DemShearArgs),
    /// Push a sheared scene's time step and shear rate up until its stress leaves its error
    #[command(
        name = "shear-stability",
        long_about = "Runs a sheared scene (rate protocol) at the scene's step times each of --dt-factors and at its rate \
times each of --rate-factors. Against the smallest step (the lowest rate), a run is within when its steady particle stress \
differs by at most three combined standard errors (ten blocks each), stopped when the stability guard ends it (its message \
says which limit), off when it runs to the end outside the error. Writes OUT/shear_stability.json; the particle page charts it.",
        after_help = "Example:\n  mrbench dem shear-stability reference/dem/shear_small.toml --dt-factors 0.5,1,2,3 --rate-factors 0.25,1,4,16"
    )]
    ShearStability(dem_shear::DemShearStabilityArgs),
    /// Write a LAMMPS deck and data file for the same scene
    #[command(
        name = "export-lammps",
        long_about = "Writes OUT/in.deck and OUT/start.data (atom style hybrid sphere dipole, 17 significant digits) so that \
`cd OUT && lmp -in in.deck` (or `mpirun -np N lmp -in in.deck`) runs the scene's physics in LAMMPS: fixed dipoles as electric \
dipoles p = m·√((μ0/4π)/qqr2e) in lj/cut/dipole/cut (ε = 0), gran/hooke normal contacts with limit_damping (no tension), \
wall/gran hooke walls, fix viscous Stokes drag and fix nve, from the scene's random start (--seed) or data file; LAMMPS dumps \
positions, velocities and forces to OUT/dump.lammpstrj (%.17g). The mutual dipole model, polydisperse spheres and the \
overdamped integrator cannot be exported faithfully and are refused with the reason.",
        after_help = "Example:\n  mrbench dem export-lammps reference/dem/paper.toml --steps 2000 --out /tmp/deck && cd /tmp/deck && lmp -in in.deck"
    )]
    ExportLammps(DemExportArgs),
    /// Where the integrators fail (largest stable dt by runs) and the cheapest model of the paper's scene
    #[command(
        long_about = "The stability study and the model choice, all by runs, \
seeded and deterministic. Stability: the largest dt at which short runs do not trip the guard (NaN, overlap, speed, chatter), \
by bisection, for velocity Verlet and the overdamped integrator, on straight chains of touching spheres against k_n and ξ and \
against the chain length, beside the linear-mode estimates. The paper scene at the points LAMMPS was run at (ξ = 0.3 at 1×, 1.5×, \
3× dt; ξ = 0.7 at 1×) and the overdamped integrator's steps. Model choice: overdamped at larger dt, cutoffs, all pairs and \
mutual dipoles against the seed-to-seed spread of velocity Verlet runs. Writes OUT/study.json, stability.csv, scene.csv, \
models.csv, model_series.csv, cutoff_errors.csv and the reference run's configurations (default OUT: reports/dem).",
        after_help = "Examples:\n  mrbench dem study --quick\n  mrbench dem study --model-steps 50000"
    )]
    Study(DemStudyArgs),
    /// Score one model over the paper's whole test against plain Verlet's spread over starts
    #[command(
        name = "whole-test",
        long_about = "Runs one model of the scene (default reference/dem/paper.toml) over its whole length (the paper's \
500 000 steps of 1.6e-8 s, 8 ms) and plain velocity Verlet from starts 1..=--seeds, then scores the model against the plain \
run from its own start (--seed): the largest deviation of the chain metrics over the run, in units of the plain runs' spread. \
The model is within the spread when its score is at most the least score of another start against that run. Prints every \
run (steps, wall time, final metrics) and the verdict; a scored run of the whole length is recorded in OUT/paper_8ms.json \
(default OUT: reports/dem), which the DEM page of `mrbench report` charts as wall time against score. The plain runs' metrics \
are kept in OUT/whole-test-cache/ and read back on later calls.",
        after_help = "Examples:\n  mrbench dem whole-test --far-every 32 --near 1.5\n  \
mrbench dem whole-test --integrator overdamped-implicit --dt-factor 10 --skin 0.5 --seeds 6 --seed 2"
    )]
    WholeTest(DemWholeTestArgs),
}

/// `mrbench dem export-lammps`.
#[derive(Args, Debug)]
pub struct DemExportArgs {
    /// The scene file (TOML)
    pub scene: PathBuf,
    /// Number of steps of the LAMMPS run (0: forces only) [default: the scene's]
    #[arg(long, allow_hyphen_values = true, value_parser = |s: &str| limits::DECK_STEPS.parse(s))]
    pub steps: Option<u64>,
    /// Seed of the random start [default: the scene's]
    #[arg(long)]
    pub seed: Option<u64>,
    /// Dump every this many steps [default: the scene's dump_every, else once at the end]
    #[arg(long, allow_hyphen_values = true, value_parser = |s: &str| limits::INTERVAL.parse(s))]
    pub dump_every: Option<u64>,
}

/// `mrbench dem pair-error`.
#[derive(Args, Debug)]
pub struct DemPairErrorArgs {
    /// The scene file (TOML)
    pub scene: PathBuf,
    /// A LAMMPS-style text dump whose last frame is the configuration [default: the scene's start]
    #[arg(long)]
    pub dump: Option<PathBuf>,
}

/// `mrbench dem whole-test`.
#[derive(Args, Debug)]
pub struct DemWholeTestArgs {
    /// The scene [default: reference/dem/paper.toml under --root]
    pub scene: Option<std::path::PathBuf>,
    /// The model's integrator (verlet, overdamped, overdamped-implicit, overdamped-implicit-heun,
    /// overdamped-implicit-bdf2, overdamped-implicit-adaptive)
    #[arg(long, default_value = "verlet")]
    pub integrator: String,
    /// The model's step over the scene's dt
    #[arg(long, default_value_t = 1.0)]
    pub dt_factor: f64,
    /// Multiple time stepping: far pairs summed every this many steps (0: every pair every step)
    #[arg(long, default_value_t = 0)]
    pub far_every: u32,
    /// Multiple time stepping: the near radius, diameters
    #[arg(long, default_value_t = 1.5)]
    pub near: f64,
    /// Multiple time stepping: hold the last far sum instead of extrapolating it
    #[arg(long)]
    pub hold_constant: bool,
    /// The corrected pair model (fixed dipoles times the exact two-sphere factors) in place of
    /// point dipoles
    #[arg(long)]
    pub corrected: bool,
    /// The model's lists' skin, diameters [default: the scene's]
    #[arg(long)]
    pub skin: Option<f64>,
    /// Move sphere 0 of the model's start along x by this much, m
    #[arg(long, default_value_t = 0.0)]
    pub shift: f64,
    /// The adaptive integrator's error per substep, a fraction of R [default: the scene's]
    #[arg(long)]
    pub tol: Option<f64>,
    /// The model's start, among 1..=--seeds
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Plain Verlet runs from starts 1..=SEEDS
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(2..=100))]
    pub seeds: u64,
    /// Length of every run in steps of the scene's dt [default: the scene's]
    #[arg(long, allow_hyphen_values = true, value_parser = |s: &str| limits::STEPS.parse(s))]
    pub steps: Option<u64>,
}

/// `mrbench dem study`.
#[derive(Args, Debug)]
pub struct DemStudyArgs {
    /// The scene [default: reference/dem/paper.toml under --root]
    pub scene: Option<PathBuf>,
    /// Coarser sweeps and short runs (about a minute)
    #[arg(long)]
    pub quick: bool,
    /// Length of the model-choice runs in steps of the scene's dt [default: 20000, --quick 2000]
    #[arg(long, allow_hyphen_values = true, value_parser = |s: &str| limits::STEPS.parse(s))]
    pub model_steps: Option<u64>,
    /// Steps of each bisection run [default: 4000, --quick 1500]
    #[arg(long, allow_hyphen_values = true, value_parser = |s: &str| limits::STEPS.parse(s))]
    pub probe_steps: Option<u64>,
}

/// `mrbench dem pair`.
#[derive(Args, Debug)]
pub struct DemPairArgs {
    /// Sphere radius, m
    #[arg(long, default_value_t = 2.5e-6)]
    pub radius: f64,
    /// Centre-to-centre distance, m
    #[arg(long)]
    pub separation: f64,
    /// Angle between the line of centres and the field, degrees
    #[arg(long, default_value_t = 0.0)]
    pub angle_deg: f64,
    /// Applied field magnitude, A/m (along −z)
    #[arg(long, default_value_t = 2e5)]
    pub field: f64,
    /// Pair model: fixed or mutual point dipoles, exact (linear spheres at the law's secant
    /// susceptibility, by multipole re-expansion) or corrected (fixed dipoles times the exact
    /// factors, as `[dipoles] model = "corrected"` runs)
    #[arg(long, default_value = "fixed")]
    pub model: String,
    /// The exact model's relative tolerance
    #[arg(long, default_value_t = 1e-10)]
    pub tolerance: f64,
    /// Magnetisation law: tanh (the paper's, χ = 5.25, μ0Ms = 2.1 T) or linear (χ = 5.25)
    #[arg(long, default_value = "tanh")]
    pub law: String,
    /// Internal field: none (Hᵢ = H, the paper's) or sphere (Hᵢ = H − M/3)
    #[arg(long, default_value = "none")]
    pub demagnetisation: String,
}

/// `mrbench dem run`.
#[derive(Args, Debug)]
pub struct DemRunArgs {
    /// The scene file (TOML)
    pub scene: PathBuf,
    /// Number of steps [default: the scene's]
    #[arg(long, allow_hyphen_values = true, value_parser = |s: &str| limits::STEPS.parse(s))]
    pub steps: Option<u64>,
    /// Integrator: verlet, overdamped, overdamped-implicit, overdamped-implicit-heun or overdamped-implicit-bdf2 [default: the scene's]
    #[arg(long)]
    pub integrator: Option<String>,
    /// Time step, s [default: the scene's]
    #[arg(long)]
    pub dt: Option<f64>,
    /// Seed of the random start [default: the scene's]
    #[arg(long)]
    pub seed: Option<u64>,
}

#[derive(Subcommand, Debug)]
pub enum FieldCommand {
    /// Solves a scene at its currents (or --current) and prints the probes
    #[command(
        long_about = "Solves the scene and prints, per probe, B_x, B_y, |B| (T) and |H| (A/m), with the distance s (m) \
along a line probe; then Newton's iterations and residual, the DOFs, the wall time (s), the energy (J) and the flux linkage \
(Wb). Writes field.msh (MSH 2.2: A at the nodes, B per element) and field.vtu under --out.",
        after_help = "Example:\n  mrbench field solve reference/scenes/valve_linear.toml --current 2 --format json"
    )]
    Solve(FieldSolveArgs),
    /// Writes the GetDP problem (.pro) and its MSH 2.2 mesh for the same scene
    #[command(
        long_about = "Writes OUT/field.pro and OUT/field.msh (MSH 2.2, the mesh the scene reads) so that GetDP solves \
the same problem: materials (the B–H table as the same piecewise-linear ν(B²)), coil current densities at --current, \
Dirichlet, uniform-field and open boundaries; first order, planar (linear or nonlinear) or axisymmetric (linear). Run it with: getdp OUT/field.pro -msh OUT/field.msh -solve MS -pos MS",
        after_help = "Example:\n  mrbench field export-getdp reference/scenes/valve_linear.toml --current 2 --out /tmp/valve && \\\n  \
getdp /tmp/valve/field.pro -msh /tmp/valve/field.msh -solve MS -pos MS"
    )]
    ExportGetdp(FieldExportArgs),
    /// B at the probes against coil current
    #[command(
        after_help = "Example:\n  mrbench field sweep reference/scenes/valve_linear.toml --currents 0.5,1,1.5,2 --format csv"
    )]
    Sweep(FieldSweepArgs),
}

#[derive(Args, Debug)]
pub struct FieldSolveArgs {
    /// Scene file (TOML)
    pub scene: PathBuf,
    /// Another mesh of the same geometry instead of the scene's (refinement studies)
    #[arg(long, value_name = "FILE.msh")]
    pub mesh: Option<PathBuf>,
    /// Scale every coil current so that the largest |current| is I (A), keeping signs
    #[arg(long, allow_hyphen_values = true, value_name = "I")]
    pub current: Option<f64>,
    /// Nonlinear solver: newton (exact Jacobian, line search) or picard
    #[arg(long, default_value = "newton", value_name = "METHOD")]
    pub method: String,
    /// Relative residual tolerance
    #[arg(long, default_value_t = 1e-10, allow_hyphen_values = true)]
    pub tolerance: f64,
}

#[derive(Args, Debug)]
pub struct FieldExportArgs {
    /// Scene file (TOML)
    pub scene: PathBuf,
    /// Another mesh of the same geometry instead of the scene's
    #[arg(long, value_name = "FILE.msh")]
    pub mesh: Option<PathBuf>,
    /// Scale every coil current so that the largest |current| is I (A)
    #[arg(long, allow_hyphen_values = true, value_name = "I")]
    pub current: Option<f64>,
    /// Newton tolerance GetDP's IterativeLoop uses (nonlinear scenes)
    #[arg(long, default_value_t = 1e-10)]
    pub tolerance: f64,
}

#[derive(Args, Debug)]
pub struct FieldSweepArgs {
    /// Scene file (TOML)
    pub scene: PathBuf,
    /// Another mesh of the same geometry instead of the scene's
    #[arg(long, value_name = "FILE.msh")]
    pub mesh: Option<PathBuf>,
    /// Currents (A), comma-separated; each scales the coil currents as --current does
    #[arg(long, value_delimiter = ',', required = true, allow_hyphen_values = true)]
    pub currents: Vec<f64>,
}

#[derive(Subcommand, Debug)]
pub enum FlowCommand {
    /// Δp(Q) of a Bingham fluid between parallel plates: Buckingham (constant τ0) or modified
    /// Buckingham (τ0 varying across the gap); exact
    #[command(
        long_about = "Flow rate Q (m³/s) at a pressure drop Δp (Pa), or Δp at a flow rate, of a Bingham fluid between \
parallel plates of gap H, width W and length L (m) with plastic viscosity μ (Pa·s). With --yield-stress only, the yield \
stress τ0 (Pa) is constant across the gap (Buckingham–Reiner); with --yield-quadratic or --yield-profile it varies with \
the distance s from the mid-plane (modified Buckingham). Exact for any profile: Q = (2W/μ)∫₀^{H/2} s (G s − τ0(s))₊ ds, \
G = Δp/L.",
        after_help = "Examples:\n  mrbench flow slit --gap 1e-3 --width 3e-3 --length 20e-3 --viscosity 0.1 --yield-stress 10e3 --dp 1e6 --format json\n  \
mrbench flow slit --gap 1e-3 --width 3e-3 --length 20e-3 --viscosity 0.1 --yield-quadratic 8e3,14e3 --flow-rate 1e-5"
    )]
    Slit(SlitArgs),
    /// Fully developed Bingham flow in a rectangular duct cross-section (ALG2 augmented Lagrangian, FE)
    #[command(
        long_about = "Flow rate Q (m³/s) at a pressure drop Δp (Pa), or Δp at a flow rate, of a Bingham fluid in a W × H \
rectangular duct of length L (m), plastic viscosity μ (Pa·s), yield stress τ0 (Pa), no slip on the walls. Solves the \
variational inequality by the augmented Lagrangian ALG2 (Fortin–Glowinski) with P1 or P2 finite elements; reports the \
unyielded (plug and dead-zone) area fraction, iterations and the strain-rate residual.",
        after_help = "Example:\n  mrbench flow duct --width 3e-3 --height 1e-3 --length 20e-3 --viscosity 0.1 --yield-stress 2e3 --dp 2e5 --format json"
    )]
    Duct(DuctArgs),
}

/// Flow-model inputs shared by slit and duct.
#[derive(Args, Debug)]
pub struct FlowCommon {
    /// Length L of the active region along the flow, m
    #[arg(long, allow_hyphen_values = true, value_name = "L")]
    pub length: f64,
    /// Plastic viscosity μ, Pa·s
    #[arg(long, allow_hyphen_values = true, value_name = "MU")]
    pub viscosity: f64,
    /// Pressure drop Δp over the length, Pa (gives Q)
    #[arg(
        long,
        allow_hyphen_values = true,
        value_name = "DP",
        required_unless_present = "flow_rate",
        conflicts_with = "flow_rate"
    )]
    pub dp: Option<f64>,
    /// Flow rate Q, m³/s (gives Δp)
    #[arg(long, allow_hyphen_values = true, value_name = "Q")]
    pub flow_rate: Option<f64>,
}

#[derive(Args, Debug)]
pub struct SlitArgs {
    /// Gap H between the plates (along the field), m
    #[arg(long, allow_hyphen_values = true, value_name = "H")]
    pub gap: f64,
    /// Width W of the plates, m
    #[arg(long, allow_hyphen_values = true, value_name = "W")]
    pub width: f64,
    #[command(flatten)]
    pub flow: FlowCommon,
    /// Constant yield stress τ0, Pa (0: Newtonian)
    #[arg(long, allow_hyphen_values = true, value_name = "TAU", default_value_t = 0.0, conflicts_with_all = ["yield_profile", "yield_quadratic"])]
    pub yield_stress: f64,
    /// Yield stress across the half gap from a CSV with header s_m,tau0_Pa (s from the mid-plane)
    #[arg(long, allow_hyphen_values = true, value_name = "FILE.csv", conflicts_with = "yield_quadratic")]
    pub yield_profile: Option<PathBuf>,
    /// Quadratic yield profile τ0(s) = τc + (τw − τc)(2s/H)²: centre and wall values, Pa
    #[arg(long, allow_hyphen_values = true, value_name = "TAU_CENTRE,TAU_WALL", value_parser = parse_point, conflicts_with = "field_profile")]
    pub yield_quadratic: Option<[f64; 2]>,
    /// Flux density across the half gap from a CSV with header s_m,B_T (e.g. a field probe
    /// line); τ0(s) = τ0(B(s)) through --fluid
    #[arg(long, value_name = "FILE.csv", conflicts_with = "yield_profile")]
    pub field_profile: Option<PathBuf>,
    /// Solve this field scene and take B(s) across the gap from its line probe (see
    /// --field-probe); τ0(s) = τ0(B(s)) through --fluid. The probe must span the gap.
    #[arg(long, value_name = "SCENE.toml", conflicts_with_all = ["yield_profile", "yield_quadratic", "field_profile"])]
    pub field_scene: Option<PathBuf>,
    /// The line probe of --field-scene that runs across the gap
    #[arg(long, value_name = "NAME", default_value = "pole_to_pole")]
    pub field_probe: String,
    /// Coil current for --field-scene (A), scaling its coils as `field solve --current` does
    #[arg(long, allow_hyphen_values = true, value_name = "I")]
    pub field_current: Option<f64>,
    /// Fluid law τ0(B) for --field-profile: mrf-132dg, mrf-140cg, mrf-122eg (Carlson–Jolly), or table:FILE.csv (B_T,tau0_Pa)
    #[arg(long, value_name = "NAME", default_value = "mrf-132dg")]
    pub fluid: String,
    /// Also print the velocity profile at this many points across the gap
    #[arg(long, allow_hyphen_values = true, value_name = "N", default_value_t = 0)]
    pub profile_points: usize,
}

#[derive(Args, Debug)]
pub struct DuctArgs {
    /// Duct width W (across the field), m
    #[arg(long, allow_hyphen_values = true, value_name = "W", required_unless_present = "mesh")]
    pub width: Option<f64>,
    /// Duct height H (along the field), m
    #[arg(long, allow_hyphen_values = true, value_name = "H", required_unless_present = "mesh")]
    pub height: Option<f64>,
    /// Any 2D cross-section as a gmsh mesh (m) instead of the W × H rectangle; no slip on its whole boundary
    #[arg(long, value_name = "FILE.msh", conflicts_with_all = ["width", "height", "mesh_size"])]
    pub mesh: Option<PathBuf>,
    #[command(flatten)]
    pub flow: FlowCommon,
    /// Yield stress τ0, Pa
    #[arg(long, allow_hyphen_values = true, value_name = "TAU", default_value_t = 0.0)]
    pub yield_stress: f64,
    /// Element size, m [default: min(W, H)/16]
    #[arg(long, allow_hyphen_values = true, value_name = "h")]
    pub mesh_size: Option<f64>,
    /// Finite-element order, 1 or 2
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub order: u8,
    /// The solver: ipm (the interior point, at a set flow rate directly) or alg2 (Fortin–Glowinski)
    #[arg(long, value_enum, default_value = "ipm")]
    pub method: flow_cmd::DuctMethod,
    /// Solver tolerance (estimated relative error of u; for alg2 also the strain-rate residual)
    #[arg(long, allow_hyphen_values = true, default_value_t = 1e-6)]
    pub tolerance: f64,
    /// ALG2 iteration cap, or the interior point's cap on Newton steps
    #[arg(long, default_value_t = 50_000, allow_hyphen_values = true, value_parser = |s: &str| limits::ITERATIONS.parse(s))]
    pub max_iterations: u64,
}

#[derive(Subcommand, Debug)]
pub enum MeshCommand {
    /// Print format, node count, element counts, regions (with area or length) and bounding box
    #[command(after_help = "Example:\n  mrbench mesh info gmsh/valve.msh --format json")]
    Info {
        /// gmsh mesh file (MSH 2.2 or 4.1, ASCII or binary)
        file: PathBuf,
        /// Metres per mesh unit (1e-3 for a mesh drawn in mm)
        #[arg(long, default_value_t = 1.0, value_name = "M")]
        length_unit: f64,
    },
    /// Convert a mesh: to MSH 2.2 ASCII (.msh, for GetDP and gmsh) or VTK (.vtu, for ParaView)
    #[command(after_help = "Example:\n  mrbench mesh convert gmsh/valve_41_bin.msh valve.vtu")]
    Convert {
        input: PathBuf,
        /// Output file; the extension (.msh or .vtu) picks the format
        output: PathBuf,
        /// Metres per mesh unit of the input
        #[arg(long, default_value_t = 1.0, value_name = "M")]
        length_unit: f64,
    },
    /// Which triangle holds a point (x, y in metres), with barycentric coordinates and region
    #[command(after_help = "Example:\n  mrbench mesh locate gmsh/valve.msh --point 0,0")]
    Locate {
        file: PathBuf,
        /// x,y in metres
        #[arg(long, value_name = "X,Y", value_parser = parse_point)]
        point: [f64; 2],
        #[arg(long, default_value_t = 1.0, value_name = "M")]
        length_unit: f64,
    },
}

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Only the cases of one family
    #[arg(long, value_enum)]
    pub family: Option<FamilyArg>,
    /// Re-run the external codes (gmsh, GetDP, LAMMPS) where installed, besides the records
    #[arg(long)]
    pub live: bool,
    /// The cheaper variant of the expensive cases (dem/lammps_paper_chains over its first 2000
    /// of 20 000 steps)
    #[arg(long)]
    pub quick: bool,
    /// Also rewrite the accuracy table of this README between its `<!-- check:begin -->` and
    /// `<!-- check:end -->` lines
    #[arg(long, value_name = "FILE")]
    pub readme: Option<std::path::PathBuf>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// One family; all of them when left out
    #[arg(value_enum)]
    pub family: Option<FamilyArg>,
    /// Repetitions per timing (the median is reported)
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeat: u32,
    /// Nodes of the generated large mesh
    #[arg(long, default_value_t = 200_000, value_parser = clap::value_parser!(u64).range(4..=20_000_000))]
    pub nodes: u64,
    /// field: approximate DOFs of the valve meshes gmsh generates for the GetDP comparison
    #[arg(long, value_delimiter = ',', default_value = "50000,200000,800000", value_parser = |s: &str| limits::FIELD_DOFS.parse(s))]
    pub field_dofs: Vec<u64>,
    /// Also rewrite the speed table of this README between its `<!-- bench:begin -->` and
    /// `<!-- bench:end -->` lines, from every family's rows in OUT/bench.json
    #[arg(long, value_name = "FILE")]
    pub readme: Option<std::path::PathBuf>,
}

/// `--family` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FamilyArg {
    Mesh,
    Field,
    Flow,
    Dem,
    Valve,
}

#[derive(Subcommand, Debug)]
pub enum ReferenceCommand {
    /// Show every record, its code and version, and whether its inputs and outputs still match their hashes
    List,
    /// Show one record in full
    Show {
        /// Record id, e.g. gmsh/valve
        case: String,
    },
    /// Re-run the external code of a case and rewrite its record (the only way records change)
    #[command(after_help = "Example:\n  mrbench reference regen gmsh/valve")]
    Regen {
        /// Record id, e.g. gmsh/valve; `all` regenerates every case
        case: String,
    },
    /// Seal a record again after an edit of its own text (a reason reworded, a tolerance changed
    /// on purpose), saying which entries it re-seals; refuses when a file differs from its hash
    #[command(after_help = "Example:\n  mrbench reference approve lammps/paper_forces\n\nThe edit and the approval \
belong in one commit, where a reviewer sees the entries that changed.")]
    Approve {
        /// Record id, e.g. gmsh/valve; `all` approves every record
        case: String,
    },
}

fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 2 {
        return Err(format!("expected X,Y (two numbers in metres), got '{s}'"));
    }
    let v =
        |t: &str| t.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("'{t}' is not a finite number"));
    Ok([v(parts[0])?, v(parts[1])?])
}

/// The flag that sets each library parameter an [`Error::Invalid`] can name: the library
/// names its parameter, and the CLI's message names what the user typed instead.
const FLAGS: &[(&str, &str)] = &[
    ("whole_test.seed", "--seed"),
    ("whole_test.steps", "--steps"),
    ("run.dt", "--dt"),
    ("run.steps", "--steps"),
    ("valve.viscosity", "--viscosity"),
    ("valve.length", "--length"),
    ("valve.tolerance", "--tolerance"),
    ("valve.flow_rates", "--flow-rates"),
    ("valve.currents", "--currents"),
    ("valve.target_b", "--target-b"),
    ("fit.params", "--fit"),
    ("fit.model", "--fit-model"),
    ("slit.gap", "--gap"),
    ("slit.width", "--width"),
    ("slit.length", "--length"),
    ("slit.viscosity", "--viscosity"),
    ("slit.flow_rate", "--flow-rate"),
];

/// `e` as the CLI reports it: a library parameter by the flag that sets it (a parameter no
/// flag sets keeps the library's name).
pub fn message(e: &Error) -> String {
    if let Error::Invalid { field, message } = e
        && let Some((_, flag)) = FLAGS.iter().find(|(f, _)| f == field)
    {
        return format!("{flag}: {message}");
    }
    e.to_string()
}

/// Parses arguments and runs; returns the process exit code.
pub fn main_with_args<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { EXIT_BAD_INPUT } else { 0 });
        }
    };
    match commands::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("mrbench: error: {}", message(&e));
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_library_parameter_is_reported_by_its_flag() {
        let e = Error::invalid("valve.flow_rates", "every flow rate must be a finite number > 0 m³/s, got -1");
        assert_eq!(e.to_string(), "valve.flow_rates: every flow rate must be a finite number > 0 m³/s, got -1");
        assert_eq!(message(&e), "--flow-rates: every flow rate must be a finite number > 0 m³/s, got -1");
        // a parameter no flag sets keeps the library's name
        let e = Error::invalid("annulus.inner", "must be a positive finite number (SI), got 0");
        assert_eq!(message(&e), e.to_string());
    }

    #[test]
    fn every_flag_of_the_table_is_a_flag_of_the_cli() {
        use clap::CommandFactory;
        fn longs(c: &clap::Command, out: &mut Vec<String>) {
            out.extend(c.get_arguments().filter_map(|a| a.get_long()).map(|l| format!("--{l}")));
            c.get_subcommands().for_each(|s| longs(s, out));
        }
        let mut all = Vec::new();
        longs(&Cli::command(), &mut all);
        for (field, flag) in FLAGS {
            assert!(all.iter().any(|l| l == flag), "{field}: {flag} is no flag of mrbench");
        }
    }
}
