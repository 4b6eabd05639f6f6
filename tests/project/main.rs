//! The project as a user and CI see it: the accuracy gate against the committed reference
//! records, the LAMMPS and Rheolef records, the command line, and the house rules of the source
//! tree.

mod bad_input;
mod cli;
mod dem_lammps;
mod house;
mod rheolef;
mod sweep;
mod validation;
