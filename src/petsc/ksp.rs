//! Krylov solvers and their preconditioners.

use super::{check, cstring, ffi, read_cstr, BlockOperator, Matrix, Petsc, Result, Vector};
use std::marker::PhantomData;

/// How far (a power of two) a right-hand side's largest entry may lie from 1 before
/// [`Ksp::solve`] scales the system: `2^128` is about 3.4e38.
const RHS_RANGE: i32 = 128;

/// A PETSc `KSP` with its `PC`.
pub struct Ksp<'p> {
    raw: ffi::KSP,
    /// A set-up or solve failed: the solver is never destroyed. PETSc 3.18 crashed (a
    /// segmentation fault in `KSPReset`'s `VecDestroy`) destroying a GAMG whose coarse
    /// solver failed its set-up (`-mg_coarse_sub_pc_factor_levels -1`).
    failed: bool,
    _p: PhantomData<&'p Petsc>,
}

/// How a solve ended.
#[derive(Clone, Debug)]
pub struct SolveOutcome {
    /// KSP type that ran (after options).
    pub ksp_type: String,
    /// PC type that ran.
    pub pc_type: String,
    /// Iterations taken.
    pub iterations: usize,
    /// PETSc's converged reason code (negative: diverged).
    pub reason_code: i32,
    /// PETSc's name of the reason, e.g. `CONVERGED_RTOL`.
    pub reason: String,
    /// The true relative residual `|b - A x| / |b|` (`|A x|` when `b = 0`), computed
    /// after the solve: what the reason claims, checked.
    pub true_residual: f64,
    /// The relative tolerance the solve ran with (`-ksp_rtol`).
    pub rtol: f64,
    /// What carried the preconditioner out, where its type leaves it open: a factorisation's
    /// package (`mumps`, `petsc`) or hypre's preconditioner (`boomeramg`).
    pub package: Option<String>,
}

impl SolveOutcome {
    /// Whether PETSc reports convergence.
    pub fn converged(&self) -> bool {
        self.reason_code > 0
    }
}

/// A solver's defaults, before the options database overrides them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KspSettings<'a> {
    /// Krylov method (`-ksp_type`).
    pub ksp_type: &'a str,
    /// Preconditioner (`-pc_type`).
    pub pc_type: &'a str,
    /// Relative residual tolerance (`-ksp_rtol`).
    pub rtol: f64,
    /// GAMG strength threshold, used when the PC is GAMG (`-pc_gamg_threshold`).
    pub gamg_threshold: f64,
}

impl<'p> Ksp<'p> {
    /// A solver for `a` with `settings`, then overridden by the options database
    /// (`-ksp_type`, `-pc_type`, `-pc_gamg_threshold`, ...).
    pub fn new(petsc: &'p Petsc, a: &Matrix<'p>, settings: &KspSettings<'_>) -> Result<Self> {
        let mut raw = std::ptr::null_mut();
        let (kt, pt) = (cstring(settings.ksp_type), cstring(settings.pc_type));
        let (rtol, gamg_threshold) = (settings.rtol, settings.gamg_threshold);
        // SAFETY: new object on PETSc's communicator; PETSc copies the type names.
        unsafe {
            check(ffi::KSPCreate(petsc.comm(), &mut raw))?;
            let ksp = Ksp {
                raw,
                failed: false,
                _p: PhantomData,
            };
            check(ffi::KSPSetOperators(raw, a.raw, a.raw))?;
            check(ffi::KSPSetType(raw, kt.as_ptr()))?;
            let mut pc = std::ptr::null_mut();
            check(ffi::KSPGetPC(raw, &mut pc))?;
            check(ffi::PCSetType(pc, pt.as_ptr()))?;
            let mut threshold = [gamg_threshold];
            check(ffi::PCGAMGSetThreshold(pc, threshold.as_mut_ptr(), 1))?;
            // No absolute tolerance (PETSc's is 1e-50) unless `-ksp_atol` sets one: the
            // preconditioned residual of a well-posed problem in small units (a load of
            // 1e-45, or E = 1e99) starts below 1e-50, and the solve stopped before its
            // first iteration.
            check(ffi::KSPSetTolerances(raw, rtol, 0.0, -2.0, -2))?;
            check(ffi::KSPSetFromOptions(raw))?;
            Ok(ksp)
        }
    }

