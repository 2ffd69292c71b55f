//! The program's error type and its exit codes.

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
}

impl Error {
    /// Process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            _ => 1,
        }
    }

    /// Whether every rank meets this error at the same point (so ranks can stop
    /// together without `MPI_Abort`).
    pub fn is_collective(&self) -> bool {
        matches!(self, Error::Input(_) | Error::Solve(_))
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Input(m) => write!(f, "error: {m}"),
            Error::Solve(m) => write!(f, "solve failed: {m}"),
            Error::Petsc(e) => write!(f, "{e}"),
            Error::Output(m) => write!(f, "output failed: {m}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<crate::petsc::Error> for Error {
    fn from(e: crate::petsc::Error) -> Self {
        Error::Petsc(e)
    }
}
