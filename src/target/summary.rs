//! A target run's JSON summary (`OUT/SCENE_target.json`).

use crate::io::summary::RunSummary;
use serde::Serialize;

/// How a method's sequence ended.
#[derive(Serialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// A level's trusted estimate is at most the target.
    Reached,
    /// The sequence cannot be trusted (see `reasons`); stopped.
    NotTrusted,
    /// The next level would pass the particle limit.
    ParticleLimit,
    /// Ran the first two levels for `--method auto` and was not chosen.
    NotChosen,
    /// A solve failed (see `reasons`).
    Failed,
}

/// One level of a method's sequence.
#[derive(Serialize, Clone, Debug)]
pub struct LevelSummary {
    /// The lattice size asked for.
    pub lattice_size: f64,
    /// The lattice's mean bond length (the `h` of the extrapolation).
    pub mean_bond_length: f64,
    /// Particles.
    pub particles: usize,
    /// DOFs.
    pub dofs: usize,
    /// The probe's value (a point probe), or the RMS of the samples every level of the
    /// sequence has (a line: see [`Sequence::common_samples`]).
    pub value: f64,
    /// The samples of this level's lattice (one for a point probe).
    pub values: Vec<f64>,
    /// The order observed from this level and the two before it.
    pub observed_order: Option<f64>,
    /// The estimated relative error when this level was the newest (none before the
    /// third level, and none where `diagnosis` says why not).
    pub estimated_error: Option<f64>,
    /// Where `diagnosis` distrusts it: the number the extrapolation would have given.
    pub untrusted_estimate: Option<f64>,
    /// The estimated relative error against the sequence's last extrapolation.
    pub final_estimated_error: Option<f64>,
    /// The relative error against the probe's closed form, where the scene has one.
    pub true_error: Option<f64>,
    /// Why this level's estimate is not to be trusted.
    pub diagnosis: Option<String>,
    /// This level and the two before agree within the solver's resolution: the quantity
    /// does not change with the lattice, and the estimate is their largest difference.
    pub resolved: bool,
    /// Krylov iterations.
    pub iterations: usize,
    /// Wall time of the level: mesh, partition, assembly, solve and output (s).
    pub wall_s: f64,
}

/// One method's sequence.
#[derive(Serialize, Clone, Debug)]
pub struct Sequence {
    /// `fem`, `lsm` or `hlsm`.
    pub method: String,
    /// The order its error is expected to fall at for this quantity.
    pub expected_order: f64,
    /// The levels, coarsest first.
    pub levels: Vec<LevelSummary>,
    /// The samples every level has, which the extrapolation and each level's `value` are
    /// of (a line probe's samples outside one level's lattice are left out of all).
    pub common_samples: usize,
    /// How it ended.
    pub verdict: Verdict,
    /// Why it ended so (for anything but `reached`).
    pub reasons: Vec<String>,
    /// The index of the level that reached the target.
    pub chosen_level: Option<usize>,
    /// The extrapolated value (norm of the samples for a line) from the last three levels.
    pub extrapolated: Option<f64>,
    /// The extrapolated samples.
    pub extrapolated_values: Option<Vec<f64>>,
    /// Wall time of all levels (s).
    pub sequence_wall_s: f64,
    /// Wall time of the last level (s).
    pub final_wall_s: f64,
    /// `sequence_wall_s / final_wall_s`: at most 2 when each level has twice the DOFs
    /// of the one before and the solver scales linearly.
    pub cost_ratio: f64,
    /// The run summary of the last level (its result files are in the output folder).
    pub final_run: Option<RunSummary>,
}

/// `--method auto`'s prediction for one method, from its first two levels.
#[derive(Serialize, Clone, Debug)]
pub struct Prediction {
    /// The method.
    pub method: String,
    /// Estimated error of the second level (two-level Richardson, expected order; null
    /// where the quantity is zero).
    pub error_at_second_level: Option<f64>,
    /// The first level predicted to reach the target (index).
    pub level: usize,
    /// Its predicted mean bond length.
    pub mean_bond_length: f64,
    /// Its predicted particles.
    pub particles: f64,
    /// Predicted wall time of the whole sequence to that level (s): its work (nonzeros
    /// times iterations, each later level twice the one before) at the seconds per work
    /// unit measured over every method's second level.
    pub sequence_wall_s: f64,
    /// Whether that level is within the particle limit.
    pub within_limit: bool,
    /// The error predicted at that level.
    pub error_at_level: Option<f64>,
}

/// What `--method auto` predicted and chose.
#[derive(Serialize, Clone, Debug)]
pub struct AutoChoice {
    /// Every method's prediction.
    pub predictions: Vec<Prediction>,
    /// The method chosen (cheapest predicted within the limit).
    pub chosen: String,
    /// What happened: the level the chosen method reached the target at (null if not).
    pub reached_level: Option<usize>,
    /// What happened: the chosen method's measured sequence wall time (s).
    pub sequence_wall_s: f64,
}

/// The summary of a target run.
#[derive(Serialize, Clone, Debug)]
pub struct TargetSummary {
    /// Scene name.
    pub scene: String,
    /// The probe the target is on.
    pub probe: String,
    /// Its quantity.
    pub quantity: String,
    /// Point or line.
    pub shape: String,
    /// The target relative error.
    pub target_error: f64,
    /// Lattice size ratio between levels.
    pub ratio: f64,
    /// `--target-error-anyway`.
    pub anyway: bool,
    /// The particle limit.
    pub max_particles: usize,
    /// MPI ranks.
    pub ranks: usize,
    /// What the scene says about the quantity before solving (a singular quantity).
    pub singular: Option<String>,
    /// Every method's sequence.
    pub sequences: Vec<Sequence>,
    /// `--method auto`.
    pub auto: Option<AutoChoice>,
    /// Wall time of the whole run (s).
    pub total_s: f64,
}
