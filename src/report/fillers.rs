//! What fills a report section whose run has not written into the report's folder yet: the
//! command, what it writes, and how long it takes. The pages say this instead of showing an
//! empty chart, so that a reader of a fresh `mrbench report` knows which command to run and
//! what it costs.
//!
//! The durations are wall times of the release binary on 2 cores with the project's defaults
//! (the machine the README's times are taken on, busy with a second build), rounded up:
//! `dem study --quick` 25 s, `bench dem` 3¼ min, `bench valve` 34 s, `bench flow` 52 s,
//! `bench mesh` 15 s, `bench field` 15 min (GetDP at 800k DOFs is most of it), `dem study`
//! 7¼ min, `valve` 28–33 s. `dem whole-test --seeds 6` is estimated from its parts, not timed
//! whole: six plain 8 ms runs of 500 000 steps at the 0.29 ms a step `bench dem` measures
//! (6-diameter cutoff), about 2½ min each, then the model's run.

use super::html::esc;

/// A command that writes what a report section draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filler {
    Valve,
    ValveSweep,
    DemStudy,
    DemWholeTest,
    BenchDem,
    BenchField,
    BenchValve,
    BenchFlow,
    BenchMesh,
}

impl Filler {
    /// `mrbench bench FAMILY` for a family name of the gate.
    pub fn bench(family: &str) -> Option<Filler> {
        Some(match family {
            "dem" => Filler::BenchDem,
            "field" => Filler::BenchField,
            "valve" => Filler::BenchValve,
            "flow" => Filler::BenchFlow,
            "mesh" => Filler::BenchMesh,
            _ => return None,
        })
    }

    /// The command line, as the user types it.
    pub fn command(self) -> &'static str {
        match self {
            Filler::Valve => "mrbench valve",
            Filler::ValveSweep => {
                "mrbench valve --design reference/designs/wide_core.toml --sweep channel.gap_mm=0.5,1,2,3 --sweep channel.width_mm=2,5,10,20"
            }
            Filler::DemStudy => "mrbench dem study",
            Filler::DemWholeTest => "mrbench dem whole-test --seeds 6",
            Filler::BenchDem => "mrbench bench dem",
            Filler::BenchField => "mrbench bench field",
            Filler::BenchValve => "mrbench bench valve",
            Filler::BenchFlow => "mrbench bench flow",
            Filler::BenchMesh => "mrbench bench mesh",
        }
    }

    /// How long it takes on 2 cores (module doc), with its quicker variant where there is one.
    pub fn duration(self) -> &'static str {
        match self {
            Filler::Valve => "about 30 s on 2 cores",
            Filler::ValveSweep => "about 3½ min on 2 cores; --shard K/N spreads the designs over N machines",
            Filler::DemStudy => {
                "about 7½ min on 2 cores; <code>mrbench dem study --quick</code>, about 25 s, fills the same sections with coarser sweeps and shorter runs"
            }
            Filler::DemWholeTest => {
                "about 15–20 min on 2 cores the first time (six plain 8 ms runs of 500 000 steps, kept in whole-test-cache), then one run of the model each time"
            }
            Filler::BenchDem => "about 3½ min on 2 cores, LAMMPS included",
            Filler::BenchField => "about 15 min on 2 cores, GetDP included",
            Filler::BenchValve => "about 35 s on 2 cores, GetDP included",
            Filler::BenchFlow => "about 1 min on 2 cores",
            Filler::BenchMesh => "about 15 s on 2 cores, gmsh included",
        }
    }

    /// "Not in this folder yet: `COMMAND` (DURATION) writes `FILE`, WHAT." — one sentence
    /// for a section that has nothing to draw; `file` is where the page looked.
    pub fn sentence(self, file: &str, what: &str) -> String {
        format!(
            "<b>Not in this folder yet.</b> <code>{}</code> ({}) writes <code>{}</code>: {what}.",
            self.command(),
            self.duration(),
            esc(file)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_sentence_names_its_command_and_a_time() {
        for f in [
            Filler::Valve,
            Filler::ValveSweep,
            Filler::DemStudy,
            Filler::DemWholeTest,
            Filler::BenchDem,
            Filler::BenchField,
            Filler::BenchValve,
            Filler::BenchFlow,
            Filler::BenchMesh,
        ] {
            let s = f.sentence("reports/x.json", "the x");
            assert!(s.contains(f.command()) && s.contains("on 2 cores") && s.contains("reports/x.json"), "{s}");
            assert!(f.duration().starts_with("about"), "{f:?}: {}", f.duration());
        }
    }
}
