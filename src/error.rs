//! The program's error type, its exit codes, and the agreement of ranks on a failure.

use mpi::collective::SystemOperation;
use mpi::traits::*;

/// Why a run stopped.
#[derive(Debug)]
pub enum Error {
    /// Bad command line or scene: the same on every rank; exit code 2.
    Input(String),
    /// The solver did not converge, or the system cannot be solved; exit code 1.
    Solve(String),
    /// A PETSc call failed; exit code 1.
    Petsc(crate::petsc::Error),
    /// Writing results failed; exit code 1.
    Output(String),
    /// A target error was not reached, or the sequence could not be trusted; exit code 1.
    Target(String),
    /// Another rank failed with this exit code and printed why.
    Elsewhere(i32),
}

impl Error {
    /// Process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            Error::Elsewhere(code) => *code,
            _ => 1,
        }
    }
}

/// Makes every rank see the same verdict on a phase that ranks run on their own (reading
/// input, a rank-0-only step, writing): if any rank failed, the lowest failing rank keeps
/// its error (and will print it), the others get [`Error::Elsewhere`] with its exit code,
/// and all stop together. Collective: every rank must call it at the same point.
pub fn agree<T, C: Communicator>(world: &C, result: Result<T, Error>) -> Result<T, Error> {
    let rank = world.rank();
    let failed_at = if result.is_err() { rank } else { world.size() };
    let mut first = 0;
    world.all_reduce_into(&failed_at, &mut first, SystemOperation::min());
    if first == world.size() {
        return result;
    }
    let mut code = result.as_ref().err().map_or(0, Error::exit_code);
    world.process_at_rank(first).broadcast_into(&mut code);
    match result {
        Err(e) if rank == first => Err(e),
        _ => Err(Error::Elsewhere(code)),
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Input(m) => write!(f, "error: {m}"),
            Error::Solve(m) => write!(f, "solve failed: {m}"),
            Error::Petsc(e) => write!(f, "{e}"),
            Error::Output(m) => write!(f, "output failed: {m}"),
            Error::Target(m) => write!(f, "target error not reached: {m}"),
            Error::Elsewhere(code) => write!(f, "another rank failed (exit code {code})"),
        }
    }
}

impl std::error::Error for Error {}

impl From<crate::petsc::Error> for Error {
    fn from(e: crate::petsc::Error) -> Self {
        Error::Petsc(e)
    }
}
