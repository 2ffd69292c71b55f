//! One method's fracture run on all ranks: set up the specimen (or continue a
//! checkpoint), advance the strategy to the end, write the results (the time series by every rank, the rest by rank 0).

use super::blocks;
use super::checkpoint::{self, BlockReader, FrameInfo, Identity, Listed, Saved};
use super::output::{write_results, Journal, ResultFiles, Results};
use super::specimen::LatticeSpecimen;
use super::summary::{Broken, Curve, FractureCost, FractureRun};
use super::{advance, FractureSpec, Settings, State, Strategy};
use crate::error::{agree, Error};
use crate::io::hdf5::Attr;
use crate::methods::Method;
use crate::names::Named;
use crate::petsc::OptionsScope;
use crate::session::{Prepared, RunOptions, Session};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where and how a fracture run writes.
#[derive(Clone, Debug)]
pub struct FractureOptions {
    /// Result folder.
    pub out: PathBuf,
    /// A checkpoint every this many steps (or events).
    pub checkpoint_every: usize,
    /// Continue the checkpoint in this folder (read before the run, [`read_checkpoint`]).
    pub resume: Option<PathBuf>,
    /// Run hlsm layouts with spurious modes anyway.
    pub allow_spurious_modes: bool,
    /// A reused preconditioner is rebuilt past this growth of the iterations
    /// ([`crate::solve::resolve::REUSE_GROWTH`] by default).
    pub reuse_growth: f64,
}

/// The multigrid smoother's eigenvalue bounds in fracture runs when GAMG is the
/// preconditioner and the options name no smoother: Chebyshev on [0.05, 2] x the
/// estimated largest eigenvalue instead of GAMG's [0.1, 1.1] x, which underestimates it on
/// damaged hlsm lattices (DIVERGED_INDEFINITE_PC on the zig-zag bar of tests/fracture.rs
/// after its first breaks). SOR smoothing also cured it on one rank, but GAMG with SOR
/// fails at set-up on two ranks (DIVERGED_PC_FAILED, SUBPC_ERROR) with PETSc 3.18.
pub const FRACTURE_SMOOTHER: [(&str, &str); 1] =
    [("-mg_levels_ksp_chebyshev_esteig", "0,0.05,0,2.0")];

/// The fracture smoother, for the options the command line does not set; restored when
/// the scope drops.
fn set_smoother(petsc: &crate::petsc::Petsc) -> Result<Option<OptionsScope<'_>>, Error> {
    let pc = petsc.option("-pc_type")?;
    if pc.is_some_and(|p| p != crate::solve::DEFAULT_PC)
        || petsc.has_option("-mg_levels_ksp_type")?
    {
        return Ok(None);
    }
    let mut unset = Vec::new();
    for &(name, value) in FRACTURE_SMOOTHER.iter() {
        if !petsc.has_option(name)? {
            unset.push((name, Some(value)));
        }
    }
    Ok(Some(petsc.scoped_options(&unset)?))
}

/// The identity of `method`'s run of `prep` under `spec`.
pub fn identity(prep: &Prepared, method: Method, spec: &FractureSpec) -> Identity {
    let s = &prep.scene;
    // Everything else the curve depends on, written out exactly (bits of every number).
    let mut physics = format!(
        "{method:?} E {:016x} nu {:016x} {:?} load_on {:?} calibration {:?}",
        s.material.e.to_bits(),
        s.material.nu.to_bits(),
        s.material.plane,
        spec.load_on,
        s.calibration
    );
    for f in &s.fixed {
        physics += &format!(
            " {}:{:?}={:016x}",
            f.particle,
            f.component,
            f.value.to_bits()
        );
    }
    for f in &s.forces {
        physics += &format!(
            " f{}={:016x},{:016x}",
            f.particle,
            f.force[0].to_bits(),
            f.force[1].to_bits()
        );
    }
    physics += &format!(" tractions {}", s.tractions.len());
    // `event` takes no load steps: they do not tie a checkpoint to a run.
    let steps = if spec.strategy == Strategy::Event {
        0
    } else {
        spec.steps
    };
    Identity::new(
        &s.name,
        method.name(),
        spec.strategy,
        steps,
        prep.lattice_id.expect("a fracture scene's lattice"),
        spec.tensile_strength,
        &physics,
    )
}

