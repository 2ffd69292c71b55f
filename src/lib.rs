//! hlsm-par: 2D elasticity with lattice spring models (linear DLSM and the high-order
//! LSM of Zhao & Zhao 2012) and CST finite elements, assembled into PETSc matrices
//! across MPI ranks.
//!
//! Pure numerical kernels (`methods`, `lattice`, `fields`) are separate from the
//! parallel plumbing (`partition`, `solve`, `petsc`), so they test without MPI.

pub mod app;
pub mod cli;
pub mod error;
pub mod fields;
pub mod geometry;
pub mod inspect;
pub mod io;
pub mod lattice;
pub mod methods;
pub mod partition;
pub mod petsc;
pub mod probes;
pub mod scenes;
pub mod session;
pub mod solve;
pub mod study;

pub use error::Error;
