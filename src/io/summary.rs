//! The JSON run summary (schema in the README): `{"runs": [RunSummary, ...], "failed":
//! [FailedRun, ...]}`, one entry per method. Tests read it back into these types.

use serde::{Deserialize, Serialize};

/// The Krylov solve of a run.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct KspSummary {
    /// KSP type that ran.
    #[serde(rename = "type")]
    pub ksp_type: String,
    /// PC type that ran.
    pub pc: String,
    /// Iterations.
    pub iterations: usize,
    /// PETSc's converged reason.
    pub reason: String,
    /// The true relative residual `|b - A x| / |b|` of the constrained system.
    pub true_residual: f64,
    /// The relative tolerance the solve ran with (`-ksp_rtol`).
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// What carried the preconditioner out where its type leaves it open: a
    /// factorisation's package (`mumps`, `petsc`) or hypre's type (`boomeramg`).
    #[serde(default)]
    pub package: Option<String>,
    /// What the Krylov method multiplied with: `aij` (PETSc's matrix) or `block`
    /// (hlsm-par's block copy, `-hlsm_block_operator`).
    #[serde(default = "aij")]
    pub operator: String,
}

/// The tolerance of summaries written before it was recorded: the default.
pub fn default_rtol() -> f64 {
    crate::solve::DEFAULT_RTOL
}

/// The operator of summaries written before it was recorded.
pub fn aij() -> String {
    "aij".into()
}

/// Wall time per phase (seconds, the slowest rank).
#[derive(Serialize, Deserialize, Clone, Debug, Default)]
pub struct Timings {
    /// Building the lattice.
    pub mesh: f64,
    /// Splitting the particle graph (METIS, PT-Scotch or coordinates).
    pub partition: f64,
    /// Spreading the split: renumbering and the split's quality.
    #[serde(default)]
    pub distribute: f64,
    /// Matrix assembly.
    pub assemble: f64,
    /// A second assembly into the same pattern (with `--reassemble`; not in `total`).
    pub reassemble: Option<f64>,
    /// Constraints, preconditioner set-up and solve.
    pub solve: f64,
    /// The part of `solve` before the Krylov iterations: constraints and preconditioner
    /// set-up (not in `total`, which has it in `solve`).
    #[serde(default)]
    pub setup: f64,
    /// Writing the HDF5 and XDMF files.
    pub output: f64,
    /// Sum of the above.
    pub total: f64,
}

/// The largest rank's peak resident memory (MiB) at the end of each phase: the phase
/// where it grows most is the one that sets the run's peak.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default)]
pub struct PhaseMemory {
    /// After building the lattice.
    pub mesh: f64,
    /// After partitioning.
    pub partition: f64,
    /// After distributing.
    pub distribute: f64,
    /// After assembly.
    pub assemble: f64,
    /// After the solve (the preconditioner's hierarchy included).
    pub solve: f64,
    /// After probes and result files.
    pub output: f64,
}

/// How the particles were split over the ranks.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct PartitionSummary {
    /// The partitioner that ran (`metis`, `ptscotch`, `geometric`).
    pub partitioner: String,
    /// The order inside each part (`natural`, `rcm`).
    #[serde(default)]
    pub ordering: String,
    /// Edge cut, ghost fraction, imbalance.
    #[serde(flatten)]
    pub quality: crate::partition::Quality,
}

/// The scene's headline value against its closed form.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct HeadlineSummary {
    /// What it is.
    pub name: String,
    /// Computed value.
    pub value: f64,
    /// Closed-form reference.
    pub reference: f64,
    /// `(value - reference) / |reference|` (not finite, null in the JSON, for a reference
    /// of 0).
    pub rel_error: f64,
}

