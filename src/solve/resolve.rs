//! Repeated solves of one scene and method while bond pieces break (the fracture path):
//! the stiffness is kept unconstrained beside the solver's matrix, and each solve takes
//! out of it only the triangles whose pieces broke since the last (their new matrix minus
//! their old, into the first assembly's frozen nonzero pattern), copies it into the
//! solver's matrix and constrains that; it starts
//! from the previous solution, and reuses the preconditioner until the iteration count
//! grows past a limit; GAMG then rebuilds keeping its interpolation (unless the command
//! line gives `-pc_gamg_reuse_interpolation`), and a direct solver
//! refactors numerically on its first symbolic factorisation. The Krylov method
//! multiplies with a block copy of the solver's matrix (unless `-hlsm_block_operator
//! false`), which takes the matrix's new values before each solve.

use super::constraints::{self, Taken};
use super::timer::{Phase, Timer};
use super::{
    assemble, block_operator, constrain_into, converged, guards, loads, local_solution,
    operator_name, solver, solver_error, Problem,
};
use crate::error::Error;
use crate::methods::{Method, Model};
use crate::petsc::{BlockOperator, Ksp, Matrix, Petsc, SolveOutcome, Vector};
use mpi::traits::*;
use std::time::Instant;

/// A reused preconditioner is rebuilt once a solve takes more than this many times the
/// iterations of the first solve after the last build (plus [`REUSE_SLACK`]); the
/// default of [`Resolver::reuse_growth`].
pub const REUSE_GROWTH: f64 = 1.5;
/// Iterations a reused preconditioner may add regardless of [`REUSE_GROWTH`].
pub const REUSE_SLACK: usize = 3;

/// One re-solve's result.
pub struct Resolved {
    /// Solution per particle block of this rank's part (owned particles, then ghosts;
    /// [`crate::partition::local::LocalLattice`]'s numbering).
    pub dofs: Vec<f64>,
    /// Krylov iterations (0 when the last solution scaled was the answer).
    pub iterations: usize,
    /// Whether the last solution scaled was the answer (nothing solved).
    pub scaled: bool,
    /// Wall time on this rank (s): reassembly, constraints, set-up and solve.
    pub seconds: f64,
}

/// The solver state carried from one solve to the next.
pub struct Resolver<'p, 'a, C: Communicator> {
    petsc: &'p Petsc,
    timer: &'a Timer<'p>,
    problem: &'a Problem<'a, C>,
    /// Method and material.
    pub model: Model,
    asm: super::assembly::Assembly,
    /// The stiffness with the broken pieces out, before the constraints.
    k: Matrix<'p>,
    /// The solver's matrix: `k` constrained.
    a: Matrix<'p>,
    /// Its block copy, the operator under [`super::BLOCK_OPERATOR`], taken again after
    /// every update of `a`.
    op: Option<BlockOperator<'p>>,
    x: Vector<'p>,
    ksp: Option<Ksp<'p>>,
    forces: Vec<f64>,
    direct: bool,
    rebuild_next: bool,
    fresh_iterations: usize,
    /// Notes of the guards (a redirected solver).
    pub notes: Vec<String>,
    /// Preconditioner builds so far.
    pub builds: usize,
    /// The growth of the iterations past which a reused preconditioner is rebuilt
    /// ([`REUSE_GROWTH`]; 0: rebuilt after every solve of more than [`REUSE_SLACK`]
    /// iterations).
    pub reuse_growth: f64,
    last_factor: f64,
    /// The power of two the system is solved times, fixed at the first solve: a reused
    /// preconditioner was built for it ([`super::constrain_into`]).
    exponent: Option<i32>,
}

impl<'p, 'a, C: Communicator> Resolver<'p, 'a, C> {
    /// Assembles `problem` with `method` into a matrix whose pattern is then frozen.
    pub fn new(
        petsc: &'p Petsc,
        timer: &'a Timer<'p>,
        problem: &'a Problem<'a, C>,
        method: Method,
    ) -> Result<Self, Error> {
        let model = problem.model(method);
        let guard = guards::spurious_modes(&model, problem.allow_spurious_modes);
        let notes = crate::error::agree(problem.world, guard)?
            .into_iter()
            .collect();
        let (mut k, asm) = {
            let _t = timer.scope(Phase::Assemble)?;
            assemble(petsc, problem, &model)?
        };
        k.freeze_pattern()?;
        let mut a = k.duplicate()?;
        a.freeze_pattern()?;
        let (x, _) = Vector::pair_for(&a)?;
        Ok(Resolver {
            petsc,
            timer,
            problem,
            forces: loads::owned_forces(problem.scene, problem.local, method),
            model,
            asm,
            k,
            a,
            op: None,
            x,
            ksp: None,
            direct: false,
            rebuild_next: true,
            fresh_iterations: 0,
            notes,
            builds: 0,
            reuse_growth: REUSE_GROWTH,
            last_factor: 0.0,
            exponent: None,
        })
    }

