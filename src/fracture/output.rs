//! What a fracture run leaves: checkpoints and frames while it runs (the [`Journal`]),
//! a progress bar or log lines on rank 0, and at the end the time-series HDF5 file with
//! its XDMF, the crack picture and the load-deflection chart.

use super::blocks;
use super::checkpoint::{self, FrameInfo, Identity, Saved};
use super::part_units::BrokenUnits;
use super::specimen::{Recorder, Solved};
use super::units::cracks;
use super::State;
use crate::error::{agree, Error};
use crate::io::chart::{Chart, Series, CHART_FILES};
use crate::io::draw::{bounding_box, BondLayer, CrackPanel};
use crate::io::hdf5::{Attr, FrameRows, MeshRows};
use crate::io::{self, FileSet};
use crate::partition::local::LocalLattice;
use crate::show::sig;
use checkpoint::{BlockReader, BlockWriter};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::{Path, PathBuf};

/// Fragments listed per step, and per run in the table: a shattered run cut hundreds
/// loose (all stay in the summary).
pub const FRAGMENT_LINES: usize = 10;

/// Set to N, the run stops hard right after its N-th checkpoint (as if killed): how the
/// tests interrupt a run to resume it.
pub const ABORT_AFTER_CHECKPOINT: &str = "HLSM_PAR_ABORT_AFTER_CHECKPOINT";
/// Disk space (MiB) that a run leaves free besides two frames: it stops with an error
/// before a checkpoint would take it. Set in the environment to test the stop.
pub const DISK_RESERVE_MIB: &str = "HLSM_PAR_DISK_RESERVE_MIB";
/// The default of [`DISK_RESERVE_MIB`].
const DEFAULT_DISK_RESERVE_MIB: u64 = 256;

/// The whole number the environment variable `name` gives, if it is set.
fn env_whole(name: &str) -> Result<Option<u64>, String> {
    match std::env::var(name) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Ok(v) => v.trim().parse::<u64>().map(Some).map_err(|e| {
            if *e.kind() == std::num::IntErrorKind::PosOverflow {
                format!("{name}={v}: a whole number past the largest, {}", u64::MAX)
            } else {
                format!("{name}={v}: expected a whole number")
            }
        }),
        Err(std::env::VarError::NotUnicode(v)) => Err(format!("{name}={v:?}: not text")),
    }
}

/// Bad input unless [`DISK_RESERVE_MIB`] and [`ABORT_AFTER_CHECKPOINT`], where set, are
/// whole numbers (the latter >= 1): a value taken for none would run without the stop
/// it asked for.
pub fn check_environment() -> Result<(), String> {
    env_whole(DISK_RESERVE_MIB)?;
    if env_whole(ABORT_AFTER_CHECKPOINT)? == Some(0) {
        return Err(format!(
            "{ABORT_AFTER_CHECKPOINT}=0: expected a whole number >= 1"
        ));
    }
    Ok(())
}

/// Rank 0's view of a run's progress: a bar on a terminal, else a log line per saved step
/// and per fragment.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    label: String,
    fragments: usize,
}

impl Progress {
    fn new(root: bool, label: String, steps: Option<usize>) -> Self {
        let bar = (root && crate::show::bar_drawable()).then(|| {
            let bar = match steps {
                Some(n) => indicatif::ProgressBar::new(n as u64),
                None => indicatif::ProgressBar::new_spinner(),
            };
            let style =
                indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style.progress_chars("=> "));
            bar.set_prefix(label.clone());
            bar
        });
        Progress {
            bar,
            label,
            fragments: 0,
        }
    }

    fn say(&self, root: bool, line: &str) {
        match &self.bar {
            Some(b) => b.println(line),
            None if root => crate::say!("{line}"),
            None => {}
        }
    }

    fn update(&mut self, root: bool, state: &State, saved: bool) {
        let Some(last) = state.log.last() else { return };
        let new = &state.fragments[self.fragments..];
        for f in new.iter().take(FRAGMENT_LINES) {
            self.say(
                root,
                &format!(
                    "{}: step {}: a fragment of {} particles (at {}) came loose and is taken out of the solve",
                    self.label, f.step, f.particles, crate::show::point(f.at)
                ),
            );
        }
        let more = new.len().saturating_sub(FRAGMENT_LINES);
        if more > 0 {
            self.say(root, &format!("{}: and {more} more fragments", self.label));
        }
        self.fragments = state.fragments.len();
        let line = format!(
            "step {}: deflection {}, load {}, broken {}, re-solves {}, iterations {}, fragments {}",
            last.step,
            sig(last.deflection, 5),
            sig(last.load, 6),
            last.broken,
            last.resolves,
            last.iterations,
            last.fragments
        );
        match &self.bar {
            Some(b) => {
                b.set_position(last.step as u64);
                b.set_message(format!(
                    "load {}, broken {}",
                    sig(last.load, 4),
                    last.broken
                ));
                if state.done {
                    b.finish_and_clear();
                }
            }
            None if root && (saved || state.done) => crate::say!("{}: {line}", self.label),
            None => {}
        }
    }
}

