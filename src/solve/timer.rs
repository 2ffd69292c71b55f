//! The phases of a run, each timed by a scope guard that also pushes its PETSc log stage
//! (so `-log_view` reports the phase): `let _t = timer.scope(Phase::Assemble)?;`.

use crate::names::Named;
use crate::petsc::{LogStage, Petsc, Result};
use std::cell::RefCell;
use std::time::Instant;

/// A phase of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Building the lattice.
    Mesh,
    /// METIS and renumbering.
    Partition,
    /// Matrix assembly.
    Assemble,
    /// A second assembly into the same pattern (`--reassemble`).
    Reassemble,
    /// Constraints, preconditioner set-up and Krylov solve.
    Solve,
    /// Probes and result files.
    Output,
    /// Products with the assembled matrix alone (`-hlsm_matmult_bench N`), for the
    /// benchmark's roofline.
    MatMult,
}

impl crate::names::Named for Phase {
    /// Every phase with its log stage's name, in the order `-log_view` lists them.
    const NAMES: &'static [(Self, &'static str)] = &[
        (Phase::Mesh, "mesh"),
        (Phase::Partition, "partition"),
        (Phase::Assemble, "assemble"),
        (Phase::Reassemble, "reassemble"),
        (Phase::Solve, "solve"),
        (Phase::Output, "output"),
        (Phase::MatMult, "matmult"),
    ];
}

impl Phase {
    fn index(self) -> usize {
        self as usize
    }
}

/// The log stages of the phases and the seconds this rank spent in each.
pub struct Timer<'p> {
    stages: Vec<LogStage<'p>>,
    seconds: RefCell<Vec<f64>>,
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
        LogStage::pop().expect("the stage this scope pushed is on top");
    }
}