    /// Multiplies with `op`, a copy of `a`, instead of `a`: in the Krylov method and,
    /// under multigrid (`gamg`, `mg`) and `use_amat`, on its finest level
    /// (`PCSetUseAmat`); the preconditioner is still built from `a`, and the true
    /// residual of a solve is still that of `a`.
    pub fn use_operator(
        &mut self,
        op: &BlockOperator<'p>,
        a: &Matrix<'p>,
        use_amat: bool,
    ) -> Result<()> {
        // SAFETY: valid solver and matrices of one layout; PETSc takes references.
        unsafe { check(ffi::KSPSetOperators(self.raw, op.raw, a.raw))? };
        if use_amat && matches!(self.pc_type()?.as_str(), "gamg" | "mg") {
            // SAFETY: valid solver and its preconditioner.
            unsafe { check(ffi::PCSetUseAmat(self.pc()?, 1))? };
        }
        Ok(())
    }

    fn pc(&self) -> Result<ffi::PC> {
        let mut pc = std::ptr::null_mut();
        // SAFETY: valid solver; PETSc returns its preconditioner.
        check(unsafe { ffi::KSPGetPC(self.raw, &mut pc) })?;
        Ok(pc)
    }

    /// The PC type now set (after options).
    pub fn pc_type(&self) -> Result<String> {
        let mut pt: ffi::PCType = std::ptr::null();
        // SAFETY: valid preconditioner; PETSc returns a static string.
        check(unsafe { ffi::PCGetType(self.pc()?, &mut pt) })?;
        Ok(read_cstr(pt))
    }

    /// The KSP type now set (after options).
    pub fn type_name(&self) -> Result<String> {
        let mut kt: ffi::KSPType = std::ptr::null();
        // SAFETY: valid solver; PETSc returns a static string.
        check(unsafe { ffi::KSPGetType(self.raw, &mut kt) })?;
        Ok(read_cstr(kt))
    }

    /// Replaces the solver by a direct one: MUMPS LU (`-ksp_type preonly -pc_type lu
    /// -pc_factor_mat_solver_type mumps`), safe for symmetric indefinite systems.
    pub fn use_mumps_lu(&mut self) -> Result<()> {
        let mut pc = std::ptr::null_mut();
        // SAFETY: valid solver; PETSc copies the type names.
        unsafe {
            check(ffi::KSPSetType(
                self.raw,
                ffi::KSPPREONLY.as_ptr() as *const _,
            ))?;
            check(ffi::KSPGetPC(self.raw, &mut pc))?;
            check(ffi::PCSetType(pc, ffi::PCLU.as_ptr() as *const _))?;
            check(ffi::PCFactorSetMatSolverType(
                pc,
                ffi::MATSOLVERMUMPS.as_ptr() as *const _,
            ))
        }
    }

    /// Keeps the preconditioner when the matrix changes (`KSPSetReusePreconditioner`):
    /// the next solves use the one built last until this is turned off.
    pub fn reuse_preconditioner(&mut self, reuse: bool) -> Result<()> {
        // SAFETY: valid solver.
        check(unsafe { ffi::KSPSetReusePreconditioner(self.raw, reuse.into()) })
    }

    /// Starts from the vector passed to [`Ksp::solve`] instead of zero.
    pub fn initial_guess_nonzero(&mut self, nonzero: bool) -> Result<()> {
        // SAFETY: valid solver.
        check(unsafe { ffi::KSPSetInitialGuessNonzero(self.raw, nonzero.into()) })
    }

    /// For GAMG: rebuilding the preconditioner keeps the interpolation and recomputes only
    /// the coarse operators (`PCGAMGSetReuseInterpolation`); other PCs ignore it.
    pub fn gamg_reuse_interpolation(&mut self, reuse: bool) -> Result<()> {
        let mut pc = std::ptr::null_mut();
        // SAFETY: valid solver; the call is a no-op for a PC that is not GAMG.
        unsafe {
            check(ffi::KSPGetPC(self.raw, &mut pc))?;
            check(ffi::PCGAMGSetReuseInterpolation(pc, reuse.into()))
        }
    }

