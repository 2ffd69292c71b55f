//! A scene as a fracture specimen solved with PETSc on all ranks: the broken units become
//! inactive bond pieces, bodies no support holds any more are taken out of the solve
//! (their DOFs pinned, their units no longer loaded), and the load is the reaction at the
//! prescribed DOFs. Each rank keeps the solution of its part of the lattice, finds its
//! share of the units from its part ([`PartUnits`]) and measures the units at its own
//! particles; the decisions come from the ranks' shares, so every rank takes the same
//! ones, and the rank that measures a unit that breaks tells the others its pieces
//! ([`BrokenUnits`]). The bodies are found from the parts too ([`PartBodies`]), and
//! the mechanisms searched for on zones gathered from the owners ([`ZoneSource`]) and
//! pinned from the members the ranks hold (`part_pins`).

use super::mechanisms::{Mechanisms, Mode};
use super::part_bodies::PartBodies;
use super::part_pins;
use super::part_units::{BrokenUnits, PartUnits};
use super::part_zones::ZoneSource;
use super::summary::ResolveMeans;
use super::{over_limit, Broken, Demands, Fragment, Response, Specimen, State, TIE};
use crate::error::Error;
use crate::methods::{Dof, Method};
use crate::probes::{internal_forces, triangles_at};
use crate::scenes::Scene;
use crate::session::slowest;
use crate::solve::constraints::Taken;
use crate::solve::exchange;
use crate::solve::resolve::Resolver;
use crate::solve::timer::Timer;
use crate::solve::Problem;
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// What the mechanism pins depend on: the numbers of modes found and of bodies.
type PinsKey = (usize, usize);

/// What happens after each step: checkpoints, frames, progress.
pub trait Recorder {
    /// Called after each step with the state and the specimen's last solution.
    fn record(&mut self, state: &State, specimen: &Solved<'_>) -> Result<(), Error>;
}

/// The last solve of a specimen, for a recorder.
pub struct Solved<'a> {
    /// The method.
    pub method: Method,
    /// Solution per particle block of this rank's part (owned particles first).
    dofs: &'a [f64],
    problem: &'a Problem<'a, SimpleCommunicator>,
    /// The broken units, the same on every rank.
    units: &'a BrokenUnits,
    /// The units broken at this solve.
    broken: &'a [usize],
}

impl Solved<'_> {
    /// The particles and triangles of the whole lattice.
    pub fn sizes(&self) -> (usize, usize) {
        let f = self.problem.figures;
        (f.particles, f.triangles)
    }

    /// This rank's block of the solution's rows in the original numbering
    /// (`partition::block` of the particles); every rank calls it.
    pub fn block_rows(&self) -> Vec<f64> {
        let (local, bs) = (self.problem.local, self.method.dofs_per_particle());
        let keys = &local.original[..local.owned];
        let rows = &self.dofs[..local.owned * bs];
        exchange::to_blocks(self.problem.world, self.sizes().0, keys, rows, bs)
    }

    /// The intact flags (1 intact, 0 broken) of the pieces of this rank's block of the
    /// triangles (`partition::block`), three per triangle.
    pub fn intact_rows(&self) -> Vec<u8> {
        let world = self.problem.world;
        let (ranks, rank) = (world.size() as usize, world.rank() as usize);
        let rows = crate::partition::block(self.sizes().1, ranks, rank);
        self.units.intact_rows(rows, self.broken)
    }
}

/// Wall times of the solves, slowest rank (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveTimes {
    /// The first solve, with the first assembly and preconditioner set-up.
    pub first: f64,
    /// Iterations of the first solve.
    pub first_iterations: usize,
    /// All later solves.
    pub resolves: ResolveClass,
    /// The later solves that follow a breaking (the others only change the load).
    pub after_break: ResolveClass,
    /// The later solves answered by the last solution scaled.
    pub scaled: usize,
}

/// Totals of one kind of re-solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ResolveClass {
    /// Solves.
    pub count: usize,
    /// Their wall time (s, slowest rank).
    pub seconds: f64,
    /// Their Krylov iterations.
    pub iterations: usize,
}

impl ResolveClass {
    /// Adds one solve.
    pub fn add(&mut self, seconds: f64, iterations: usize) {
        self.count += 1;
        self.seconds += seconds;
        self.iterations += iterations;
    }

