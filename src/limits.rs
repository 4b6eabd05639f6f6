//! What a user may set. Every count, period and size that a scene file or a flag gives is a
//! whole number within a [`Count`]'s range, and every physical quantity of the flow and particle
//! models a finite number within the [`Range`] that model holds for; each limit carries its
//! reason, which the message of a refused value quotes. The readers (`dem/scene.rs`,
//! `field/scene.rs`, the commands in `cli/`) check every value against one of these and name
//! the key or the flag, so a zero, negative or absurd number is an error before anything runs
//! (exit 2), never a panic, a silent `max(1)` or a NaN printed as a result.
//!
//! The ranges are wide: each spans every device and material the models describe by orders
//! of magnitude, and stops where the models' arithmetic would leave double precision (a gap
//! of 1e308 m cubed is infinite) or where the model itself no longer applies.

/// A whole number of `noun`, from `min` to `max`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Count {
    /// What is counted, plural ("steps").
    pub noun: &'static str,
    pub min: u64,
    pub max: u64,
    /// Why the range stops where it does.
    pub why: &'static str,
}

impl Count {
    pub const fn new(noun: &'static str, min: u64, max: u64, why: &'static str) -> Self {
        Count { noun, min, max, why }
    }

    /// `v` if it lies in the range; otherwise what was expected and what was found.
    pub fn check(&self, v: i64) -> Result<u64, String> {
        self.check_wide(i128::from(v))
    }

    /// [`Count::check`] for a value read as unsigned.
    pub fn check_u64(&self, v: u64) -> Result<u64, String> {
        self.check_wide(i128::from(v))
    }

    fn check_wide(&self, v: i128) -> Result<u64, String> {
        if v >= i128::from(self.min) && v <= i128::from(self.max) {
            Ok(v as u64)
        } else {
            Err(format!("{}, found {v}", self.expected()))
        }
    }

    /// A flag's text as a count (the value parser of the CLI's count flags): a negative
    /// number or a fraction is refused with the same message as a value out of range.
    pub fn parse(&self, s: &str) -> Result<u64, String> {
        match s.trim().parse::<i128>() {
            Ok(v) => self.check_wide(v),
            Err(_) => Err(format!("{}, found '{s}'", self.expected())),
        }
    }

    /// "expected a whole number of steps from 1 to 10^12 (why)".
    pub fn expected(&self) -> String {
        format!("expected a whole number of {} from {} to {} ({})", self.noun, self.min, power(self.max), self.why)
    }
}

/// A finite number of `unit`, from `min` to `max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
    /// Why the range stops where it does.
    pub why: &'static str,
}

impl Range {
    pub const fn new(unit: &'static str, min: f64, max: f64, why: &'static str) -> Self {
        Range { unit, min, max, why }
    }

    /// `v` if it is finite and in the range; otherwise what was expected and what was found.
    pub fn check(&self, v: f64) -> Result<f64, String> {
        if v >= self.min && v <= self.max { Ok(v) } else { Err(format!("{}, found {}", self.expected(), num(v))) }
    }

    /// "expected a number from 1e-9 to 1000 m (why)".
    pub fn expected(&self) -> String {
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        format!("expected a number from {} to {}{unit} ({})", num(self.min), num(self.max), self.why)
    }
}

/// `v` as a message prints it: its digits where they are few (0.5, 2000), with an exponent
/// beyond (1e-9, 1e308), so that a number of 300 digits prints as 1e300.
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (v.abs() >= 1e-3 && v.abs() < 1e4) { format!("{v}") } else { format!("{v:e}") }
}

/// A swept list of `n` values, if [`SWEEP_VALUES`] allows as many; else how many it allows.
pub fn sweep_length(n: usize) -> Result<usize, String> {
    let c = SWEEP_VALUES;
    match c.check_u64(n as u64) {
        Ok(_) => Ok(n),
        Err(_) => Err(format!("{n} values, where a sweep takes {} to {} ({})", c.min, c.max, c.why)),
    }
}

/// `n` as written in a limit: a power of ten from 10^4 on as `10^k`, else its digits.
fn power(n: u64) -> String {
    let k = n.checked_ilog10().unwrap_or(0);
    if k >= 4 && 10u64.pow(k) == n { format!("10^{k}") } else { n.to_string() }
}

// ---------------------------------------------------------------- counts

/// Steps of a particle run (`run.steps`, `--steps`).
pub const STEPS: Count =
    Count::new("steps", 1, 1_000_000_000_000, "10^12 steps is years at the fastest step rate measured, 10^5 steps/s");

/// Steps of a LAMMPS deck (`export-lammps --steps`): 0 asks for the forces alone.
pub const DECK_STEPS: Count = Count { min: 0, ..STEPS };