    /// Discards the preconditioner's data, so the next set-up starts from scratch.
    pub fn reset_preconditioner(&mut self) -> Result<()> {
        let mut pc = std::ptr::null_mut();
        // SAFETY: valid solver; PCReset keeps the PC's type and options.
        unsafe {
            check(ffi::KSPGetPC(self.raw, &mut pc))?;
            check(ffi::PCReset(pc))
        }
    }

    /// Sets up the preconditioner now (else the first solve does).
    pub fn set_up(&mut self) -> Result<()> {
        // SAFETY: valid solver with its operator set.
        let done = check(unsafe { ffi::KSPSetUp(self.raw) });
        self.failed |= done.is_err();
        done
    }

    /// Solves `A x = b`, a system its caller scaled by `2^scaled` on both sides (0: not
    /// scaled); the outcome says whether it converged. A right-hand side far from 1
    /// (largest entry beyond `2^RHS_RANGE` or below its inverse) is solved times the
    /// power of two that brings it near 1, and `b` and `x` scaled back: CG's dot
    /// products of such a system under- or overflow (a right-hand side of about 1e-200
    /// stopped at 0 iterations with a zero field, 1e-155 failed). Powers of two scale
    /// exactly, so the solution is the same. The absolute tolerance is scaled as the
    /// norm it bounds is (`Ksp::atol_exponent`), so that it means what it says for the
    /// system as given.
    pub fn solve(
        &mut self,
        b: &mut Vector<'p>,
        x: &mut Vector<'p>,
        scaled: i32,
    ) -> Result<SolveOutcome> {
        let k = crate::pow2::exponent_to_unit(b.max_abs()?, RHS_RANGE);
        if k == 0 && scaled == 0 {
            return self.solve_as_is(b, x);
        }
        let atol = self.atol()?;
        let factor = 2f64.powf(self.atol_exponent(k, scaled)?);
        self.set_atol(atol * factor)?;
        b.scale_by_power_of_two(k)?;
        x.scale_by_power_of_two(k)?;
        let outcome = self.solve_as_is(b, x);
        b.scale_by_power_of_two(-k)?;
        x.scale_by_power_of_two(-k)?;
        self.set_atol(atol)?;
        outcome
    }

    fn solve_as_is(&mut self, b: &Vector<'p>, x: &mut Vector<'p>) -> Result<SolveOutcome> {
        let mut its = 0;
        let mut reason: ffi::KSPConvergedReason = 0;
        let mut reason_str: *const std::ffi::c_char = std::ptr::null();
        let mut kt: ffi::KSPType = std::ptr::null();
        let mut pt: ffi::PCType = std::ptr::null();
        let mut pc = std::ptr::null_mut();
        // SAFETY: valid solver and vectors; PETSc returns static strings.
        unsafe {
            let solved = check(ffi::KSPSolve(self.raw, b.raw, x.raw));
            self.failed |= solved.is_err();
            solved?;
            check(ffi::KSPGetIterationNumber(self.raw, &mut its))?;
            check(ffi::KSPGetConvergedReason(self.raw, &mut reason))?;
            check(ffi::KSPGetConvergedReasonString(self.raw, &mut reason_str))?;
            check(ffi::KSPGetType(self.raw, &mut kt))?;
            check(ffi::KSPGetPC(self.raw, &mut pc))?;
            check(ffi::PCGetType(pc, &mut pt))?;
        }
        let pc_type = read_cstr(pt);
        let mut package: *const std::ffi::c_char = std::ptr::null();
        // SAFETY: `pc` is the solver's, of the type asked; PETSc returns static strings.
        unsafe {
            match pc_type.as_str() {
                "lu" | "cholesky" | "ilu" | "icc" => {
                    check(ffi::PCFactorGetMatSolverType(pc, &mut package))?
                }
                "hypre" => check(ffi::PCHYPREGetType(pc, &mut package))?,
                _ => {}
            }
        }
        Ok(SolveOutcome {
            ksp_type: read_cstr(kt),
            package: (!package.is_null()).then(|| read_cstr(package)),
            pc_type,
            iterations: its as usize,
            reason_code: reason,
            reason: read_cstr(reason_str),
            true_residual: self.true_residual(b, x)?,
            rtol: self.rtol()?,
        })
    }