/// Checks, before anything is made, that every method's time series in `out` can be
/// written with parallel HDF5 (its path's length): a run of several methods would
/// otherwise fail at the last one's, after the others.
pub fn check_result_paths(out: &Path, scene: &str, methods: &[Method]) -> Result<(), Error> {
    methods
        .iter()
        .try_for_each(|m| {
            let h5 = ResultFiles::of(out, &format!("{scene}_{}", m.name())).h5;
            crate::io::hdf5::check_parallel_path("--out", out, &h5)
        })
        .map_err(Error::Input)
}

/// Reads the checkpoint on rank 0 and hands its state and its solution's file to every
/// rank (each rank may not see the same file system; the solution is read by blocks when
/// the run starts); a bad checkpoint is bad input on every rank.
pub fn read_checkpoint(
    world: &SimpleCommunicator,
    dir: &Path,
    expect: &Identity,
) -> Result<(Saved, Listed), Error> {
    let read = if world.rank() == 0 {
        checkpoint::read(dir, expect)
            .map(Some)
            .map_err(Error::Input)
    } else {
        Ok(None)
    };
    let read = agree(world, read)?;
    Ok(broadcast_json(world, read.as_ref()))
}

/// Rank 0's `value` on every rank (the others pass none).
fn broadcast_json<T: serde::Serialize + serde::de::DeserializeOwned>(
    world: &SimpleCommunicator,
    value: Option<&T>,
) -> T {
    let mut bytes = value
        .map(|v| serde_json::to_vec(v).expect("serialises"))
        .unwrap_or_default();
    let mut len = bytes.len() as u64;
    world.process_at_rank(0).broadcast_into(&mut len);
    bytes.resize(len as usize, 0);
    world.process_at_rank(0).broadcast_into(&mut bytes[..]);
    serde_json::from_slice(&bytes).expect("what rank 0 serialised")
}

/// The rows of this rank's owned particles of the checkpoint's solution, the file
/// `listed` in `dir`: rank 0 reads it a block at a time and sends each block to its rank,
/// which takes its particles' rows from the blocks that hold them. Every rank calls it.
fn read_solution(
    world: &SimpleCommunicator,
    dir: &Path,
    listed: &Listed,
    problem: &crate::solve::Problem<'_, SimpleCommunicator>,
    method: Method,
) -> Result<Vec<f64>, Error> {
    let (n, bs, local) = (
        problem.figures.particles,
        method.dofs_per_particle(),
        problem.local,
    );
    let mut failed = None;
    let mut from = blocks::open(world, &mut failed, || BlockReader::open(dir, listed));
    let read = |r: &mut BlockReader, rows: usize| r.numbers(rows * bs);
    let block = blocks::read(world, n, bs, &mut from, &mut failed, read);
    blocks::close(from, &mut failed);
    // The error names the file in the folder.
    let read = failed.map_or(Ok(()), |e| Err(Error::Input(format!("--resume {e}"))));
    agree(world, read)?;
    let keys = &local.original[..local.owned];
    Ok(crate::solve::exchange::from_blocks(
        world, n, keys, &block, bs,
    ))
}

