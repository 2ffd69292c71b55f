//! Quasi-static fracture under displacement control (paper section 6.4): the scene's
//! prescribed displacement grows from 0 to its final value while bonds (fem: elements)
//! whose demand passes their limit are removed for good.
//!
//! [`advance`] is the breaking strategy, pure and testable without MPI: it asks a
//! [`Specimen`] to solve at a load factor with a set of broken units and decides what
//! breaks next. [`specimen`] is the specimen of a scene solved with PETSc,
//! [`checkpoint`] the restart files, [`output`] the result files.

pub mod blocks;
pub mod checkpoint;
pub mod mechanisms;
pub mod output;
pub mod part_bodies;
pub mod part_pins;
pub mod part_units;
pub mod part_zones;
pub mod run;
pub mod specimen;
pub mod summary;
pub mod units;

use crate::error::Error;
use serde::{Deserialize, Serialize};

pub use crate::scenes::{FractureSpec, Strategy};

/// The default checkpoint interval (steps or events).
pub const DEFAULT_CHECKPOINT_EVERY: usize = 10;
/// A run ends once the body carries less than this fraction of the peak load.
pub const RESIDUAL_FRACTION: f64 = 0.01;
/// Demands within this relative distance of the largest are a tie, broken by the lowest
/// unit number: the same choice whatever the solver's last digits (and rank count).
pub const TIE: f64 = 1e-6;

/// Whether a demand over limit `ratio` breaks its unit: it must pass the limit by more
/// than [`TIE`]. A demand exactly at the limit, which a uniform field whose load steps hit
/// the strength exactly gives every unit at once, breaks none of them, whatever the
/// solver's last digits (and rank count) make of the exact 1; the next step breaks them.
pub fn over_limit(ratio: f64) -> bool {
    ratio > 1.0 + TIE
}

/// What a fracture run does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Breaking strategy.
    pub strategy: Strategy,
    /// Load steps (`all`, `critical`).
    pub steps: usize,
    /// The deflection (length) at load factor 1: the largest prescribed displacement.
    pub deflection: f64,
}

/// What a solve asks of the strategy: the units past their limit and the most critical.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Demands {
    /// The units whose demand passes their limit ([`over_limit`]), in ascending order.
    pub over: Vec<usize>,
    /// The unit with the largest positive demand over limit ([`most_critical`]) and that
    /// ratio.
    pub critical: Option<(usize, f64)>,
}

impl Demands {
    /// The demands of every unit's demand over limit (`-inf` for broken units).
    pub fn of(ratio: &[f64]) -> Self {
        Demands {
            over: (0..ratio.len()).filter(|&u| over_limit(ratio[u])).collect(),
            critical: most_critical(ratio).map(|u| (u, ratio[u])),
        }
    }
}

/// One solve's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Response {
    /// The demands at the solved factor.
    pub demands: Demands,
    /// The reaction at the loaded DOFs (positive when the body pushes back).
    pub load: f64,
    /// Krylov iterations.
    pub iterations: usize,
    /// Bodies that this solve found cut loose (taken out of the solve).
    pub fragments: Vec<Fragment>,
}

/// A body no support holds any more.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fragment {
    /// Step (or event) at which it came loose.
    pub step: usize,
    /// Its particles.
    pub particles: usize,
    /// One of its particles.
    pub at: [f64; 2],
}

/// One line of the step log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepLog {
    /// Step (or event) number, from 1.
    pub step: usize,
    /// Applied displacement.
    pub deflection: f64,
    /// Reaction at the loaded point.
    pub load: f64,
    /// Units broken so far.
    pub broken: usize,
    /// Solves in this step after its first (a unit broke in between).
    pub resolves: usize,
    /// Krylov iterations of this step's solves.
    pub iterations: usize,
    /// Loose fragments so far.
    pub fragments: usize,
}

/// Everything a run has done: what a checkpoint holds and the results are made of.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Steps (or events) done.
    pub steps_done: usize,
    /// Broken units in breaking order.
    pub order: Vec<usize>,
    /// The breakings as the solves saw them: after each, the number of units broken so
    /// far (the next solve has `order[..n]` broken). Each breaking is searched for
    /// mechanisms on the lattice of its time, so a continued run replays them.
    pub breakings: Vec<usize>,
    /// The load-deflection curve: `(deflection, load)`, from `(0, 0)`.
    pub curve: Vec<(f64, f64)>,
    /// The step log.
    pub log: Vec<StepLog>,
    /// Fragments cut loose.
    pub fragments: Vec<Fragment>,
    /// Linear solves so far.
    pub solves: usize,
    /// The last event's load factor (`event`: its post-breaking point comes next).
    pub last_factor: Option<f64>,
    /// The factor that takes the last solve's displacement to the point the last log line
    /// shows (`event`: the event's load factor, its solve being at the full displacement;
    /// none: the solve is that point). A saved frame's displacement is scaled by it.
    #[serde(default)]
    pub shown_factor: Option<f64>,
    /// The run has ended.
    pub done: bool,
}