    /// The means, the time also against a `first` solve of that many seconds.
    pub fn means(&self, first: f64) -> ResolveMeans {
        let n = self.count.max(1) as f64;
        let mean_s = self.seconds / n;
        ResolveMeans {
            solves: self.count,
            mean_s,
            ratio: if first > 0.0 { mean_s / first } else { 0.0 },
            mean_iterations: self.iterations as f64 / n,
        }
    }
}

/// A scene solved with one method while its units break.
pub struct LatticeSpecimen<'p, 'a, R: Recorder> {
    resolver: Resolver<'p, 'a, SimpleCommunicator>,
    problem: &'a Problem<'a, SimpleCommunicator>,
    scene: &'a Scene,
    world: &'a SimpleCommunicator,
    /// This rank's share of the failure units: those it measures, the unit of each
    /// piece of its part.
    pub part: PartUnits,
    /// The broken units, known to every rank.
    pub broken_units: BrokenUnits,
    /// Prescribed nonzero DOFs `(particle, component, sign of the value)`.
    loaded: Vec<(usize, Dof, f64)>,
    /// The particles of `loaded` that this rank owns (local numbers), sorted, each once.
    loaded_here: Vec<usize>,
    /// The part's triangles at `loaded_here` (local numbers).
    at_load: Vec<usize>,
    /// Where the mechanism search's zones come from.
    source: ZoneSource<'a>,
    /// The units broken at the last solve.
    broken_now: Vec<usize>,
    /// The intact pieces of the part's triangles.
    part_intact: Vec<[bool; 3]>,
    /// The bodies at the part's particles (none before the first solve).
    part_bodies: Option<PartBodies>,
    /// What the solves take out.
    taken: Taken,
    /// The mechanisms found so far.
    found: Mechanisms,
    /// The broken units searched around for mechanisms.
    searched: std::collections::BTreeSet<usize>,
    /// The last pins, with the numbers of modes and bodies they were for.
    pins: Option<(PinsKey, Vec<(usize, Dof)>)>,
    broken_seen: usize,
    /// Whether a solve has been done (`dofs` is empty on a rank that owns no particle).
    solved: bool,
    dofs: Vec<f64>,
    setup_s: f64,
    /// Solve times so far.
    pub times: SolveTimes,
    /// What records each step.
    pub recorder: R,
}

impl<'p, 'a, R: Recorder> LatticeSpecimen<'p, 'a, R> {
    /// Assembles `problem` with `method` for the fracture test `spec`. The scene must
    /// prescribe a nonzero displacement (the scene builder checks it).
    pub fn new(
        petsc: &'p crate::petsc::Petsc,
        timer: &'a Timer<'p>,
        problem: &'a Problem<'a, SimpleCommunicator>,
        method: Method,
        spec: &super::FractureSpec,
        recorder: R,
    ) -> Result<Self, Error> {
        let start = std::time::Instant::now();
        let scene = problem.scene;
        let resolver = Resolver::new(petsc, timer, problem, method)?;
        let limit = super::units::limit(
            method,
            problem.figures.mean_bond,
            scene.material.e,
            spec.tensile_strength,
        );
        let measured = |p: usize| {
            spec.load_on
                .as_ref()
                .is_none_or(|ps| ps.binary_search(&p).is_ok())
        };
        let loaded: Vec<(usize, Dof, f64)> = scene
            .fixed
            .iter()
            .filter(|f| f.value != 0.0 && measured(f.particle))
            .map(|f| (f.particle, f.component, f.value.signum()))
            .collect();
        let local = problem.local;
        let mut loaded_here: Vec<usize> =
            loaded.iter().filter_map(|l| local.owned_of(l.0)).collect();
        loaded_here.sort_unstable();
        loaded_here.dedup();
        let at_load = triangles_at(&local.lattice, &loaded_here);
        let part = PartUnits::new(problem.world, local, problem.figures, method, limit);
        Ok(LatticeSpecimen {
            source: ZoneSource::new(problem.world, local),
            resolver,
            problem,
            scene,
            world: problem.world,
            broken_units: BrokenUnits::default(),
            part_intact: vec![[true; 3]; local.lattice.triangles.len()],
            part,
            loaded,
            at_load,
            loaded_here,
            broken_now: Vec::new(),
            part_bodies: None,
            taken: Taken::default(),
            found: Mechanisms::new(method),
            searched: Default::default(),
            pins: None,
            broken_seen: 0,
            solved: false,
            dofs: Vec::new(),
            setup_s: start.elapsed().as_secs_f64(),
            times: SolveTimes::default(),
            recorder,
        })
    }

