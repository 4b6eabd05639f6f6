//! The instruction sets the DEM's hot loops are written for, and which one a system runs.
//!
//! Every vectorised loop — the dipole pair loops ([`crate::dem::kernels`]), the contact pass
//! ([`crate::dem::contact`]), the list build's row pass ([`crate::dem::neighbor`]) and the
//! Verlet halves ([`crate::dem::integrate`]) — has a portable version, the reference, and on
//! x86-64 versions for AVX2 (with FMA) and AVX-512F. [`Isa::best`] is the widest the CPU has;
//! a [`crate::dem::system::System`] runs the one it is given
//! ([`crate::dem::system::System::set_isa`], at most the best), so that the tests run every
//! path the machine can run against the portable one, as LAMMPS' force-style tests run the
//! plain, omp, intel and opt variants of a style against one reference.
//!
//! The paths agree to round-off: the contact pass and the Verlet halves bit for bit, the pair
//! loops to a few ulp per pair (fused multiply-adds, and on AVX-512 a reciprocal square root
//! refined by Newton steps). The hand-vectorised loops run in walled boxes, and the AVX-512
//! dipole list loop in periodic boxes too; the other loops of a periodic box are the portable
//! ones, compiled for the instruction set (on AVX-512 with its reciprocal square root).

use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

/// An instruction set of the DEM's hot loops, ordered from the narrowest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Isa {
    /// Plain Rust, any CPU: the reference.
    Portable,
    /// AVX2 with FMA (and AVX for the Verlet halves).
    Avx2,
    /// AVX-512F, with AVX2 and FMA.
    Avx512,
}

impl Isa {
    /// Every instruction set, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Portable, Isa::Avx2, Isa::Avx512];

    /// The widest instruction set this CPU has (detected once per process).
    pub fn best() -> Isa {
        static BEST: OnceLock<Isa> = OnceLock::new();
        *BEST.get_or_init(detect)
    }

    /// The instruction sets this CPU can run, narrowest first.
    pub fn available() -> Vec<Isa> {
        Isa::ALL.into_iter().filter(|&i| i <= Isa::best()).collect()
    }

    /// `self`, or the best this CPU has if that is narrower.
    pub fn at_most_best(self) -> Isa {
        self.min(Isa::best())
    }

    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Isa {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Isa::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| format!("unknown instruction set '{s}'; expected one of portable, avx2, avx512"))
    }
}

fn detect() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 =
            std::is_x86_feature_detected!("avx") && std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
        if avx2 && std::is_x86_feature_detected!("avx512f") {
            return Isa::Avx512;
        }
        if avx2 {
            return Isa::Avx2;
        }
    }
    Isa::Portable
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_the_available_sets_run_up_to_the_best() {
        for i in Isa::ALL {
            assert_eq!(i.name().parse::<Isa>().unwrap(), i);
        }
        assert!("sse2".parse::<Isa>().unwrap_err().contains("portable, avx2, avx512"));
        let a = Isa::available();
        assert_eq!(a[0], Isa::Portable);
        assert_eq!(*a.last().unwrap(), Isa::best());
        assert!(a.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(Isa::Avx512.at_most_best(), Isa::best());
    }
}