/// Checkpoints and frames every `every` steps (and at the end), with progress.
pub struct Journal<'a> {
    world: &'a SimpleCommunicator,
    dir: PathBuf,
    every: usize,
    identity: Identity,
    /// Its steps are events.
    events: bool,
    /// Frames saved so far.
    pub frames: Vec<FrameInfo>,
    progress: Progress,
    checkpoints: usize,
    /// It continues a checkpoint ([`Journal::continue_from`]).
    resumed: bool,
    /// Result files of an earlier run, removed with the first checkpoint, which replaces
    /// that run's ([`Journal::replaces`]).
    stale: Vec<PathBuf>,
    abort_after: Option<usize>,
}

impl<'a> Journal<'a> {
    /// A journal writing into the checkpoint folder `dir`.
    pub fn new(
        world: &'a SimpleCommunicator,
        dir: PathBuf,
        every: usize,
        identity: Identity,
        steps: Option<usize>,
    ) -> Self {
        let label = format!("{} {}", identity.scene, identity.method);
        let progress = Progress::new(world.rank() == 0, label, steps);
        Journal {
            world,
            dir,
            every,
            progress,
            identity,
            events: steps.is_none(),
            frames: Vec::new(),
            checkpoints: 0,
            resumed: false,
            stale: Vec::new(),
            abort_after: env_whole(ABORT_AFTER_CHECKPOINT)
                .ok()
                .flatten()
                .map(|n| n as usize),
        }
    }

    /// Says where the checkpoints go, and where a run killed at a batch system's time
    /// limit continues from; or that the checkpoint continued is of a `finished` run.
    pub fn announce(&self, finished: bool) {
        let (label, dir) = (&self.progress.label, self.dir.display());
        let line = match self.every {
            _ if finished => format!(
                "{label}: the checkpoint in {dir} is of a finished run: nothing is solved, its results are written again"
            ),
            // One checkpoint at the end (a study's runs) leaves nothing to continue from.
            usize::MAX => format!("{label}: one checkpoint, at the end, into {dir}"),
            every => format!(
                "{label}: a checkpoint every {} into {dir} (a run stopped before its end continues with --resume {dir})",
                crate::names::count(every, if self.events { "event" } else { "step" }),
            ),
        };
        self.progress.say(self.world.rank() == 0, &line);
    }

    /// Continues the run of a checkpoint: its frames are this run's, and its state's
    /// fragments were reported by the run that wrote it.
    pub fn continue_from(&mut self, frames: Vec<FrameInfo>, state: &State) {
        self.frames = frames;
        self.progress.fragments = state.fragments.len();
        self.resumed = true;
    }

    /// The result files of an earlier run of the same scene and method, which the first
    /// checkpoint makes stale (it replaces that run's checkpoint): removed then, so that a
    /// run killed later leaves no finished results of another run beside its checkpoint.
    pub fn replaces(&mut self, files: &ResultFiles) {
        self.stale = files.all();
    }

    /// An error, before anything is written, unless the disk keeps the reserve free after
    /// a frame of `frame` bytes and its copy in the final HDF5 file: the frames add up over
    /// a run (one per checkpoint), and a full disk would break the run where it cannot be
    /// resumed.
    fn check_disk(&self, frame: u64) -> Result<(), String> {
        let reserve_mib = env_whole(DISK_RESERVE_MIB)
            .ok()
            .flatten()
            .unwrap_or(DEFAULT_DISK_RESERVE_MIB);
        let need = frame
            .saturating_mul(2)
            .saturating_add(reserve_mib.saturating_mul(1 << 20));
        let dir = self.dir.display();
        // The checkpoint folder is made by the first checkpoint: ask its nearest folder.
        let mut at = self.dir.as_path();
        while !at.exists() {
            at = match at.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
        }
        let free = crate::petsc::free_disk_bytes(at).map_err(|e| format!("{dir}: {e}"))?;
        if free < need {
            let mib = |b: u64| b >> 20;
            // A checkpoint of another run may be in the folder: only this run's continue.
            let last = if self.checkpoints > 0 || self.resumed {
                "the last one is complete and --resume continues from it once there is room"
            } else {
                "this run wrote none yet: run it again once there is room"
            };
            return Err(format!(
                "{dir}: the disk is nearly full ({} MiB free; the next checkpoint needs {} MiB and {reserve_mib} MiB stay free): it is not written; {last}",
                mib(free),
                mib(2 * frame).max(1)
            ));
        }
        Ok(())
    }

