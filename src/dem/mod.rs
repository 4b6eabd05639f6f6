//! Discrete elements: magnetised spheres forming chains in a fluid (paper §V, BRIEF.md scene 2).
//!
//! mᵢ ü = Fᵐ + Fᶜ + Fᶠ: point-dipole forces ([`dipole`]), normal spring–dashpot contacts
//! without tension against each other and the walls ([`contact`]), Stokes drag in an immobile
//! fluid; moments fixed by the external field or mutual ([`mutual`]), from a magnetisation law
//! ([`magnetization`]). [`system`] evaluates the forces over Verlet lists ([`neighbor`]) with
//! vectorised, deterministic pair loops ([`kernels`]); [`integrate`] advances them (velocity
//! Verlet or overdamped) under a stability guard; [`analysis`] measures the chains; [`scene`]
//! reads the TOML scene; [`run`] drives a run; [`lammps`] speaks LAMMPS; [`study`] finds where
//! the integrators fail and which model the paper's scene needs.

pub mod analysis;
pub mod bench;
pub mod contact;
pub mod dipole;
pub mod implicit;
pub mod integrate;
pub mod kernels;
pub mod lammps;
pub mod ldl;
pub mod magnetization;
pub mod mutual;
pub mod neighbor;
pub mod particles;
pub mod run;
pub mod scene;
pub mod study;
pub mod system;
pub mod team;
