//! The program's error type, its exit codes, and the agreement of ranks on a failure.

use mpi::collective::SystemOperation;
use mpi::traits::*;
use std::time::{Duration, Instant};

/// Why a run stopped.
#[derive(Debug)]
pub enum Error {
    /// Bad command line or scene: the same on every rank; exit code 2.
    Input(String),
    /// Bad input in a PETSc option (with its dash, as given): the message names it
    /// (`PETSc option -ksp_rtol 'abc': ...`); exit code 2.
    PetscOption {
        /// The option.
        name: String,
        /// The whole message.
        message: String,
    },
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
    /// `what` failed in the file system with `e`: a full disk or quota is no bad input
    /// (exit 1), anything else is (exit 2).
    pub fn of_io(what: String, e: &std::io::Error) -> Self {
        match e.kind() {
            std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded => {
                Error::Output(what)
            }
            _ => Error::Input(what),
        }
    }

    /// Bad input in PETSc option `name`: the message `PETSc option NAME REST`.
    pub fn option(name: impl AsRef<str>, rest: impl std::fmt::Display) -> Self {
        let name = name.as_ref().to_string();
        Error::PetscOption {
            message: format!("PETSc option {name}{rest}"),
            name,
        }
    }

    /// This error with a later failure said after it, in brackets: one line that names
    /// the cause first (a checkpoint the disk had no room for, then the summary). An
    /// error of another rank, whose message this rank does not have, gives way to
    /// `later`.
    pub fn then(self, later: Error) -> Self {
        let note = |m: String| format!("{m} (and then {later})");
        match self {
            Error::Input(m) => Error::Input(note(m)),
            Error::PetscOption { name, message } => Error::PetscOption {
                name,
                message: note(message),
            },
            Error::Solve(m) => Error::Solve(note(m)),
            Error::Petsc(e) => Error::Petsc(crate::petsc::Error {
                code: e.code,
                message: note(e.message),
            }),
            Error::Output(m) => Error::Output(note(m)),
            Error::Target(m) => Error::Target(note(m)),
            Error::Elsewhere(_) => later,
        }
    }

    /// Process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) | Error::PetscOption { .. } => 2,
            Error::Elsewhere(code) => *code,
            _ => 1,
        }
    }
}

/// Makes every rank see the same verdict on a phase that ranks run on their own (reading
/// input, a rank-0-only step, writing): if any rank failed, the lowest failing rank keeps
/// its error (and [`end_job`] prints it), as does every other failed rank whose error has
/// the same exit code; the others get [`Error::Elsewhere`] with that code, and all stop
/// together. Collective: every rank must call it at the same point of the program, from
/// the same line (ranks that meet at different verdicts end the job). A rank that brings
/// an error waits at most [`EXIT_GRACE`] for the others ([`agree_within`]).
#[track_caller]
pub fn agree<T, C: Communicator>(world: &C, result: Result<T, Error>) -> Result<T, Error> {
    agree_within(world, result, EXIT_GRACE)
}

