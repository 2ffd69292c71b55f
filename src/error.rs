//! The program's error type, its exit codes, and the agreement of ranks on a failure.

use mpi::collective::SystemOperation;
use mpi::traits::*;
use std::time::{Duration, Instant};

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

/// How long a rank that failed waits at the end for the other ranks before it ends the
/// job ([`end_job`]): ranks that saw the failure too get there within moments.
pub const EXIT_GRACE: Duration = Duration::from_secs(20);

/// Ends a rank's run with `result` and returns the exit code. Every rank first meets the
/// others on `exits`, a communicator of its own (so the meeting never matches a
/// collective another rank is still in); then the lowest rank with an error of its own
/// prints it (`hlsm-par [rank r]: ...` when there are several ranks), once for the job
/// even when every rank met the same error. A rank whose error no other rank saw would
/// leave the others waiting in their next collective: when they do not arrive within
/// `grace`, it prints its error and ends the whole job (`MPI_Abort` with its exit code).
/// Ranks that succeeded, or learnt of another's failure ([`Error::Elsewhere`]), wait as
/// long as it takes.
pub fn end_job<C: Communicator>(
    world: &C,
    exits: &C,
    result: Result<(), Error>,
    grace: Duration,
) -> i32 {
    let (rank, size) = (world.rank(), world.size());
    let (code, message) = match &result {
        Ok(()) => (0, None),
        Err(Error::Elsewhere(code)) => (*code, None),
        Err(e) => {
            let who = if size > 1 {
                format!(" [rank {rank}]")
            } else {
                String::new()
            };
            (e.exit_code(), Some(format!("hlsm-par{who}: {e}\n")))
        }
    };
    // One write, so that lines of several ranks do not interleave.
    let print = |text: &str| {
        use std::io::Write;
        let _ = std::io::stderr().lock().write_all(text.as_bytes());
    };
    let mut meeting = exits.immediate_barrier();
    let start = Instant::now();
    loop {
        match meeting.test() {
            Ok(_) => break,
            Err(pending) => meeting = pending,
        }
        if let Some(text) = message.as_deref().filter(|_| start.elapsed() > grace) {
            print(&format!(
                "{text}hlsm-par [rank {rank}]: the other ranks did not stop within {} s: aborting the MPI job\n",
                grace.as_secs_f64()
            ));
            // The meeting never completes: abort ends the process with it pending.
            std::mem::forget(meeting);
            world.abort(code.max(1));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let mine = if message.is_some() { rank } else { size };
    let mut first = size;
    exits.all_reduce_into(&mine, &mut first, SystemOperation::min());
    if let Some(text) = message.filter(|_| first == rank) {
        print(&text);
    }
    code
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
