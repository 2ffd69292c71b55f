//! hlsm-par: 2D elasticity with lattice spring models (linear DLSM and the high-order
//! LSM of Zhao & Zhao 2012) and CST finite elements, assembled into PETSc matrices
//! across MPI ranks. The equations as implemented are in `docs/formulation.md`.
//!
//! # Layers
//!
//! Bottom to top; a module imports only from the layers below it (or its own).
//!
//! 1. [`names`] (enums parsed through one table each), [`show`] (numbers with
//!    significant digits), [`pow2`] (exact scaling by powers of two), [`fnv`] (a hash of bytes), [`geom`] (points, distances,
//!    segments, one linear triangle), [`sparse`] (block sparse rows and their product), [`files`] (inputs read within limits, result paths checked), [`presets`] (the solver presets' PETSc options), [`petsc`] (the only `unsafe`: bindings, RAII
//!    wrappers, the C allocator's trim, free disk space and named pipes), [`error`].
//! 2. [`methods`]: the pure per-triangle kernels: material and springs, B, Bhat, T,
//!    the `fem`, `lsm` and `hlsm` matrices, spectra of a matrix.
//! 3. [`geometry`]: bodies as named boundary loops.
//! 4. [`lattice`]: particles, triangles, bonds; regular, generated and Gmsh lattices.
//! 5. [`fields`]: per-particle strain and stress recovered from a solution, and the
//!    quantities they hold.
//! 6. [`scenes`]: scene files, closed forms, supports; the shipped problems.
//! 7. [`probes`], [`partition`]: sampling against closed forms; METIS and renumbering;
//!    each rank's part of the lattice (`partition::local`).
//! 8. [`solve`]: distributed assembly, constraints, loads, near-null space, the solve;
//!    rows moved between ranks (`solve::exchange`).
//! 9. [`io`]: HDF5, XDMF, JSON, the mesh drawing.
//! 10. [`session`], [`fracture`], [`target`], [`inspect`], [`study`]: solving scenes into
//!     run summaries, fracture runs, runs to a target error, the spectra command, the
//!     verification studies.
//! 11. [`cli`], [`app`]: the command line and the commands.
//!
//! Layers 1-7 are pure and test without MPI.
#![deny(unsafe_code)]
#![warn(missing_docs)]

/// Prints a line to standard output like `println!`, but a closed output (`hlsm-par |
/// head`) is not an error: the run goes on and writes its files. Any other failure
/// (`> /dev/full`) is kept for the exit ([`stdout_failure`]).
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        $crate::say_line(format_args!($($arg)*));
    }};
}

static STDOUT_FAILURE: std::sync::OnceLock<String> = std::sync::OnceLock::new();

/// Writes one line to standard output ([`say!`]).
pub fn say_line(line: std::fmt::Arguments<'_>) {
    use std::io::Write as _;
    if let Err(e) = writeln!(std::io::stdout(), "{line}") {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            let _ = STDOUT_FAILURE.set(e.to_string());
        }
    }
}

/// The first failure to write standard output other than a closed pipe, if any: the
/// run's output was lost, so it ends with an error.
pub fn stdout_failure() -> Option<&'static str> {
    STDOUT_FAILURE.get().map(String::as_str)
}

/// Prints a line to standard error like `eprintln!`, but a closed error output is not
/// an error (`eprintln!` would panic).
#[macro_export]
macro_rules! tell {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod names;
pub mod show;

pub mod error;
pub mod files;
pub mod fnv;
pub mod geom;
#[allow(unsafe_code)]
pub mod petsc;
pub mod pow2;
pub mod presets;
pub mod sparse;

pub mod methods;

pub mod geometry;

pub mod lattice;

pub mod fields;

pub mod scenes;

pub mod partition;
pub mod probes;

pub mod solve;

pub mod io;

pub mod fracture;
pub mod inspect;
pub mod session;
pub mod study;
pub mod target;

pub mod app;
pub mod cli;

pub use error::Error;