    /// Learns the broken units of `state` not known yet (every rank calls it).
    pub fn learn_broken(&mut self, state: &State) {
        let local = self.problem.local;
        self.broken_units
            .learn(self.world, &self.part, local, state.order.iter().copied());
    }

    /// Notes of the solver guards.
    pub fn notes(&self) -> &[String] {
        &self.resolver.notes
    }

    /// The mechanism modes found so far and the DOFs pinned against them now.
    pub fn mechanisms_at_end(&self) -> super::summary::MechanismsAtEnd {
        super::summary::MechanismsAtEnd {
            modes: self.found.count(),
            pinned: self
                .taken
                .mechanisms
                .iter()
                .map(|&(p, c)| [p, c.index()])
                .collect(),
        }
    }

    /// What the Krylov method multiplies with (`aij` or `block`).
    pub fn operator(&self) -> &'static str {
        self.resolver.operator()
    }

    /// Preconditioner builds so far.
    pub fn preconditioner_builds(&self) -> usize {
        self.resolver.builds
    }

    /// Rebuilds a reused preconditioner past this growth of the iterations (0: after
    /// every solve of more than a few iterations).
    pub fn set_reuse_growth(&mut self, growth: f64) {
        self.resolver.reuse_growth = growth;
    }

    /// Matrix mallocs so far (0 when every reassembly hit the first pattern).
    pub fn mallocs(&self) -> Result<u64, Error> {
        self.resolver.mallocs()
    }

    /// Starts the next solve from `owned`, the rows of this rank's owned particles of a
    /// checkpoint's solution at load `factor`.
    pub fn set_guess(&mut self, owned: &[f64], factor: f64) -> Result<(), Error> {
        self.resolver.set_guess(owned, factor)
    }

    /// Takes the bodies of a continued run's `state` as they were at its last solve.
    /// The mechanisms are searched breaking by breaking, each on the lattice of its
    /// time, as the run that wrote the checkpoint did: a search of the final lattice
    /// around every broken unit at once can find a mode that the run missed and pin
    /// differently. An `event`'s breaking follows its solve, so a pending one is left to
    /// the next solve, which searches around it and reports the fragments it cuts loose,
    /// as the uninterrupted run's next solve did.
    pub fn restore(&mut self, state: &State) {
        let solved = state.breakings.len() - usize::from(state.last_factor.is_some());
        let breakings = &state.breakings[..solved];
        let order = &state.order[..breakings.last().copied().unwrap_or(0)];
        self.learn_broken(state);
        let (world, local, halo) = (self.world, self.problem.local, self.problem.halo);
        let (units, fixed) = (&self.broken_units, &self.scene.fixed);
        let search = Search {
            world,
            part: &self.part,
            source: &self.source,
            model: &self.resolver.model,
        };
        let found = &mut self.found;
        let triangles = local.lattice.triangles.len();
        // A unit's pieces in the part's triangles.
        let pieces = |u: usize| {
            let whole = units.get(u).pieces.iter();
            whole.filter_map(|&p| Some(3 * local.triangle_of(p / 3)? + p % 3))
        };
        super::units::replay(triangles, order, breakings, pieces, |intact, group| {
            let live = |t: usize| intact[t].iter().any(|&a| a);
            let bodies = PartBodies::find(world, local, halo, fixed, live);
            search.around(found, intact, &bodies, group);
        });
        let broken: Broken = order.iter().copied().collect();
        self.searched.extend(order.iter().copied());
        // Reported before the checkpoint.
        let _ = self.update_bodies(0, &broken);
        self.broken_seen = order.len();
    }

    /// Recomputes the bodies after a breaking; returns the bodies newly cut loose.
    fn update_bodies(&mut self, step: usize, broken: &Broken) -> Vec<Fragment> {
        let all: Vec<usize> = broken.iter().copied().collect();
        let local = self.problem.local;
        self.broken_units
            .learn(self.world, &self.part, local, all.iter().copied());
        self.broken_now = all;
        self.part_intact = self.part.intact(broken);
        let intact = &self.part_intact;
        let live = |t: usize| intact[t].iter().any(|&a| a);
        let (world, halo) = (self.world, self.problem.halo);
        let found = PartBodies::find(world, local, halo, &self.scene.fixed, live);
        let fragments = found.fragments(world, local, self.part_bodies.as_ref(), step);
        self.part_bodies = Some(found);
        let pins = self.mechanisms(broken);
        let bodies = self.part_bodies.as_ref().expect("found above");
        self.taken = bodies.taken(local.owned, pins);
        fragments
    }

    /// The DOFs to pin against the mechanisms of the current bodies, after searching
    /// around the units `broken` since the last search.
    fn mechanisms(&mut self, broken: &Broken) -> Vec<(usize, Dof)> {
        let new: Vec<usize> = broken
            .iter()
            .copied()
            .filter(|&u| self.searched.insert(u))
            .collect();
        let search = Search {
            world: self.world,
            part: &self.part,
            source: &self.source,
            model: &self.resolver.model,
        };
        let bodies = self
            .part_bodies
            .as_ref()
            .expect("found before the mechanisms");
        search.around(&mut self.found, &self.part_intact, bodies, &new);
        // The pins depend on the modes and the bodies only: modes are only added and
        // bodies only split (which bodies are loose follows), so the same two counts mean
        // the same pins.
        let key = (self.found.count(), bodies.count);
        if let Some((k, pins)) = &self.pins {
            if *k == key {
                return pins.clone();
            }
        }
        let (world, local) = (self.world, self.problem.local);
        let pins = part_pins::pins(world, local, bodies, &self.scene.fixed, &self.found);
        self.pins = Some((key, pins.clone()));
        pins
    }

    /// Whether local particle `k` is in a body no support holds.
    fn loose_here(&self, k: usize) -> bool {
        self.part_bodies.as_ref().is_some_and(|b| b.is_loose(k))
    }

    /// The reaction at the loaded DOFs, signed so that resisting is positive; loaded
    /// particles in loose bodies carry nothing. Each DOF's owner measures it; the sum is
    /// taken in the DOFs' order on every rank, whatever the number of ranks.
    fn load(&self) -> f64 {
        let local = self.problem.local;
        let f = internal_forces(
            &local.lattice,
            &self.resolver.model,
            &self.dofs,
            &self.at_load,
            |t| self.part_intact[t],
            &self.loaded_here,
        );
        let mine: Vec<f64> = self
            .loaded
            .iter()
            .map(|&(p, c, sign)| match local.owned_of(p) {
                Some(k) if !self.loose_here(k) => {
                    let i = self.loaded_here.binary_search(&k).expect("owned, loaded");
                    sign * f[i][c.index()]
                }
                _ => 0.0,
            })
            .collect();
        let mut each = vec![0.0; mine.len()];
        self.world
            .all_reduce_into(&mine[..], &mut each[..], SystemOperation::sum());
        each.iter().sum()
    }

    /// The demands of the units this rank measures, at the solution of its part, joined
    /// over the ranks.
    fn demands(&self, broken: &Broken) -> Demands {
        let local = self.problem.local;
        let mut ratio = self
            .part
            .ratios(&local.lattice, &self.resolver.model, &self.dofs, broken);
        // Units of loose bodies are out of the solve: nothing loads them.
        for (i, r) in ratio.iter_mut().enumerate() {
            if self.loose_here(self.part.measured_at(&local.lattice, i)) {
                *r = f64::NEG_INFINITY;
            }
        }
        joined_demands(self.world, &self.part.measured, &ratio)
    }
}

