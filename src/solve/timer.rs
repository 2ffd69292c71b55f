//! The phases of a run, each timed by a scope guard that also pushes its PETSc log stage
//! (so `-log_view` reports the phase): `let _t = timer.scope(Phase::Assemble)?;`. The
//! guard also reads the process's peak resident memory when the phase ends, so a run can
//! tell which phase set it.

use crate::names::Named;
use crate::petsc::{LogStage, Petsc, Result};
use std::cell::RefCell;
use std::time::Instant;

/// A phase of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Building the lattice.
    Mesh,
    /// Splitting the particle graph (METIS, PT-Scotch or coordinates).
    Partition,
    /// Turning the parts into each rank's contiguous range: the renumbering, and the
    /// split's quality.
    Distribute,
    /// Matrix assembly.
    Assemble,
    /// A second assembly into the same pattern (`--reassemble`).
    Reassemble,
    /// Constraints, preconditioner set-up and Krylov solve.
    Solve,
    /// Constraints and preconditioner set-up (inside [`Phase::Solve`]).
    Setup,
    /// Probes and result files.
    Output,
    /// Products with the assembled matrix alone (`-hlsm_matmult_bench N`), for the
    /// benchmark's roofline.
    MatMult,
    /// A fracture run's solves after its first: the broken triangles' update,
    /// constraints, the preconditioner's reuse or rebuild, Krylov.
    Resolve,
}

impl crate::names::Named for Phase {
    /// Every phase with its log stage's name, in the order `-log_view` lists them.
    const NAMES: &'static [(Self, &'static str)] = &[
        (Phase::Mesh, "mesh"),
        (Phase::Partition, "partition"),
        (Phase::Distribute, "distribute"),
        (Phase::Assemble, "assemble"),
        (Phase::Reassemble, "reassemble"),
        (Phase::Solve, "solve"),
        (Phase::Setup, "setup"),
        (Phase::Output, "output"),
        (Phase::MatMult, "matmult"),
        (Phase::Resolve, "resolve"),
    ];
}

impl Phase {
    fn index(self) -> usize {
        self as usize
    }
}

/// The log stages of the phases, the seconds this rank spent in each and its peak
/// memory at the end of each.
pub struct Timer<'p> {
    stages: Vec<LogStage<'p>>,
    seconds: RefCell<Vec<f64>>,
    peak_mib: RefCell<Vec<f64>>,
    resident_mib: RefCell<Vec<f64>>,
}

impl<'p> Timer<'p> {
    /// Registers one log stage per phase.
    pub fn register(petsc: &'p Petsc) -> Result<Self> {
        let stages = Phase::NAMES
            .iter()
            .map(|(_, name)| petsc.stage(name))
            .collect::<Result<Vec<_>>>()?;
        Ok(Timer {
            stages,
            seconds: RefCell::new(vec![0.0; Phase::NAMES.len()]),
            peak_mib: RefCell::new(vec![0.0; Phase::NAMES.len()]),
            resident_mib: RefCell::new(vec![0.0; Phase::NAMES.len()]),
        })
    }

    /// Enters `phase` until the guard drops.
    pub fn scope(&self, phase: Phase) -> Result<Scope<'_, 'p>> {
        self.stages[phase.index()].push()?;
        Ok(Scope {
            timer: self,
            phase,
            start: Instant::now(),
        })
    }

    /// The seconds this rank spent in `phase` since the last `take` of it.
    pub fn take(&self, phase: Phase) -> f64 {
        std::mem::take(&mut self.seconds.borrow_mut()[phase.index()])
    }

    /// This process's peak resident memory (MiB) when `phase` last ended (0 if it has
    /// not run).
    pub fn peak_mib(&self, phase: Phase) -> f64 {
        self.peak_mib.borrow()[phase.index()]
    }

    /// This process's resident memory (MiB) when `phase` last ended (0 if it has not
    /// run): what it holds then, where [`Timer::peak_mib`] is the most it ever held.
    pub fn resident_mib(&self, phase: Phase) -> f64 {
        self.resident_mib.borrow()[phase.index()]
    }
}

/// The largest resident set of this process so far, from `/proc/self/status` (MiB; NaN
/// where the kernel does not report it).
pub fn peak_memory_mib() -> f64 {
    status_mib("VmHWM:")
}

/// The resident set of this process now (MiB; NaN where the kernel does not report it).
pub fn resident_memory_mib() -> f64 {
    status_mib("VmRSS:")
}

/// The `/proc/self/status` line `key` in MiB.
fn status_mib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with(key)).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map(|kib| kib / 1024.0)
        .unwrap_or(f64::NAN)
}

/// Inside a phase: pops its log stage and adds the time when dropped.
pub struct Scope<'t, 'p> {
    timer: &'t Timer<'p>,
    phase: Phase,
    start: Instant,
}

impl Drop for Scope<'_, '_> {
    fn drop(&mut self) {
        self.timer.seconds.borrow_mut()[self.phase.index()] += self.start.elapsed().as_secs_f64();
        self.timer.peak_mib.borrow_mut()[self.phase.index()] = peak_memory_mib();
        self.timer.resident_mib.borrow_mut()[self.phase.index()] = resident_memory_mib();
        LogStage::pop().expect("the stage this scope pushed is on top");
    }
}