/// Steps between outputs (`run.metrics_every`, `run.dump_every`, `--dump-every`).
pub const INTERVAL: Count = Count::new("steps", 1, STEPS.max, "no run is longer than 10^12 steps");

/// Steps between the far sums of multiple time stepping (`dipoles.far_every`), and the run of
/// sign flips that the guard calls chatter (`guard.chatter_steps`).
pub const SHORT_INTERVAL: Count = Count::new(
    "steps",
    1,
    1_000_000,
    "far forces extrapolated over 10^6 steps, or a contact flipping sign for 10^6 steps running, are no longer \
          what the setting describes",
);

/// Anderson acceleration's depth, the iterates it mixes (`dipoles.mutual_anderson`): 0 is the
/// relaxed fixed-point iteration alone.
pub const ANDERSON_DEPTH: Count = Count::new(
    "iterates",
    0,
    50,
    "each is a vector of every moment kept and a column of a least-squares problem; beyond a few tens the columns are \
          nearly dependent",
);

/// The chatter test's dead band, a fraction of the touching force (`guard.chatter_band_f_touch`).
pub const CHATTER_BAND: Range = Range::new(
    "",
    0.0,
    1.0,
    "a fraction of the touching force: 0 counts every flip, and at 1 a chain's loaded contacts could chatter unseen",
);

/// Iterations of an iterative solver that a user caps (`dipoles.mutual_max_iterations`,
/// `flow duct --max-iterations`).
pub const ITERATIONS: Count =
    Count::new("iterations", 1, 10_000_000, "each is a pass over every pair or element; 10^7 is hours for the smallest problem");

/// Spheres of a particle scene (`particles.count`, or what `particles.porosity` gives).
pub const PARTICLES: Count =
    Count::new("spheres", 1, 10_000_000, "a sphere with its neighbour lists takes about a kilobyte: 10^7 spheres are gigabytes");

/// Points of a field scene's line probe (`line.n`).
pub const LINE_POINTS: Count = Count::new(
    "points",
    2,
    100_000,
    "each point is located in the mesh and printed; 10^5 points sample a line finer than any mesh this reads \
          resolves, and print megabytes",
);

/// Points of `flow slit --profile-points` (0: no profile).
pub const PROFILE_POINTS: Count = Count::new(
    "points",
    3,
    100_000,
    "a profile needs both walls and the mid-plane; 10^5 points resolve any plug edge to 10^-5 of the gap",
);

/// DOFs of a valve mesh that `mrbench bench field` has gmsh make and GetDP solve.
pub const FIELD_DOFS: Count =
    Count::new("DOFs", 1_000, 10_000_000, "GetDP takes minutes at 8·10^5 DOFs; 10^7 is hours and tens of gigabytes");

/// Values of a list a valve run sweeps (`--currents`, `--flow-rates`).
pub const SWEEP_VALUES: Count = Count::new(
    "values",
    1,
    100,
    "each current is a field solve and each flow rate a duct solve per current and model; 100 make hours",
);

/// Cells across a valve channel's narrow side (`valve --duct-cells`).
pub const DUCT_CELLS: Count =
    Count::new("cells", 1, 200, "P2 cells across the narrow side; 200 make 10^5 DOFs a duct solve, and a sweep solves hundreds");

/// Turns of a coil side (`turns`).
pub const TURNS: Count =
    Count::new("turns", 1, 1_000_000, "a winding is a whole number of turns; 10^6 turns of the finest wire fill a cubic metre");

// ---------------------------------------------------------------- physical ranges

/// Lengths of the flow models: gap, width, length, duct sides, element size (m).
pub const LENGTH: Range =
    Range::new("m", 1e-9, 1e3, "a nanometre to a kilometre: below it no material is a continuum, above it no device exists");

/// Metres per mesh unit (`length_unit`, `--length-unit`).
pub const LENGTH_UNIT: Range =
    Range::new("m per mesh unit", 1e-9, 1e3, "from a mesh drawn in nanometres to one drawn in kilometres");

/// Plastic viscosity (Pa·s).
pub const VISCOSITY: Range =
    Range::new("Pa·s", 1e-6, 1e9, "from below any liquid's (liquid helium, 3e-6 Pa·s) to beyond pitch's (1e8 Pa·s)");

/// Yield stress (Pa); 0 is a Newtonian fluid.
pub const YIELD_STRESS: Range = Range::new("Pa", 0.0, 1e7, "MR fluids reach 1e5 Pa; 10 MPa is beyond any yield-stress fluid");