impl<R: Recorder> Specimen for LatticeSpecimen<'_, '_, R> {
    fn solve(&mut self, step: usize, factor: f64, broken: &Broken) -> Result<Response, Error> {
        let count = broken.len();
        let after_break = count != self.broken_seen;
        let fragments = if after_break || !self.solved {
            self.broken_seen = count;
            self.update_bodies(step, broken)
        } else {
            Vec::new()
        };
        let unchanged = !after_break && self.solved;
        let r = self
            .resolver
            .solve(factor, &self.part_intact, &self.taken, unchanged)?;
        let seconds = slowest(self.world, r.seconds);
        if !self.solved {
            self.times.first = slowest(self.world, self.setup_s) + seconds;
            self.times.first_iterations = r.iterations;
        } else {
            self.times.resolves.add(seconds, r.iterations);
            if after_break {
                self.times.after_break.add(seconds, r.iterations);
            }
            self.times.scaled += usize::from(r.scaled);
        }
        self.dofs = r.dofs;
        self.solved = true;
        Ok(Response {
            demands: self.demands(broken),
            load: self.load(),
            iterations: r.iterations,
            fragments,
        })
    }

    fn step_done(&mut self, state: &State) -> Result<(), Error> {
        let solved = Solved {
            method: self.resolver.model.method,
            dofs: &self.dofs,
            problem: self.problem,
            units: &self.broken_units,
            broken: &self.broken_now,
        };
        self.recorder.record(state, &solved)
    }
}