impl State {
    /// The largest load and the deflection at it.
    pub fn peak(&self) -> (f64, f64) {
        self.curve.iter().fold(
            (0.0, 0.0),
            |best, &(d, f)| if f > best.0 { (f, d) } else { best },
        )
    }

    /// The units broken so far.
    pub fn broken(&self) -> Broken {
        self.order.iter().copied().collect()
    }

    /// Whether `breakings` count up (each breaking breaks something) to `order`'s length,
    /// with a breaking after the last event's solve if one is pending.
    pub fn breakings_fit(&self) -> bool {
        let counts = std::iter::once(&0).chain(&self.breakings);
        counts.clone().zip(&self.breakings).all(|(a, b)| a < b)
            && self.breakings.last().copied().unwrap_or(0) == self.order.len()
            && (self.last_factor.is_none() || !self.breakings.is_empty())
    }

    /// What does not fit in a saved state of a run with `steps` load steps (`None`:
    /// `event`), if anything: the checks a continued run makes beyond the checksums.
    pub fn defect(&self, steps: Option<usize>) -> Option<String> {
        let finite = |x: f64| x.is_finite();
        // A load step solves once and once more after each breaking; an event once.
        let solves = match steps {
            Some(_) => self.steps_done.checked_add(self.breakings.len()),
            None => Some(self.steps_done),
        };
        // The log's running counts end at the state's.
        let counts = |count: fn(&StepLog) -> usize, total: usize| {
            self.log.windows(2).all(|w| count(&w[0]) <= count(&w[1]))
                && self.log.last().map_or(0, count) == total
        };
        let resolves: u128 = self.log.iter().map(|l| l.resolves as u128).sum();
        let rounds = if steps.is_some() {
            self.breakings.len()
        } else {
            0
        };
        let checks = [
            (
                self.breakings_fit(),
                "breakings (they count up to the broken units)",
            ),
            (
                steps.is_none_or(|n| self.steps_done < n || self.done && self.steps_done == n),
                "steps_done",
            ),
            (self.log.len() == self.steps_done, "log (one line per step)"),
            (
                self.log.iter().enumerate().all(|(i, l)| l.step == i + 1),
                "log (its steps 1, 2, ...)",
            ),
            (Some(self.solves) == solves, "solves"),
            (
                counts(|l| l.broken, self.order.len()),
                "log (its broken counts)",
            ),
            (
                counts(|l| l.fragments, self.fragments.len()),
                "log (its fragment counts)",
            ),
            (resolves == rounds as u128, "log (its re-solves)"),
            (
                self.last_factor
                    .is_none_or(|f| f.is_finite() && f > 0.0 && f <= 1.0),
                "last_factor",
            ),
            (
                self.shown_factor
                    .is_none_or(|f| f.is_finite() && f > 0.0 && f <= 1.0),
                "shown_factor",
            ),
            (
                !self.curve.is_empty() && self.curve.iter().all(|c| finite(c.0) && finite(c.1)),
                "curve",
            ),
            (
                self.curve_fits_log(steps.is_some()),
                "curve (its points the log's)",
            ),
            (
                self.fragments.iter().all(|f| {
                    (1..=self.steps_done).contains(&f.step) && f.at.iter().all(|&x| finite(x))
                }),
                "fragments",
            ),
        ];
        checks.iter().find(|c| !c.0).map(|c| c.1.to_string())
    }

    /// Whether the curve holds the log's points in its order after `(0, 0)`: every
    /// point for load steps, and among the drops after breakings for events.
    fn curve_fits_log(&self, load_steps: bool) -> bool {
        let Some((first, rest)) = self.curve.split_first() else {
            return false;
        };
        let logged = self.log.iter().map(|l| (l.deflection, l.load));
        if load_steps {
            return *first == (0.0, 0.0) && rest.iter().copied().eq(logged);
        }
        let mut points = rest.iter();
        *first == (0.0, 0.0) && logged.into_iter().all(|p| points.any(|&c| c == p))
    }

    fn carries_nothing(&self, load: f64) -> bool {
        !self.order.is_empty() && load < RESIDUAL_FRACTION * self.peak().0
    }
}

/// The broken units (the whole lattice's unit numbers): a set of those that broke, not
/// a flag per unit (no rank holds anything of the size of the lattice).
pub type Broken = std::collections::BTreeSet<usize>;