/// Refuses a checkpoint whose content does not fit this run: the solution's length, the
/// broken units (each once, each a unit of this lattice), the steps done. The same data
/// reach every rank, so every rank gives the same verdict.
pub fn check_saved(
    prep: &Prepared,
    method: Method,
    spec: &FractureSpec,
    dir: &Path,
    saved: &Saved,
    dofs: &Listed,
) -> Result<(), Error> {
    let bad = |what: String| Err(Error::Input(format!("--resume {}: {what}", dir.display())));
    let st = &saved.state;
    let (state_file, dofs_file) = (
        checkpoint::state_file(st.steps_done),
        checkpoint::dofs_file(st.steps_done),
    );
    let want = prep.figures.particles * method.dofs_per_particle();
    let values = dofs.bytes / 8;
    if values != want as u64 {
        return bad(format!(
            "{dofs_file}: the solution has {values} values, this run {want}"
        ));
    }
    let units = match method {
        Method::Fem => prep.figures.triangles,
        _ => prep.figures.bonds,
    };
    let mut seen = super::Broken::new();
    for &u in &saved.state.order {
        if u >= units || !seen.insert(u) {
            return bad(format!(
                "{state_file}: broken unit {u} is not one of the {units} units, or is listed twice"
            ));
        }
    }
    if let Some(f) = st
        .fragments
        .iter()
        .find(|f| f.particles == 0 || f.particles > prep.figures.particles)
    {
        return bad(format!(
            "{state_file}: a fragment of {} particles, not a part of this lattice's {}",
            f.particles, prep.figures.particles
        ));
    }
    // Each checkpoint saves its step's frame, at its log line's point.
    let frame_steps: Vec<usize> = saved.frames.iter().map(|f| f.step).collect();
    if frame_steps.last() != Some(&st.steps_done) {
        return bad(format!(
            "{state_file}: the frames' steps {frame_steps:?} do not end at the {} steps done",
            st.steps_done
        ));
    }
    for f in &saved.frames {
        if f.file != checkpoint::frame_file(f.step) {
            return bad(format!(
                "{state_file}: frame '{}' is named for another step than its {}",
                f.file, f.step
            ));
        }
        let line = f.step.checked_sub(1).and_then(|i| st.log.get(i));
        if line.map(|l| (l.deflection, l.load)) != Some((f.deflection, f.load)) {
            return bad(format!(
                "{state_file}: frame '{}' shows another point than the step log's step {}",
                f.file, f.step
            ));
        }
    }
    let steps = (spec.strategy != Strategy::Event).then_some(spec.steps);
    match st.defect(steps) {
        Some(what) => bad(format!(
            "{state_file}: the saved state is not one this run can continue: {what}"
        )),
        None => Ok(()),
    }
}

/// Runs `method`'s fracture test on `prep`; the summary comes back on rank 0. The ranks
/// agree on the outcome, as [`Session::run`]'s do.
pub fn run(
    session: &Session<'_>,
    prep: &Prepared,
    method: Method,
    spec: &FractureSpec,
    opts: &FractureOptions,
    resumed: Option<(Saved, Listed)>,
) -> Result<Option<FractureRun>, Error> {
    let outcome = run_here(session, prep, method, spec, opts, resumed);
    crate::error::agree(session.world(), outcome)
}

