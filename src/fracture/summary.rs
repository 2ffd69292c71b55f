//! The JSON summary of a fracture run (schema in the README): `{"runs": [FractureRun,
//! ...], "failed": [FailedRun, ...]}`, one entry per method. Tests read it back.

use serde::{Deserialize, Serialize};

/// A load-deflection curve.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Curve {
    /// Applied displacement at the loaded point (positive in its direction).
    pub deflection: Vec<f64>,
    /// Reaction there (N per unit thickness, positive when the body pushes back).
    pub load: Vec<f64>,
}

/// Where the broken units are, in breaking order.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Broken {
    /// Unit number (bond or element).
    pub unit: Vec<usize>,
    /// x of the bond's midpoint or the element's centroid.
    pub x: Vec<f64>,
    /// y of the same.
    pub y: Vec<f64>,
}

/// What the re-solves cost against the first solve (seconds, slowest rank), counted over
/// the solves of this process: a resumed run's first solve is its first after the
/// restart.
#[derive(Serialize, Deserialize, Clone, Debug, Default)]
pub struct FractureCost {
    /// The first solve: assembly, constraints, preconditioner set-up and solve.
    pub first_solve_s: f64,
    /// Mean of the later solves (each reassembles, constrains and solves).
    pub mean_resolve_s: f64,
    /// `mean_resolve_s / first_solve_s`.
    pub resolve_ratio: f64,
    /// Iterations of the first solve.
    pub first_iterations: usize,
    /// Mean iterations of the later solves.
    pub mean_resolve_iterations: f64,
    /// The later solves that follow a breaking (the others only change the load: the
    /// scaled previous solution is their answer, without a Krylov solve).
    #[serde(default)]
    pub after_break: ResolveMeans,
    /// The later solves answered by the last solution scaled (nothing broke since the
    /// last solve: the problem is linear in the load).
    #[serde(default)]
    pub scaled_solves: usize,
    /// Preconditioner builds (the first included).
    pub preconditioner_builds: usize,
    /// What the Krylov method multiplies with: `aij` (PETSc's matrix) or `block`
    /// (hlsm-par's block copy, `-hlsm_block_operator`); none where this process solved
    /// nothing (a finished checkpoint continued).
    #[serde(default = "aij")]
    pub operator: Option<String>,
    /// Matrix mallocs over all (re)assemblies (0: the first pattern every time).
    pub mallocs: u64,
    /// The whole fracture run, with output.
    pub total_s: f64,
    /// The largest rank's peak resident memory by the end of the run (MiB; the
    /// process's peak, so a run after another in one process includes the other's).
    #[serde(default)]
    pub peak_memory_mib: f64,
}

/// The means over one kind of re-solve.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct ResolveMeans {
    /// Solves.
    pub solves: usize,
    /// Mean wall time (s, slowest rank).
    pub mean_s: f64,
    /// `mean_s / first_solve_s`.
    pub ratio: f64,
    /// Mean Krylov iterations.
    pub mean_iterations: f64,
}

/// The mechanisms of the damaged lattice at the end of a run.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct MechanismsAtEnd {
    /// Independent modes without energy found in the held bodies (loose fragments'
    /// free motions are searched no more).
    pub modes: usize,
    /// The DOFs pinned against them, `[particle, component]` (component: the index in
    /// the particle's block, ux uy exx eyy).
    pub pinned: Vec<[usize; 2]>,
}

/// One method's fracture run.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct FractureRun {
    /// Scene name.
    pub scene: String,
    /// `fem`, `lsm` or `hlsm`.
    pub method: String,
    /// `all`, `critical` or `event`.
    pub strategy: String,
    /// MPI ranks.
    pub ranks: usize,
    /// Particles.
    pub particles: usize,
    /// Mean bond length `l*`.
    pub mean_bond_length: f64,
    /// `bonds` or `elements`.
    pub units: String,
    /// Number of units.
    pub unit_count: usize,
    /// Tensile strength.
    pub tensile_strength: f64,
    /// A unit's limit: an elongation `l* sigma_t / E` (bonds) or `sigma_t` (elements).
    pub limit: f64,
    /// Largest load (positive).
    pub peak_load: f64,
    /// Deflection at it (positive in the prescribed direction).
    pub deflection_at_peak: f64,
    /// Units broken.
    pub broken_pieces: usize,
    /// Load steps (or events) done.
    pub steps: usize,
    /// Solves after the first.
    pub resolves: usize,
    /// Whether the run continued from a checkpoint.
    pub resumed: bool,
    /// The load-deflection curve.
    pub curve: Curve,
    /// The broken units in breaking order.
    pub broken: Broken,
    /// The step log.
    pub step_log: Vec<super::StepLog>,
    /// Fragments cut loose and taken out of the solve.
    pub fragments: Vec<super::Fragment>,
    /// The mechanisms found and pinned.
    #[serde(default)]
    pub mechanisms: MechanismsAtEnd,
    /// Cost of the solves.
    pub cost: FractureCost,
    /// Notes of the solver guards.
    pub notes: Vec<String>,
    /// How the particles were split over the ranks and ordered.
    #[serde(default)]
    pub partition: Option<crate::io::summary::PartitionSummary>,
    /// Piece springs: `lattice` or `triangle`.
    #[serde(default)]
    pub calibration: String,
    /// The files written.
    pub files: Vec<String>,
}

/// The JSON summary of a fracture run.
#[derive(Serialize, Deserialize, Clone, Debug, Default)]
pub struct FractureSummary {
    /// One per method that ran.
    pub runs: Vec<FractureRun>,
    /// Methods that failed, with the reason.
    pub failed: Vec<crate::io::summary::FailedRun>,
}

/// The operator of a summary written before the field existed.
fn aij() -> Option<String> {
    Some(crate::io::summary::aij())
}
