//! Valve-mode flow models: rheology laws, the slit (Buckingham and modified Buckingham with
//! any yield profile across the gap), the MR-fluid yield law τ0(B), and Rheolef's Mosolov
//! solver run on the duct's own meshes.

pub mod annulus;
pub mod duct;
pub mod fluid;
pub mod rheolef;
pub mod rheology;
pub mod slit;
