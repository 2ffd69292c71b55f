//! One linear elastic solve of a scene with one method on all MPI ranks.

pub mod assembly;
pub mod constraints;
pub mod dense;
pub mod guards;
pub mod loads;
pub mod nearnull;

use crate::error::Error;
use crate::lattice::Adjacency;
use crate::methods::{Method, Model};
use crate::partition::Distribution;
use crate::petsc::{
    IndexSet, Int, Ksp, KspSettings, LogStage, Matrix, Petsc, SolveOutcome, Vector,
};
use crate::scenes::Scene;
use mpi::datatype::PartitionMut;
use mpi::traits::*;
use std::time::Instant;

/// The default solver: conjugate gradients with algebraic multigrid.
pub const DEFAULT_KSP: &str = "cg";
/// The default preconditioner.
pub const DEFAULT_PC: &str = "gamg";
/// The default relative residual tolerance.
pub const DEFAULT_RTOL: f64 = 1e-10;
/// The default GAMG strength threshold (PETSc's is 0): fewer iterations on the beam at
/// the same wall time; on the cantilever more for hlsm, but not more wall time (README,
/// Benchmark; `-pc_gamg_threshold` overrides it).
pub const DEFAULT_GAMG_THRESHOLD: f64 = 0.01;

/// The default solver, which PETSc options override.
pub const DEFAULT_SOLVER: KspSettings<'static> = KspSettings {
    ksp_type: DEFAULT_KSP,
    pc_type: DEFAULT_PC,
    rtol: DEFAULT_RTOL,
    gamg_threshold: DEFAULT_GAMG_THRESHOLD,
};

/// The PETSc log stages of a run, one per phase.
pub struct Stages<'p> {
    /// Building the lattice.
    pub mesh: LogStage<'p>,
    /// METIS and renumbering.
    pub partition: LogStage<'p>,
    /// Matrix assembly.
    pub assemble: LogStage<'p>,
    /// Boundary conditions, preconditioner set-up and Krylov solve.
    pub solve: LogStage<'p>,
    /// Writing results.
    pub output: LogStage<'p>,
}

impl<'p> Stages<'p> {
    /// Registers the stages.
    pub fn register(petsc: &'p Petsc) -> crate::petsc::Result<Self> {
        Ok(Stages {
            mesh: petsc.stage("mesh")?,
            partition: petsc.stage("partition")?,
            assemble: petsc.stage("assemble")?,
            solve: petsc.stage("solve")?,
            output: petsc.stage("output")?,
        })
    }
}

/// Everything a solve shares between methods: the scene and how it is split.
pub struct Problem<'a, C: Communicator> {
    /// The scene.
    pub scene: &'a Scene,
    /// Particle graph.
    pub adjacency: &'a Adjacency,
    /// Particle ownership.
    pub dist: &'a Distribution,
    /// The communicator PETSc runs on.
    pub world: &'a C,
    /// Assemble a second time into the same pattern and time it (the fracture path).
    pub reassemble: bool,
    /// Run hlsm layouts with spurious zero-energy modes anyway.
    pub allow_spurious_modes: bool,
    /// Apply the solver guards (redirect CG on indefinite matrices).
    pub solver_guard: bool,
}

/// The result of one solve, the same on every rank.
pub struct Solution {
    /// Method and material data.
    pub model: Model,
    /// Solution per particle block, original particle numbering.
    pub dofs: Vec<f64>,
    /// How the Krylov solve ended.
    pub outcome: SolveOutcome,
    /// Mallocs during assembly (must be 0).
    pub assembly_mallocs: f64,
    /// Stored nonzeros.
    pub nnz: f64,
    /// Global number of unknowns.
    pub dof_count: usize,
    /// Wall time of assembly (s, this rank).
    pub assemble_s: f64,
    /// Wall time of a second assembly into the same pattern, if asked for (s, this rank).
    pub reassemble_s: Option<f64>,
    /// Wall time of constraints, preconditioner set-up and solve (s, this rank).
    pub solve_s: f64,
    /// What the guards decided (a redirected solver, a layout run anyway).
    pub notes: Vec<String>,
}