/// [`agree`], where a rank that brings an error waits at most `grace` for the others: an
/// error that only some ranks met inside a collective (a PETSc set-up that failed on one
/// rank while the others went on into its next reduction) leaves the others where they
/// are, so the rank prints its error and ends the whole job (`MPI_Abort` with its exit
/// code) rather than wait for ever. Ranks without an error wait as long as it takes.
#[track_caller]
pub fn agree_within<T, C: Communicator>(
    world: &C,
    result: Result<T, Error>,
    grace: Duration,
) -> Result<T, Error> {
    let rank = world.rank();
    let seq = AGREEMENTS.fetch_add(1, std::sync::atomic::Ordering::Relaxed) as i64;
    let site = site(std::panic::Location::caller());
    let failed_at = if result.is_err() { rank } else { world.size() };
    // The minima of the failing rank and of +-the agreement's number and place: ranks
    // that meet at different agreements are out of step.
    let mine = [i64::from(failed_at), seq, -seq, site, -site];
    let mut met = [0i64; 5];
    // Non-blocking, so that a failed rank can stop waiting.
    mpi::request::scope(|scope| {
        let mut meeting =
            world.immediate_all_reduce_into(scope, &mine[..], &mut met[..], SystemOperation::min());
        let Err(e) = &result else {
            meeting.wait_without_status();
            return;
        };
        let start = Instant::now();
        loop {
            match meeting.test() {
                Ok(_) => break,
                Err(pending) => meeting = pending,
            }
            if start.elapsed() > grace {
                let text = format!(
                    "{}hlsm-par [rank {rank}]: the other ranks did not reach this point within {} s: aborting the MPI job\n",
                    message(world, e),
                    grace.as_secs_f64()
                );
                print_once(&text);
                // The meeting never completes: abort ends the process with it pending.
                std::mem::forget(meeting);
                world.abort(e.exit_code().max(1));
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    });
    if met[1] != -met[2] || met[3] != -met[4] {
        out_of_step(world, &result, seq);
    }
    let first = met[0] as i32;
    if first == world.size() {
        return result;
    }
    let mut code = result.as_ref().err().map_or(0, Error::exit_code);
    world.process_at_rank(first).broadcast_into(&mut code);
    match result {
        // Ranks that all met, say, a diverged solve keep it, and so take the same path.
        Err(e) if e.exit_code() == code => Err(e),
        _ => Err(Error::Elsewhere(code)),
    }
}

/// Ends the job when the ranks met at different verdicts: a failure inside a collective on
/// some ranks only sent them down different paths, and nothing collective can be trusted
/// any more. A rank with an error prints it and aborts at once; the others give it a
/// moment to, then rank 0 says why (so one report, not one per rank) and all abort.
#[track_caller]
fn out_of_step<T, C: Communicator>(world: &C, result: &Result<T, Error>, seq: i64) -> ! {
    let rank = world.rank();
    let here = std::panic::Location::caller();
    let line = format!(
        "hlsm-par [rank {rank}]: the ranks are out of step (this rank is at its verdict {seq}, {here}; the others elsewhere): aborting the MPI job\n"
    );
    match result {
        Err(e) => {
            print_once(&format!("{}{line}", message(world, e)));
            world.abort(e.exit_code().max(1))
        }
        Ok(_) => {
            std::thread::sleep(Duration::from_secs(1));
            if rank == 0 {
                print_once(&line);
            }
            world.abort(1)
        }
    }
}

/// A number for a place in the source (FNV-1a of its file and line), the same on every
/// rank.
fn site(at: &std::panic::Location<'_>) -> i64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in at.file().bytes().chain(at.line().to_le_bytes()) {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    (h >> 1) as i64
}

/// The line that reports `e` on this rank (`hlsm-par [rank r]: ...` when there are
/// several ranks).
fn message<C: Communicator>(world: &C, e: &Error) -> String {
    if world.size() > 1 {
        format!("hlsm-par [rank {}]: {e}\n", world.rank())
    } else {
        format!("hlsm-par: {e}\n")
    }
}

/// Writes `text` to standard error in one write, so that lines of several ranks do not
/// interleave.
fn print_once(text: &str) {
    use std::io::Write;
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// Agreements so far on this rank, for [`agree_within`]'s check that the ranks are in step.
static AGREEMENTS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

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
        Err(e) => (e.exit_code(), Some(message(world, e))),
    };
    let mut meeting = exits.immediate_barrier();
    let start = Instant::now();
    loop {
        match meeting.test() {
            Ok(_) => break,
            Err(pending) => meeting = pending,
        }
        if let Some(text) = message.as_deref().filter(|_| start.elapsed() > grace) {
            print_once(&format!(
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
        print_once(&text);
    }
    code
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Input(m) | Error::PetscOption { message: m, .. } => write!(f, "error: {m}"),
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

#[cfg(test)]
mod tests {
    use super::Error;

    #[test]
    fn a_later_failure_is_said_after_the_cause_with_its_exit_code() {
        let summary = || Error::Output("s.json: No space left on device".into());
        let e = Error::Output("frame.bin: cannot write".into()).then(summary());
        assert_eq!(
            e.to_string(),
            "output failed: frame.bin: cannot write (and then output failed: s.json: No space left on device)"
        );
        let e = Error::Solve("CG diverged".into()).then(summary());
        assert!(e
            .to_string()
            .starts_with("solve failed: CG diverged (and then"));
        assert_eq!(e.exit_code(), 1);
        let e = Error::Input("bad".into()).then(summary());
        assert_eq!(e.exit_code(), 2);
        // Another rank's failure: this rank has only the later one to say.
        let e = Error::Elsewhere(1).then(summary());
        assert_eq!(e.to_string(), summary().to_string());
    }
}