/// The mechanism search around broken units.
struct Search<'s> {
    world: &'s SimpleCommunicator,
    part: &'s PartUnits,
    source: &'s ZoneSource<'s>,
    model: &'s crate::methods::Model,
}

impl Search<'_> {
    /// Searches the zones around `units` for new mechanisms, with the part's `intact`
    /// pieces and `bodies`: the rank that measures a unit searches its zone, and every
    /// rank adds the modes found in the order of `units`, as one rank would. Every rank
    /// calls it.
    fn around(
        &self,
        found: &mut Mechanisms,
        intact: &[[bool; 3]],
        bodies: &PartBodies,
        units: &[usize],
    ) {
        // The same units on every rank: none, no rank asks.
        if units.is_empty() {
            return;
        }
        let local = self.source.local();
        // Every zone is searched before any mode is added: a zone's modes do not depend
        // on the modes found before (the span keeps what is new of them).
        let mine: Vec<(usize, Vec<usize>)> = units
            .iter()
            .enumerate()
            .filter_map(|(at, &u)| {
                let i = self.part.measured.binary_search(&u).ok()?;
                let corners = super::units::particles(&local.lattice, self.part.pieces(i));
                let mut seed: Vec<usize> = corners.iter().map(|&k| local.original[k]).collect();
                seed.sort_unstable();
                Some((at, seed))
            })
            .collect();
        let seeds: Vec<Vec<usize>> = mine.iter().map(|m| m.1.clone()).collect();
        let zones = self.source.zones(self.world, intact, bodies, &seeds);
        let mut rows: Vec<u64> = Vec::new();
        for ((at, _), zone) in mine.iter().zip(&zones) {
            for mode in found.zone_modes(self.model, zone) {
                rows.extend([*at as u64, mode.len() as u64]);
                rows.extend(mode.iter().flat_map(|&(d, x)| [d as u64, x.to_bits()]));
            }
        }
        let all = exchange::all_gather(self.world, &rows);
        let mut modes: Vec<(usize, Mode)> = Vec::new();
        let mut rest = &all[..];
        while let [at, len, tail @ ..] = rest {
            let (entries, next) = tail.split_at(2 * *len as usize);
            let mode = entries
                .chunks(2)
                .map(|e| (e[0] as usize, f64::from_bits(e[1])))
                .collect();
            modes.push((*at as usize, mode));
            rest = next;
        }
        // A unit's modes come from one rank, in order.
        modes.sort_by_key(|m| m.0);
        for (_, mode) in modes {
            found.add(mode);
        }
    }
}

/// The demands of the whole from each rank's `ratio` of its `units` (ascending, each unit
/// on one rank), the same on every rank and the same as [`Demands::of`] the whole: the
/// largest ratio first, then the lowest unit within [`TIE`] of it.
fn joined_demands(world: &SimpleCommunicator, units: &[usize], ratio: &[f64]) -> Demands {
    let over_here: Vec<u64> = units
        .iter()
        .zip(ratio)
        .filter(|(_, &r)| over_limit(r))
        .map(|(&u, _)| u as u64)
        .collect();
    let over = exchange::all_gather(world, &over_here);
    let mut over: Vec<usize> = over.into_iter().map(|u| u as usize).collect();
    over.sort_unstable();
    let here = ratio.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut max = f64::NEG_INFINITY;
    world.all_reduce_into(&here, &mut max, SystemOperation::max());
    if max.is_nan() || max <= 0.0 {
        return Demands {
            over,
            critical: None,
        };
    }
    let first_here = units
        .iter()
        .zip(ratio)
        .find(|(_, &r)| r >= max * (1.0 - TIE))
        .map_or(u64::MAX, |(&u, _)| u as u64);
    let mut first = u64::MAX;
    world.all_reduce_into(&first_here, &mut first, SystemOperation::min());
    let of_first = units
        .binary_search(&(first as usize))
        .map_or(f64::NEG_INFINITY, |i| ratio[i]);
    let mut critical_ratio = f64::NEG_INFINITY;
    world.all_reduce_into(&of_first, &mut critical_ratio, SystemOperation::max());
    Demands {
        over,
        critical: Some((first as usize, critical_ratio)),
    }
}