    /// `|b - A x| / |b|` (`|A x|` when `b = 0`) with the solver's assembled matrix `A`
    /// (the preconditioner's: the operator may be a copy of it, [`Ksp::use_operator`],
    /// which this then checks).
    fn true_residual(&self, b: &Vector<'p>, x: &Vector<'p>) -> Result<f64> {
        let mut a = std::ptr::null_mut();
        let mut r = std::ptr::null_mut();
        let (mut rn, mut bn) = (0.0, 0.0);
        // SAFETY: valid solver with its operator set, vectors of its layout; `r` is
        // destroyed before returning.
        unsafe {
            check(ffi::KSPGetOperators(self.raw, std::ptr::null_mut(), &mut a))?;
            check(ffi::VecDuplicate(b.raw, &mut r))?;
            let done = check(ffi::MatMult(a, x.raw, r))
                .and_then(|()| check(ffi::VecAYPX(r, -1.0, b.raw)))
                .and_then(|()| check(ffi::VecNorm(r, ffi::NormType_NORM_2, &mut rn)))
                .and_then(|()| check(ffi::VecNorm(b.raw, ffi::NormType_NORM_2, &mut bn)));
            ffi::VecDestroy(&mut r);
            done?;
        }
        Ok(if bn > 0.0 { rn / bn } else { rn })
    }

    /// The power of two the residual norm the solver tests grows by when the right-hand
    /// side (and with it the residual) is scaled by `2^rhs` and the whole system by
    /// `2^system`: the preconditioner of a system scaled by `2^system` is scaled by its
    /// inverse, so the preconditioned norm ignores that scaling, the natural norm
    /// `sqrt(r B r)` takes half of it and the unpreconditioned norm all.
    fn atol_exponent(&self, rhs: i32, system: i32) -> Result<f64> {
        let mut norm: ffi::KSPNormType = 0;
        // SAFETY: valid solver.
        check(unsafe { ffi::KSPGetNormType(self.raw, &mut norm) })?;
        let share = match norm {
            ffi::KSPNormType_KSP_NORM_UNPRECONDITIONED => 1.0,
            ffi::KSPNormType_KSP_NORM_NATURAL => 0.5,
            // Preconditioned, and the default before set-up (preconditioned for CG and
            // left-preconditioned GMRES), and none (no tolerance is tested).
            _ => 0.0,
        };
        Ok(rhs as f64 + share * system as f64)
    }

    /// The absolute tolerance after the options (`-ksp_atol`).
    fn atol(&self) -> Result<f64> {
        Ok(self.tolerances()?.1)
    }

    /// Sets the absolute tolerance and keeps the others: PETSc 3.18's `PETSC_DEFAULT`
    /// (-2) leaves a tolerance as it is (3.22 names this `PETSC_CURRENT`). Giving them
    /// again would have PETSc check them, which it does not for `-ksp_rtol 1` from the
    /// options database: a scaled solve would fail where an unscaled one runs.
    fn set_atol(&mut self, atol: f64) -> Result<()> {
        // SAFETY: valid solver.
        check(unsafe { ffi::KSPSetTolerances(self.raw, -2.0, atol, -2.0, -2) })
    }

    /// `(rtol, atol, dtol, maxits)`.
    fn tolerances(&self) -> Result<(f64, f64, f64, ffi::PetscInt)> {
        let (mut rtol, mut atol, mut dtol, mut maxits) = (0.0, 0.0, 0.0, 0);
        // SAFETY: valid solver.
        check(unsafe {
            ffi::KSPGetTolerances(self.raw, &mut rtol, &mut atol, &mut dtol, &mut maxits)
        })?;
        Ok((rtol, atol, dtol, maxits))
    }

    /// The relative tolerance after the options (`-ksp_rtol`).
    pub fn rtol(&self) -> Result<f64> {
        Ok(self.tolerances()?.0)
    }
}

impl Drop for Ksp<'_> {
    fn drop(&mut self) {
        if !self.failed {
            // SAFETY: we own the reference.
            unsafe { ffi::KSPDestroy(&mut self.raw) };
        }
    }
}