    /// Writes a frame and the checkpoint of `state` with its solution, each rank's
    /// block of the rows in turn into rank 0's files. Every rank calls it, and every rank
    /// gets the verdict.
    fn save(&mut self, state: &State, solved: &Solved<'_>) -> Result<(), Error> {
        let (world, root) = (self.world, self.world.rank() == 0);
        let (n, m) = solved.sizes();
        let room = match root {
            true => self.check_disk(checkpoint::frame_size(n, m) as u64),
            false => Ok(()),
        };
        agree(world, room.map_err(Error::Output))?;
        let dofs = solved.block_rows();
        let bs = solved.method.dofs_per_particle();
        // The point the step shows (an event's solve is at the full displacement).
        let f = state.shown_factor.unwrap_or(1.0);
        let displacement: Vec<f64> = dofs.chunks(bs).flat_map(|b| [f * b[0], f * b[1]]).collect();
        let step = state.steps_done;
        let file = |name: String| root.then(|| BlockWriter::create(&self.dir, &name));
        let mut frame = file(checkpoint::frame_file(step));
        blocks::write(world, &displacement, frame.as_mut(), checkpoint::f64_bytes);
        blocks::write(world, &solved.intact_rows(), frame.as_mut(), <[u8]>::to_vec);
        let mut solution = file(checkpoint::dofs_file(step));
        blocks::write(world, &dofs, solution.as_mut(), checkpoint::f64_bytes);
        let written = match (frame, solution) {
            (Some(frame), Some(solution)) => self.commit(state, frame, solution),
            _ => Ok(()),
        };
        agree(world, written.map_err(Error::Output))
    }

    /// Rank 0 completes the checkpoint of `state` whose frame and solution were written.
    fn commit(
        &mut self,
        state: &State,
        frame: BlockWriter,
        solution: BlockWriter,
    ) -> Result<(), String> {
        let last = state.log.last();
        let frame = FrameInfo::new(
            state.steps_done,
            last.map_or(0.0, |l| l.deflection),
            last.map_or(0.0, |l| l.load),
            frame.finish()?,
        );
        // A solution not written takes its step's frame with it (no manifest lists it).
        let solution = solution.finish().inspect_err(|_| {
            let _ = std::fs::remove_file(self.dir.join(&frame.file));
        })?;
        self.frames.retain(|f| f.step != frame.step);
        self.frames.push(frame);
        let saved = Saved {
            identity: self.identity.clone(),
            state: state.clone(),
            frames: self.frames.clone(),
        };
        checkpoint::commit(&self.dir, &saved, solution)?;
        // The earlier run's checkpoint is replaced now: its results go with it.
        for f in std::mem::take(&mut self.stale) {
            match std::fs::remove_file(&f) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(format!("{}: cannot remove: {e}", f.display()))
                }
                _ => {}
            }
        }
        Ok(())
    }
}

impl Recorder for Journal<'_> {
    fn record(&mut self, state: &State, solved: &Solved<'_>) -> Result<(), Error> {
        let root = self.world.rank() == 0;
        let save = state.done || state.steps_done.is_multiple_of(self.every);
        if save {
            self.save(state, solved)?;
            self.checkpoints += 1;
        }
        self.progress.update(root, state, save);
        if save && self.abort_after == Some(self.checkpoints) {
            if root {
                crate::tell!(
                    "error: stopped after checkpoint {} ({ABORT_AFTER_CHECKPOINT})",
                    self.checkpoints
                );
            }
            std::process::exit(3);
        }
        Ok(())
    }
}