/// [`run`] on this rank.
fn run_here(
    session: &Session<'_>,
    prep: &Prepared,
    method: Method,
    spec: &FractureSpec,
    opts: &FractureOptions,
    resumed: Option<(Saved, Listed)>,
) -> Result<Option<FractureRun>, Error> {
    let start = Instant::now();
    // Here, where the command line's runs and a study's meet.
    super::output::check_environment().map_err(Error::Input)?;
    // A study's runs are checked here (the command's before it starts).
    check_result_paths(&opts.out, &prep.scene.name, &[method])?;
    let stem = format!("{}_{}", prep.scene.name, method.name());
    let world = session.world();
    let root = world.rank() == 0;
    let scene = &prep.scene;
    let id = identity(prep, method, spec);
    let dir = opts
        .resume
        .clone()
        .unwrap_or_else(|| checkpoint::folder(&opts.out, &scene.name, method.name()));
    let steps = (spec.strategy != Strategy::Event).then_some(spec.steps);
    let finished = resumed.as_ref().is_some_and(|(saved, _)| saved.state.done);
    let mut journal = Journal::new(world, dir.clone(), opts.checkpoint_every, id, steps);
    journal.announce(finished);
    if opts.resume.is_none() {
        journal.replaces(&ResultFiles::of(&opts.out, &stem));
    }
    let run_opts = RunOptions {
        allow_spurious_modes: opts.allow_spurious_modes,
        ..RunOptions::default()
    };
    let problem = session.problem(prep, &run_opts);
    let _smoother = set_smoother(session.petsc())?;
    let _clear = crate::solve::clear_products(session.petsc())?;
    let mut specimen = LatticeSpecimen::new(
        session.petsc(),
        session.timer(),
        &problem,
        method,
        spec,
        journal,
    )?;
    specimen.set_reuse_growth(opts.reuse_growth);
    let state = match resumed {
        Some((saved, dofs)) => {
            let factor = match spec.strategy {
                Strategy::Event => 1.0,
                _ => saved.state.steps_done as f64 / spec.steps as f64,
            };
            let owned = read_solution(world, &dir, &dofs, &problem, method)?;
            specimen.set_guess(&owned, factor)?;
            specimen.restore(&saved.state);
            specimen.recorder.continue_from(saved.frames, &saved.state);
            saved.state
        }
        None => State::default(),
    };
    let was_resumed = opts.resume.is_some();
    let settings = Settings {
        strategy: spec.strategy,
        steps: spec.steps,
        deflection: scene
            .fixed
            .iter()
            .map(|f| f.value.abs())
            .fold(0.0, f64::max),
    };
    let state = advance(&mut specimen, &settings, state)?;
    // Every broken unit is known after its breaking's solve; a run's end asks again.
    specimen.learn_broken(&state);
    let mallocs = specimen.mallocs()?;
    let (units, broken) = (&specimen.part, &specimen.broken_units);
    let attrs = vec![
        ("scene".to_string(), Attr::Text(scene.name.clone())),
        ("method".to_string(), Attr::Text(method.name().into())),
        (
            "strategy".to_string(),
            Attr::Text(spec.strategy.name().into()),
        ),
        (
            "tensile_strength".to_string(),
            Attr::Number(spec.tensile_strength),
        ),
        ("limit".to_string(), Attr::Number(units.limit)),
        ("ranks".to_string(), Attr::Integer(world.size() as i64)),
    ];
    // The frames are rank 0's, which wrote them.
    let frames: Vec<FrameInfo> = broadcast_json(world, root.then_some(&specimen.recorder.frames));
    let mesh = prep.mesh_rows(world);
    let written = write_results(Results {
        world,
        out: &opts.out,
        stem: &stem,
        mesh: &mesh,
        bonds: super::output::bond_layer(world, problem.local),
        broken,
        state: &state,
        frames: &frames,
        checkpoint_dir: &dir,
        attrs,
        time_is_event: spec.strategy == Strategy::Event,
    });
    let files = agree(world, written)?;
    let t = specimen.times;
    let total_s = crate::session::slowest(world, start.elapsed().as_secs_f64());
    let peak_memory_mib = crate::session::slowest(world, crate::solve::timer::peak_memory_mib());
    let Some(files) = files else { return Ok(None) };
    let (peak_load, deflection_at_peak) = state.peak();
    let resolves = t.resolves.means(t.first);
    Ok(Some(FractureRun {
        scene: scene.name.clone(),
        method: method.name().into(),
        strategy: spec.strategy.name().into(),
        ranks: world.size() as usize,
        particles: prep.figures.particles,
        mean_bond_length: prep.mean_bond,
        calibration: scene.calibration.name().into(),
        partition: Some(prep.partition.clone()),
        units: units.kind.name().into(),
        unit_count: units.count,
        tensile_strength: spec.tensile_strength,
        limit: units.limit,
        peak_load,
        deflection_at_peak,
        broken_pieces: state.order.len(),
        steps: state.steps_done,
        resolves: state.solves.saturating_sub(1),
        resumed: was_resumed,
        curve: Curve {
            deflection: state.curve.iter().map(|c| c.0).collect(),
            load: state.curve.iter().map(|c| c.1).collect(),
        },
        broken: Broken {
            unit: state.order.clone(),
            x: state.order.iter().map(|&u| broken.get(u).at[0]).collect(),
            y: state.order.iter().map(|&u| broken.get(u).at[1]).collect(),
        },
        step_log: state.log.clone(),
        fragments: state.fragments.clone(),
        mechanisms: specimen.mechanisms_at_end(),
        cost: FractureCost {
            first_solve_s: t.first,
            mean_resolve_s: resolves.mean_s,
            resolve_ratio: resolves.ratio,
            first_iterations: t.first_iterations,
            mean_resolve_iterations: resolves.mean_iterations,
            after_break: t.after_break.means(t.first),
            scaled_solves: t.scaled,
            preconditioner_builds: specimen.preconditioner_builds(),
            operator: (specimen.preconditioner_builds() > 0).then(|| specimen.operator().into()),
            mallocs,
            total_s,
            peak_memory_mib,
        },
        notes: specimen.notes().to_vec(),
        files,
    }))
}