/// A body that can be solved at a load factor with some of its units broken.
pub trait Specimen {
    /// Solves at load `factor` (of the final prescribed displacement) with `broken` units.
    fn solve(&mut self, step: usize, factor: f64, broken: &Broken) -> Result<Response, Error>;
    /// Called after each step (or event) with the state so far: checkpoints, progress.
    fn step_done(&mut self, _state: &State) -> Result<(), Error> {
        Ok(())
    }
}

/// The unit to break among those with the largest ratio (within [`TIE`], the lowest
/// number), if any ratio is positive.
pub fn most_critical(ratio: &[f64]) -> Option<usize> {
    let max = ratio.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max.is_nan() || max <= 0.0 {
        return None;
    }
    ratio.iter().position(|&r| r >= max * (1.0 - TIE))
}

/// Runs (or continues) `state` with `settings` until it is done.
pub fn advance(
    specimen: &mut impl Specimen,
    settings: &Settings,
    mut state: State,
) -> Result<State, Error> {
    if state.curve.is_empty() {
        state.curve.push((0.0, 0.0));
    }
    while !state.done {
        match settings.strategy {
            Strategy::Event => event(specimen, settings, &mut state)?,
            _ => load_step(specimen, settings, &mut state)?,
        }
        specimen.step_done(&state)?;
    }
    Ok(state)
}

/// One load step of `all` or `critical`: solve, break, re-solve until nothing is over.
fn load_step(specimen: &mut impl Specimen, s: &Settings, state: &mut State) -> Result<(), Error> {
    let step = state.steps_done + 1;
    let factor = step as f64 / s.steps as f64;
    let mut broken = state.broken();
    let (mut solves, mut iterations) = (0, 0);
    let r = loop {
        let r = specimen.solve(step, factor, &broken)?;
        solves += 1;
        iterations += r.iterations;
        state.fragments.extend(r.fragments.iter().cloned());
        let over: Vec<usize> = match s.strategy {
            Strategy::All => r.demands.over.clone(),
            _ => r
                .demands
                .critical
                .filter(|c| over_limit(c.1))
                .map(|c| c.0)
                .into_iter()
                .collect(),
        };
        if over.is_empty() {
            break r;
        }
        for u in over {
            broken.insert(u);
            state.order.push(u);
        }
        state.breakings.push(state.order.len());
    };
    state.solves += solves;
    let deflection = factor * s.deflection;
    state.curve.push((deflection, r.load));
    state.steps_done = step;
    state.log.push(StepLog {
        step,
        deflection,
        load: r.load,
        broken: state.order.len(),
        resolves: solves - 1,
        iterations,
        fragments: state.fragments.len(),
    });
    state.done = step >= s.steps || state.carries_nothing(r.load);
    Ok(())
}

/// One event of `event`: solve the present state at factor 1, scale to the factor at
/// which the most critical unit reaches its limit, record that point, break the unit.
fn event(specimen: &mut impl Specimen, s: &Settings, state: &mut State) -> Result<(), Error> {
    let step = state.steps_done + 1;
    let broken = state.broken();
    let r = specimen.solve(step, 1.0, &broken)?;
    state.solves += 1;
    state.fragments.extend(r.fragments.iter().cloned());
    if let Some(f) = state.last_factor.take() {
        // The drop: the same displacement, carried by the state after the breaking.
        let (deflection, load) = (f * s.deflection, f * r.load);
        state.curve.push((deflection, load));
        if state.carries_nothing(load) {
            state.shown_factor = Some(f);
            log_event(state, step, deflection, load, r.iterations);
            state.done = true;
            return Ok(());
        }
    }
    let (factor, unit) = match r.demands.critical.filter(|c| over_limit(c.1)) {
        Some((u, ratio)) => (1.0 / ratio, Some(u)),
        // Nothing reaches its limit before the final displacement.
        None => (1.0, None),
    };
    let (deflection, load) = (factor * s.deflection, factor * r.load);
    state.curve.push((deflection, load));
    state.shown_factor = Some(factor);
    if let Some(u) = unit {
        state.order.push(u);
        state.breakings.push(state.order.len());
        state.last_factor = Some(factor);
    }
    log_event(state, step, deflection, load, r.iterations);
    state.done = unit.is_none();
    Ok(())
}

/// Records event `step` (one solve, no re-solves) in the log.
fn log_event(state: &mut State, step: usize, deflection: f64, load: f64, iterations: usize) {
    state.steps_done = step;
    state.log.push(StepLog {
        step,
        deflection,
        load,
        broken: state.order.len(),
        resolves: 0,
        iterations,
        fragments: state.fragments.len(),
    });
}

#[cfg(test)]
mod tests;