    /// What the Krylov method multiplies with: `aij` or `block` (the copy).
    pub fn operator(&self) -> &'static str {
        operator_name(self.op.is_some())
    }

    /// Mallocs the matrices have made so far (0: every update hit the pattern).
    pub fn mallocs(&self) -> Result<u64, Error> {
        Ok(self.k.info()?.0 + self.a.info()?.0)
    }

    /// Sets the initial guess of the next solve from `owned` (the rows of this rank's
    /// owned particles, in their local order), the solution at load `factor`.
    pub fn set_guess(&mut self, owned: &[f64], factor: f64) -> Result<(), Error> {
        self.last_factor = factor;
        let (local, bs) = (self.problem.local, self.model.method.dofs_per_particle());
        assert_eq!(owned.len(), local.owned * bs, "rows of the owned particles");
        self.x.write(|v| {
            v.copy_from_slice(owned);
            self.asm.scale.unknowns_to_system(v);
        })?;
        Ok(())
    }

    /// Solves with the supports and loads times `factor`, the bond pieces `intact` (per
    /// triangle of this rank's part) and what `taken` says taken out. `unchanged` says that
    /// `intact` and `taken` are those of the last solve: the system is then the last one
    /// with its right-hand side times `factor / last`, so the last solution scaled solves
    /// it exactly as well as the last solve did (the same relative residual), and it is
    /// the answer, without reassembly or Krylov iterations.
    pub fn solve(
        &mut self,
        factor: f64,
        intact: &[[bool; 3]],
        taken: &Taken,
        unchanged: bool,
    ) -> Result<Resolved, Error> {
        let start = Instant::now();
        let phase = if self.ksp.is_some() {
            Phase::Resolve
        } else {
            Phase::Solve
        };
        let _t = self.timer.scope(phase)?;
        if unchanged && self.ksp.is_some() && self.last_factor > 0.0 {
            let scale = factor / self.last_factor;
            self.x.write(|v| v.iter_mut().for_each(|x| *x *= scale))?;
            self.last_factor = factor;
            return Ok(Resolved {
                dofs: local_solution(self.problem, &self.x, &self.asm.scale)?,
                iterations: 0,
                scaled: true,
                seconds: start.elapsed().as_secs_f64(),
            });
        }
        let (scene, local) = (self.problem.scene, self.problem.local);
        self.asm
            .update(&mut self.k, &self.model, local, |t| intact[t])?;
        self.a.copy_values_from(&self.k)?;
        // The problem is linear in the factor: the last solution scaled is the answer to
        // a new factor if nothing broke, and the best guess if something did.
        if self.last_factor > 0.0 && factor != self.last_factor {
            let scale = factor / self.last_factor;
            self.x.write(|v| v.iter_mut().for_each(|x| *x *= scale))?;
        }
        self.last_factor = factor;
        let method = self.model.method;
        let prescribed = constraints::prescribed_in(scene, method, local, taken, factor);
        let forces: Vec<f64> = self.forces.iter().map(|f| factor * f).collect();
        let mut b = constrain_into(
            self.petsc,
            self.problem,
            &self.asm.scale,
            &mut self.a,
            &mut self.x,
            &forces,
            &prescribed,
            Some(&taken.loose),
            &mut self.exponent,
        )?;
        if let Some(op) = &mut self.op {
            op.refresh(&self.a)?;
        }
        // A failed solve leaves no solution to scale or start from.
        let outcome = self
            .krylov(&mut b)
            .inspect_err(|_| self.last_factor = 0.0)?;
        let dofs = local_solution(self.problem, &self.x, &self.asm.scale)?;
        Ok(Resolved {
            dofs,
            iterations: outcome.iterations,
            scaled: false,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// The solve, reusing the preconditioner unless the last solve grew too slow; a
    /// reused one that fails is rebuilt and the solve repeated once.
    fn krylov(&mut self, b: &mut Vector<'p>) -> Result<SolveOutcome, Error> {
        if self.ksp.is_none() {
            let mut ksp = solver(
                self.petsc,
                self.problem,
                &self.model,
                &self.a,
                &mut self.notes,
            )?;
            self.op = block_operator(self.petsc, &mut ksp, &self.a, true, &mut self.notes)?;
            self.direct = ksp.type_name()? == "preonly";
            ksp.initial_guess_nonzero(!self.direct)?;
            // Unless the command line says otherwise.
            if !self.petsc.has_option("-pc_gamg_reuse_interpolation")? {
                ksp.gamg_reuse_interpolation(true)?;
            }
            self.ksp = Some(ksp);
        }
        let exponent = self.exponent.unwrap_or(0);
        let assembled = self.operator() == operator_name(false);
        let ksp = self.ksp.as_mut().expect("made above");
        // A direct solve with stale factors would be wrong, not slow: always refactor.
        let rebuild = self.direct || self.rebuild_next;
        ksp.reuse_preconditioner(!rebuild)?;
        let petsc = self.petsc;
        // Only the first set-up meets the options' values for the first time: a later
        // failure is the damaged system's, not bad input (which would also remove the
        // run's checkpoints).
        let first = self.builds == 0;
        let error = |e| match solver_error(petsc, e, assembled) {
            Error::Input(m) if !first => Error::Solve(m),
            other => other,
        };
        let mut outcome = ksp.solve(b, &mut self.x, exponent).map_err(error)?;
        let mut built = rebuild;
        if !outcome.converged() && !rebuild {
            ksp.reuse_preconditioner(false)?;
            outcome = ksp.solve(b, &mut self.x, exponent).map_err(error)?;
            built = true;
        }
        let outcome = converged(&self.model, outcome)?;
        if built {
            self.builds += 1;
            self.fresh_iterations = outcome.iterations;
        }
        let limit = (self.reuse_growth * self.fresh_iterations as f64) as usize + REUSE_SLACK;
        self.rebuild_next = outcome.iterations > limit;
        Ok(outcome)
    }
}