/// Assembles and solves `problem` with `method`.
pub fn solve<C: Communicator>(
    petsc: &Petsc,
    stages: &Stages<'_>,
    problem: &Problem<'_, C>,
    method: Method,
) -> Result<Solution, Error> {
    let Problem {
        scene,
        adjacency,
        dist,
        world,
        reassemble,
        allow_spurious_modes,
        solver_guard,
    } = *problem;
    let rank = world.rank() as usize;
    let lattice = &scene.lattice;
    let model = Model::new(method, scene.material, lattice.alpha2d());
    let mut notes: Vec<String> = guards::spurious_modes(&model, allow_spurious_modes)?
        .into_iter()
        .collect();
    let bs = method.dofs_per_particle();
    let owned = dist.owned(rank);

    let t0 = Instant::now();
    let (mut a, mallocs, nnz, reassemble_s) = stages.assemble.run(|| -> Result<_, Error> {
        let asm = assembly::Assembly::new(lattice, adjacency, dist, rank);
        let mut a = Matrix::preallocated(petsc, owned.len(), bs, &asm.diag, &asm.offdiag)?;
        asm.add_to(&mut a, &model, lattice, dist)?;
        a.assemble()?;
        let mut reassemble_s = None;
        if reassemble {
            let t = Instant::now();
            a.zero_entries()?;
            asm.add_to(&mut a, &model, lattice, dist)?;
            a.assemble()?;
            reassemble_s = Some(t.elapsed().as_secs_f64());
        }
        let (mallocs, nnz) = a.info()?;
        Ok((a, mallocs, nnz, reassemble_s))
    })?;
    let assemble_s = t0.elapsed().as_secs_f64() - reassemble_s.unwrap_or(0.0);

    let t1 = Instant::now();
    let (x, outcome) = stages.solve.run(|| -> Result<_, Error> {
        let (mut x, mut b) = Vector::pair_for(&a)?;
        let forces = loads::nodal_forces(scene, method);
        let first_row = owned.start * bs;
        b.write(|v| {
            for (k, new) in owned.clone().enumerate() {
                let old = dist.old_of_new[new];
                v[k * bs..(k + 1) * bs].copy_from_slice(&forces[old * bs..(old + 1) * bs]);
            }
        })?;
        let mut rows: Vec<Int> = Vec::new();
        let mut values = Vec::new();
        for p in constraints::prescribed(scene, method) {
            let new = dist.new_of_old[p.particle];
            if owned.contains(&new) {
                rows.push((new * bs + p.component.index()) as Int);
                values.push(p.value);
            }
        }
        x.write(|v| {
            for (&r, &val) in rows.iter().zip(&values) {
                v[r as usize - first_row] = val;
            }
        })?;
        let diag = a.diagonal_mean()?;
        a.zero_rows_columns(&IndexSet::general(petsc, &rows)?, diag, &x, &mut b)?;
        let near_null = nearnull::rigid_body_modes(petsc, lattice, dist, rank, bs)?;
        a.set_near_null_space(&near_null)?;
        let mut ksp = Ksp::new(petsc, &a, &DEFAULT_SOLVER)?;
        if solver_guard {
            let explicit = petsc.has_option("-ksp_type")?;
            if let guards::KspDecision::DirectSolve { note } =
                guards::krylov_for(&model, &ksp.type_name()?, explicit)?
            {
                ksp.use_mumps_lu()?;
                notes.push(note);
            }
        }
        let outcome = ksp.solve(&b, &mut x)?;
        if !outcome.converged() {
            return Err(Error::Solve(format!(
                "{} method: KSP {} with PC {} diverged after {} iterations: {} (no result written)",
                method.name(),
                outcome.ksp_type,
                outcome.pc_type,
                outcome.iterations,
                outcome.reason
            )));
        }
        Ok((x, outcome))
    })?;
    let solve_s = t1.elapsed().as_secs_f64();

    let dofs = gather(world, &x, dist, bs)?;
    Ok(Solution {
        model,
        dofs,
        outcome,
        assembly_mallocs: mallocs,
        nnz,
        dof_count: lattice.points.len() * bs,
        assemble_s,
        reassemble_s,
        solve_s,
        notes,
    })
}

/// The whole distributed vector on every rank, in original particle numbering.
fn gather<C: Communicator>(
    world: &C,
    x: &Vector<'_>,
    dist: &Distribution,
    bs: usize,
) -> Result<Vec<f64>, Error> {
    let local = x.read(|v| v.to_vec())?;
    let n = dist.old_of_new.len();
    let counts: Vec<i32> = dist
        .offsets
        .windows(2)
        .map(|w| ((w[1] - w[0]) * bs) as i32)
        .collect();
    let displs: Vec<i32> = dist.offsets[..dist.offsets.len() - 1]
        .iter()
        .map(|&o| (o * bs) as i32)
        .collect();
    let mut by_new = vec![0.0; n * bs];
    {
        let mut part = PartitionMut::new(&mut by_new[..], counts, displs);
        world.all_gather_varcount_into(&local[..], &mut part);
    }
    let mut by_old = vec![0.0; n * bs];
    for (new, &old) in dist.old_of_new.iter().enumerate() {
        by_old[old * bs..(old + 1) * bs].copy_from_slice(&by_new[new * bs..(new + 1) * bs]);
    }
    Ok(by_old)
}