/// One method's run.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct RunSummary {
    /// Scene name.
    pub scene: String,
    /// `fem`, `lsm` or `hlsm`.
    pub method: String,
    /// Sub-spring layout (hlsm only).
    pub layout: Option<String>,
    /// Sub springs per piece (hlsm only).
    pub subsprings: Option<usize>,
    /// `stress` or `strain`.
    pub plane: String,
    /// MPI ranks.
    pub ranks: usize,
    /// Particles.
    pub particles: usize,
    /// Triangles.
    pub triangles: usize,
    /// Bond pieces (three per triangle).
    pub bond_pieces: usize,
    /// Mean bond length.
    pub mean_bond_length: f64,
    /// Unknowns.
    pub dofs: usize,
    /// Stored matrix nonzeros.
    pub nnz: u64,
    /// Mallocs during assembly (0 with exact preallocation).
    pub assembly_mallocs: u64,
    /// Young's modulus.
    #[serde(rename = "E")]
    pub e: f64,
    /// Poisson's ratio.
    pub nu: f64,
    /// Lattice constant of eq. (27).
    pub alpha2d: f64,
    /// Normal spring stiffness.
    pub kn: f64,
    /// Shear spring stiffness.
    pub ks: f64,
    /// Whether the method's springs have `ks < 0` (they are indefinite; never for fem,
    /// which has no springs).
    pub negative_ks: bool,
    /// The solve.
    pub ksp: KspSummary,
    /// Phase timings.
    pub timings_s: Timings,
    /// Largest resident memory of one rank (MiB).
    pub peak_memory_mib: f64,
    /// The largest rank's peak memory at the end of each phase.
    #[serde(default)]
    pub memory_mib: PhaseMemory,
    /// The largest rank's resident memory at the end of each phase (what it then holds).
    #[serde(default)]
    pub resident_mib: PhaseMemory,
    /// How the particles were split over the ranks.
    #[serde(default)]
    pub partition: Option<PartitionSummary>,
    /// Bits of PETSc's index type in this build (32, or 64 with the feature `petsc64`).
    #[serde(default)]
    pub petsc_index_bits: u32,
    /// Piece springs: `lattice` or `triangle`.
    #[serde(default)]
    pub calibration: String,
    /// Where hlsm's particle strains are evaluated (`centroid`, `particle`, `linear`,
    /// `subsprings`).
    #[serde(default)]
    pub recovery: String,
    /// With `triangle` (lsm, hlsm): how the lattice's triangles fitted.
    #[serde(default)]
    pub fit: Option<crate::methods::calibration::FitCounts>,
    /// The scene's headline value (null if it names none).
    pub headline: Option<HeadlineSummary>,
    /// What the solver guards decided (a redirected solver, a layout run anyway).
    pub notes: Vec<String>,
    /// Spectra of the triangle matrices.
    pub spectrum: SpectrumSummary,
    /// Mesh quality.
    pub mesh: crate::lattice::Quality,
    /// Probe samples with their references.
    pub probes: Vec<crate::probes::ProbeResult>,
    /// Relative L2 displacement error over the body, where the scene has an exact field.
    pub body_l2_error: Option<f64>,
    /// Result files (null when none were written, as in studies).
    pub files: Option<Files>,
}

/// Result file names.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct Files {
    /// HDF5 file.
    pub hdf5: String,
    /// XDMF companion.
    pub xdmf: String,
    /// One CSV per probe.
    pub probes_csv: Vec<String>,
}

/// Spurious modes and negative eigenvalues of the triangle matrices.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct SpectrumSummary {
    /// Zero-energy modes of one (generic) triangle beyond rigid motion and the hlsm
    /// dependence vectors, with this material.
    pub spurious_modes_per_triangle: usize,
    /// The same with a reference material (nu = 0.2): what the sub-spring layout leaves.
    pub layout_spurious_modes: usize,
    /// Distinct triangle shapes in the lattice.
    pub shape_classes: usize,
    /// Shapes analysed (the most common).
    pub classes_checked: usize,
    /// Triangles (in the analysed shapes) whose matrix has a negative eigenvalue.
    pub triangles_with_negative_eigenvalues: usize,
    /// Most negative eigenvalues of one triangle matrix.
    pub max_negative_eigenvalues: usize,
}

/// The whole summary file.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct Summary {
    /// One entry per method that ran to the end, its files written.
    pub runs: Vec<RunSummary>,
    /// The methods that failed (nothing written for them), with the reason.
    #[serde(default)]
    pub failed: Vec<FailedRun>,
}

/// A method whose solve or output failed.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct FailedRun {
    /// `fem`, `lsm` or `hlsm`.
    pub method: String,
    /// Why, as printed.
    pub reason: String,
}

/// Removes the file at `path` if it is a run summary, and gives it; any other file is
/// left (for the summary to replace at the end of a run).
pub fn take_if_summary(path: &std::path::Path) -> Option<Summary> {
    let earlier = std::fs::read(path)
        .ok()
        .and_then(|b| serde_json::from_slice::<Summary>(&b).ok())?;
    let _ = std::fs::remove_file(path);
    Some(earlier)
}

/// Removes from `out` the probe files that `earlier`'s run of `run`'s scene and method
/// wrote and `run` did not (a probe the scene no longer has left its file beside the
/// new results). Only by file name, in `out`: the earlier paths were relative to its
/// own working folder.
pub fn remove_stale_probe_files(out: &std::path::Path, earlier: &Summary, run: &RunSummary) {
    let name = |p: &String| std::path::Path::new(p).file_name().map(|n| n.to_owned());
    let now: Vec<_> = run
        .files
        .iter()
        .flat_map(|f| &f.probes_csv)
        .filter_map(name)
        .collect();
    let stem = format!("{}_{}_", run.scene, run.method);
    let before = earlier
        .runs
        .iter()
        .filter(|r| r.method == run.method && r.scene == run.scene);
    for old in before
        .flat_map(|r| r.files.iter().flat_map(|f| &f.probes_csv))
        .filter_map(name)
    {
        let shown = old.to_string_lossy();
        let ours = shown.starts_with(&stem) && shown.ends_with(".csv");
        if ours && !now.contains(&old) {
            let _ = std::fs::remove_file(out.join(old));
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn only_a_summary_is_removed() {
        let dir = std::env::temp_dir().join(format!("hlsm-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (ours, theirs) = (dir.join("a.json"), dir.join("b.json"));
        std::fs::write(&ours, r#"{"runs": [], "failed": []}"#).unwrap();
        std::fs::write(&theirs, r#"{"notes": "mine"}"#).unwrap();
        assert!(super::take_if_summary(&ours).is_some());
        assert!(super::take_if_summary(&theirs).is_none());
        assert!(!ours.exists());
        assert!(theirs.exists(), "a file that is no summary was removed");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