/// The bonds of this rank's triangles, joined on rank 0 into the layer of every bond of
/// the lattice (none on the other ranks); every rank calls it.
pub fn bond_layer(world: &SimpleCommunicator, local: &LocalLattice) -> Option<BondLayer> {
    let points = &local.lattice.points;
    let (lo, hi) = bounding_box(&points[..local.owned]);
    let (mut all_lo, mut all_hi) = ([0.0; 2], [0.0; 2]);
    world.all_reduce_into(&lo[..], &mut all_lo[..], SystemOperation::min());
    world.all_reduce_into(&hi[..], &mut all_hi[..], SystemOperation::max());
    let mut layer = BondLayer::new(all_lo, all_hi);
    for &t in &local.counted {
        let tri = local.lattice.triangles[t];
        for e in 0..3 {
            layer.bond(points[tri[e]], points[tri[(e + 1) % 3]]);
        }
    }
    let root = world.process_at_rank(0);
    if world.rank() != 0 {
        root.reduce_into(&layer.pixels[..], SystemOperation::min());
        return None;
    }
    let mut joined = vec![0u8; layer.pixels.len()];
    root.reduce_into_root(&layer.pixels[..], &mut joined[..], SystemOperation::min());
    layer.pixels = joined;
    Some(layer)
}

/// What the result files of a run are made of; every rank holds the same but its own
/// block of the mesh and rank 0's bond layer.
pub struct Results<'a> {
    /// The ranks.
    pub world: &'a SimpleCommunicator,
    /// Result folder.
    pub out: &'a Path,
    /// `SCENE_METHOD`.
    pub stem: &'a str,
    /// This rank's block of the mesh.
    pub mesh: &'a MeshRows,
    /// The lattice's bonds, on rank 0 ([`bond_layer`]).
    pub bonds: Option<BondLayer>,
    /// The broken units.
    pub broken: &'a BrokenUnits,
    /// The finished run.
    pub state: &'a State,
    /// Its saved frames.
    pub frames: &'a [FrameInfo],
    /// Where the frames are (rank 0's).
    pub checkpoint_dir: &'a Path,
    /// Root attributes of the HDF5 file.
    pub attrs: Vec<(String, Attr)>,
    /// The XDMF time of a frame is its event number, not its deflection: an `event`
    /// run's deflection goes down as well as up, and ParaView plays frames sorted by time.
    pub time_is_event: bool,
}

/// The frames of a run's result file, read by rank 0 a block of rows at a time and each
/// block sent to the rank that writes it: no rank holds a frame whole. A frame rank 0
/// cannot read (or that changed since it was written) is noted ([`FrameStream::finish`])
/// and its rows sent as zeros, so that every rank goes on to the end of the file.
struct FrameStream<'a> {
    world: &'a SimpleCommunicator,
    dir: &'a Path,
    frames: std::slice::Iter<'a, FrameInfo>,
    sizes: (usize, usize),
    failed: Option<String>,
}

impl FrameStream<'_> {
    /// Rank 0's first failure to read a frame, if any.
    fn finish(self) -> Result<(), String> {
        self.failed.map_or(Ok(()), Err)
    }
}

impl Iterator for FrameStream<'_> {
    type Item = FrameRows;

    fn next(&mut self) -> Option<FrameRows> {
        let f = self.frames.next()?;
        let ((n, m), world, failed) = (self.sizes, self.world, &mut self.failed);
        // After a failure the file is discarded: the later frames are not read.
        let mut from = match failed {
            Some(_) => None,
            None => blocks::open(world, failed, || BlockReader::frame(self.dir, f, n, m)),
        };
        let displacement = blocks::read(world, n, 2, &mut from, failed, BlockReader::displacement);
        let intact = blocks::read(world, m, 3, &mut from, failed, BlockReader::intact);
        blocks::close(from, failed);
        Some(FrameRows {
            name: format!("{:06}", f.step),
            displacement,
            intact,
            attrs: vec![
                ("step".into(), Attr::Integer(f.step as i64)),
                ("deflection".into(), Attr::Number(f.deflection)),
                ("load".into(), Attr::Number(f.load)),
            ],
        })
    }
}

/// The result files of one method's fracture run, in `out` after `STEM_` (the scene's
/// and the method's names).
pub struct ResultFiles {
    /// The time series, `STEM_fracture.h5`.
    pub h5: PathBuf,
    /// Its XDMF, `STEM_fracture.xmf`.
    pub xmf: PathBuf,
    /// The drawing of the broken units, `STEM_crack.png`.
    pub crack: PathBuf,
    /// The load-deflection chart's name, `STEM_load` (its files: [`CHART_FILES`]).
    pub load: String,
    /// The folder.
    pub out: PathBuf,
    /// `SCENE_METHOD`.
    pub stem: String,
}