/// Pressure drop (Pa).
pub const PRESSURE_DROP: Range =
    Range::new("Pa", 0.0, 1e10, "hydraulics run below 1e8 Pa; 10 GPa is beyond the strength of any valve body");

/// Volume flow rate (m³/s).
pub const FLOW_RATE: Range = Range::new("m³/s", 0.0, 1e3, "1000 m³/s is a large river's flow");

/// Radius of a magnetisable sphere (m).
pub const SPHERE_RADIUS: Range =
    Range::new("m", 1e-9, 1.0, "the point-dipole model of a magnetised sphere, from a nanometre to a metre");

/// Distances between the spheres' centres and the box of a particle scene (m).
pub const DEM_LENGTH: Range =
    Range::new("m", 1e-9, 1e3, "a nanometre to a kilometre: dipole forces of such spheres stay within double precision");

/// Strain of a sheared particle scene (the wall's travel over the gap), and its quasi-static step.
pub const STRAIN: Range =
    Range::new("", 1e-9, 100.0, "a yield stress peaks below a strain of 1; 100 is long past any steady state");

/// Nominal shear rate of a sheared particle scene (1/s).
pub const SHEAR_RATE: Range =
    Range::new("1/s", 1e-6, 1e9, "from a creep test to beyond any rheometer or damper (MR dampers reach 1e5 1/s)");

/// Magnitude of an applied field (A/m).
pub const FIELD: Range =
    Range::new("A/m", 1e-3, 1e9, "μ0·H from 1.3 nT, far below the Earth's field, to 1257 T, ten times the strongest field made");

/// Relative permeability of a linear material.
pub const MU_R: Range = Range::new(
    "",
    1e-4,
    1e7,
    "from a superconductor approximated as nearly field-free (1e-3) to beyond the most permeable alloy (1e6); \
          outside it the stiffness matrix loses its digits to round-off",
);

/// A coil side's current (A), either sign.
pub const CURRENT: Range = Range::new("A", -1e6, 1e6, "1 MA is beyond any winding's current; lightning peaks near 1e5 A");

/// A source current density (A/m²), either sign.
pub const CURRENT_DENSITY: Range =
    Range::new("A/m²", -1e12, 1e12, "copper windings carry below 1e8 A/m² and superconductors below 1e10 A/m²");

/// A relative tolerance of an iterative solver (`--tolerance`).
pub const TOLERANCE: Range = Range::new(
    "",
    1e-13,
    0.5,
    "a relative tolerance: below 1e-13, some 500 ulps, a relative change is round-off in any sum over a mesh; \
          above 0.5 nothing is resolved",
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_count_refuses_zero_negative_and_absurd_values_with_its_range_and_reason() {
        for (v, found) in [(0, "0"), (-1, "-1"), (i64::MIN, "-9223372036854775808"), (1_000_000_000_001, "1000000000001")] {
            let e = STEPS.check(v).unwrap_err();
            assert_eq!(e, format!("expected a whole number of steps from 1 to 10^12 ({}), found {found}", STEPS.why));
        }
        assert_eq!(STEPS.check(1), Ok(1));
        assert_eq!(STEPS.check_u64(u64::MAX).unwrap_err(), format!("{}, found {}", STEPS.expected(), u64::MAX));
        assert_eq!(DECK_STEPS.check(0), Ok(0));
        for s in ["0", "-3", "1.5", "1e3", "", "many"] {
            let e = INTERVAL.parse(s).unwrap_err();
            assert!(e.starts_with("expected a whole number of steps from 1 to 10^12") && e.contains(s), "{s}: {e}");
        }
        assert_eq!(INTERVAL.parse("50000"), Ok(50000));
        assert_eq!(LINE_POINTS.expected().split(" (").next(), Some("expected a whole number of points from 2 to 10^5"));
    }

    #[test]
    fn a_range_refuses_nan_infinities_and_numbers_beyond_its_ends() {
        for v in [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e308, -1e-3, 1e-308, 0.0] {
            let e = LENGTH.check(v).unwrap_err();
            assert_eq!(e, format!("expected a number from 1e-9 to 1000 m ({}), found {}", LENGTH.why, num(v)));
        }
        for v in [1e-9, 1e-3, 1e3] {
            assert_eq!(LENGTH.check(v), Ok(v));
        }
        assert_eq!(YIELD_STRESS.check(0.0), Ok(0.0));
        assert!(YIELD_STRESS.check(-0.5).is_err() && TOLERANCE.check(1e-300).is_err() && TOLERANCE.check(2.0).is_err());
        assert_eq!(
            [num(1e300), num(0.5), num(2000.0), num(1e-9), num(f64::NAN), num(-0.0)],
            ["1e300", "0.5", "2000", "1e-9", "NaN", "-0"]
        );
    }
}