impl ResultFiles {
    /// The files of `stem` in `out`.
    pub fn of(out: &Path, stem: &str) -> Self {
        ResultFiles {
            h5: out.join(format!("{stem}_fracture.h5")),
            xmf: out.join(format!("{stem}_fracture.xmf")),
            crack: out.join(format!("{stem}_crack.png")),
            load: format!("{stem}_load"),
            out: out.to_path_buf(),
            stem: stem.to_string(),
        }
    }

    /// Every file.
    pub fn all(&self) -> Vec<PathBuf> {
        let charts = CHART_FILES.map(|e| self.out.join(format!("{}.{e}", self.load)));
        [self.h5.clone(), self.xmf.clone(), self.crack.clone()]
            .into_iter()
            .chain(charts)
            .collect()
    }
}

/// The result files of one method's fracture run ([`ResultFiles`]): the time series
/// written by every rank together, the others by rank 0; returns them on rank 0. Every
/// rank calls it, and every rank gets the time series' verdict.
pub fn write_results(mut r: Results<'_>) -> Result<Option<Vec<String>>, Error> {
    let (world, mesh, state, broken) = (r.world, r.mesh, r.state, r.broken);
    let (n, m) = (mesh.particles, mesh.triangles);
    let curve: Vec<f64> = state.curve.iter().flat_map(|&(d, f)| [d, f]).collect();
    let broken_at: Vec<f64> = state.order.iter().flat_map(|&u| broken.get(u).at).collect();
    let series = io::hdf5::SeriesRows {
        mesh,
        results: vec![
            ("curve".into(), 2, curve),
            ("broken_at".into(), 2, broken_at),
        ],
        attrs: std::mem::take(&mut r.attrs),
    };
    let files = ResultFiles::of(r.out, r.stem);
    let mut id = std::process::id();
    world.process_at_rank(0).broadcast_into(&mut id);
    let tmp = io::temporary_name_for(&files.h5, id);
    let mut stream = FrameStream {
        world,
        dir: r.checkpoint_dir,
        frames: r.frames.iter(),
        sizes: (n, m),
        failed: None,
    };
    let written =
        io::hdf5::write_series(world, &tmp, &files.h5, &series, r.frames.len(), &mut stream);
    let written = written.and(stream.finish());
    if let Err(e) = agree(world, written.map_err(Error::Output)) {
        if world.rank() == 0 {
            io::hdf5::discard(&tmp);
        }
        return Err(e);
    }
    if world.rank() != 0 {
        return Ok(None);
    }
    let mut set = FileSet::new();
    set.adopt(tmp, &files.h5);
    write_rank0_files(set, &files, r).map_err(Error::Output)?;
    Ok(Some(
        files
            .all()
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
    ))
}

/// Rank 0's result files of a run: the XDMF, committed with the time series staged in
/// `set`, then the crack drawing and the load chart.
fn write_rank0_files(mut set: FileSet, files: &ResultFiles, r: Results<'_>) -> Result<(), String> {
    let (n, m) = (r.mesh.particles, r.mesh.triangles);
    let Results {
        bonds,
        broken,
        state,
        frames,
        time_is_event,
        ..
    } = r;
    let times: Vec<(String, f64)> = frames
        .iter()
        .map(|f| {
            let time = if time_is_event {
                f.step as f64
            } else {
                f.deflection
            };
            (format!("{:06}", f.step), time)
        })
        .collect();
    let h5_name = files.h5.file_name().expect("a file name").to_string_lossy();
    set.text(
        &files.xmf,
        &io::xdmf::describe_series(&h5_name, n, m, &times),
    )?;
    set.commit()?;
    let (segments, deleted) = cracks(state.order.iter().map(|&u| broken.get(u).mark));
    let panel = CrackPanel {
        title: None,
        bonds: bonds.expect("rank 0's bond layer"),
        broken: segments,
        deleted,
    };
    io::draw::cracks_png(&files.crack, &[panel])?;
    let stem = &files.stem;
    let chart = Chart {
        title: format!("{stem}: load against deflection"),
        x_label: "deflection at the loaded point".into(),
        y_label: "load (per unit thickness)".into(),
        log_x: false,
        log_y: false,
        series: vec![Series::line(stem, state.curve.clone())],
    };
    chart.write(&files.out, &files.load)
}
