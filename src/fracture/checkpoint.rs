//! Restart files of a fracture run, in one folder per scene and method
//! (`OUT/SCENE_METHOD_checkpoint/`): `state-NNNNNN.json` (what the run has done),
//! `dofs-NNNNNN.bin` (the last solution, the next solve's initial guess) and the saved
//! frames `frame-NNNNNN.bin`. Each file is written under a temporary name, flushed to
//! disk and renamed; `MANIFEST.json` is written last the same way and names the complete
//! checkpoint with each file's size and checksum, so a crash while writing leaves the
//! previous checkpoint in force.

use super::{State, Strategy};
use crate::fnv::Fnv;
use crate::lattice::LatticeId;
use crate::names::Named;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// The manifest's name.
pub const MANIFEST: &str = crate::files::CHECKPOINT_MANIFEST;
const FORMAT: &str = "hlsm-par fracture checkpoint 2";
/// The largest manifest or state file read (bytes).
const MAX_TEXT: u64 = 1 << 30;

/// The revision of the rules that decide what breaks and when: raised whenever a change
/// would make a run continued from an older checkpoint differ from one run without a
/// stop. 1: checkpoints that carry no revision; 2: a unit breaks only when its demand
/// passes its limit by more than the tie (`fracture::over_limit`).
pub const BREAKING_RULES: u32 = 2;

/// What a checkpoint belongs to: a resumed run must match it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// The [`BREAKING_RULES`] of the hlsm-par that wrote it (1 if it wrote none).
    #[serde(default = "first_rules")]
    pub rules: u32,
    /// Scene name.
    pub scene: String,
    /// Method name.
    pub method: String,
    /// Strategy name.
    pub strategy: String,
    /// Load steps.
    pub steps: usize,
    /// Particles and triangles of the lattice.
    pub lattice: [usize; 2],
    /// Checksum of the lattice's coordinates and triangles.
    pub fingerprint: String,
    /// Tensile strength.
    pub tensile_strength: f64,
    /// The rest of what the results depend on: material, the method's parameters, the
    /// supports and prescribed values (a checksum of them).
    pub physics: String,
}

impl Identity {
    /// The identity of a run.
    pub fn new(
        scene: &str,
        method: &str,
        strategy: Strategy,
        steps: usize,
        lattice: LatticeId,
        tensile_strength: f64,
        physics: &str,
    ) -> Self {
        Identity {
            rules: BREAKING_RULES,
            scene: scene.into(),
            method: method.into(),
            strategy: strategy.name().into(),
            steps,
            lattice: [lattice.particles, lattice.triangles],
            fingerprint: format!("{:016x}", lattice.fingerprint),
            tensile_strength,
            physics: Fnv::of(physics.as_bytes()),
        }
    }

    /// What differs between the run of this identity (`there`, a checkpoint's) and that
    /// of `here`, one phrase each.
    pub fn differences(&self, here: &Identity) -> Vec<String> {
        let lattice =
            |i: &Identity| format!("{} particles, {} triangles", i.lattice[0], i.lattice[1]);
        // An event run takes none (its identity says 0).
        let steps = |i: &Identity| match i.strategy == Strategy::Event.name() {
            true => "none (event)".to_string(),
            false => i.steps.to_string(),
        };
        let pairs = [
            ("scene", self.scene.clone(), here.scene.clone()),
            ("method", self.method.clone(), here.method.clone()),
            ("strategy", self.strategy.clone(), here.strategy.clone()),
            ("load steps", steps(self), steps(here)),
            ("lattice", lattice(self), lattice(here)),
            (
                "tensile strength",
                self.tensile_strength.to_string(),
                here.tensile_strength.to_string(),
            ),
        ];
        let mut out: Vec<String> = pairs
            .into_iter()
            .filter(|(_, there, this)| there != this)
            .map(|(what, there, this)| format!("{what} {there} there, {this} in this run"))
            .collect();
        if self.lattice == here.lattice && self.fingerprint != here.fingerprint {
            out.push("the lattice's particles or triangles (as many, elsewhere)".into());
        }
        if self.physics != here.physics {
            out.push(
                "the method's layout and sub springs, material, calibration, loads or supports"
                    .into(),
            );
        }
        out
    }
}

/// The revision of checkpoints written before [`BREAKING_RULES`] was recorded.
fn first_rules() -> u32 {
    1
}

/// A saved frame of the time series.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameInfo {
    /// Step (or event).
    pub step: usize,
    /// Applied displacement.
    pub deflection: f64,
    /// Load.
    pub load: f64,
    /// File in the checkpoint folder.
    pub file: String,
    /// Its size (bytes).
    pub bytes: u64,
    /// Its checksum.
    pub fnv64: String,
}

/// The content of a state file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Saved {
    /// Whose run.
    pub identity: Identity,
    /// What it has done.
    pub state: State,
    /// The frames saved so far.
    pub frames: Vec<FrameInfo>,
}

#[derive(Serialize, Deserialize)]
struct Manifest {
    format: String,
    steps_done: usize,
    state: String,
    dofs: String,
    files: Vec<Listed>,
}

/// A file of a checkpoint as its manifest lists it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Listed {
    /// Its name in the folder.
    pub name: String,
    /// Its size (bytes).
    pub bytes: u64,
    /// Its checksum.
    pub fnv64: String,
}

/// The state file of the checkpoint after `step` steps.
pub fn state_file(step: usize) -> String {
    format!("state-{step:06}.json")
}

/// The solution file of the checkpoint after `step` steps.
pub fn dofs_file(step: usize) -> String {
    format!("dofs-{step:06}.bin")
}

/// The size of a frame of a lattice of `particles` and `triangles`: the displacement
/// (8 bytes a value, n x 2), then the intact flags (a byte each, m x 3).
pub fn frame_size(particles: usize, triangles: usize) -> usize {
    particles * 16 + triangles * 3
}

/// The checkpoint folder of a scene and method in `out`.
pub fn folder(out: &Path, scene: &str, method: &str) -> PathBuf {
    out.join(format!("{scene}_{method}_checkpoint"))
}

/// Writes `bytes` to `dir/name` durably ([`BlockWriter`]).
fn write_durably(dir: &Path, name: &str, bytes: &[u8]) -> Result<Listed, String> {
    let mut w = BlockWriter::create(dir, name);
    w.write(bytes);
    w.finish()
}

/// A file of the checkpoint folder written a block at a time (rank 0 takes each rank's
/// block of rows in turn, and never holds them all), durably: under a temporary name,
/// flushed to disk, renamed. The first failure is kept, and the blocks after it
/// skipped, for [`BlockWriter::finish`]; one dropped unfinished leaves no file.
pub struct BlockWriter {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
    listed: Listed,
    hash: Fnv,
    failed: Option<String>,
}

impl BlockWriter {
    /// Starts `dir/name` (making `dir` if need be).
    pub fn create(dir: &Path, name: &str) -> Self {
        let path = dir.join(name);
        let tmp = crate::io::temporary_name(&path);
        let file = std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::File::create(&tmp))
            .map(std::io::BufWriter::new);
        let (file, failed) = match file {
            Ok(f) => (Some(f), None),
            Err(e) => (None, Some(e.to_string())),
        };
        BlockWriter {
            path,
            tmp,
            file,
            listed: Listed {
                name: name.into(),
                bytes: 0,
                fnv64: String::new(),
            },
            hash: Fnv::default(),
            failed,
        }
    }

    /// Appends `b`.
    pub fn write(&mut self, b: &[u8]) {
        let Some(f) = &mut self.file else { return };
        match f.write_all(b) {
            Ok(()) => {
                self.hash.bytes(b);
                self.listed.bytes += b.len() as u64;
            }
            Err(e) => {
                self.failed = Some(e.to_string());
                self.file = None;
            }
        }
    }

    /// Flushes the file to disk and gives it its name; returns it as a manifest lists it.
    pub fn finish(mut self) -> Result<Listed, String> {
        let synced = match self.file.take() {
            Some(f) => f
                .into_inner()
                .map_err(|e| e.error().to_string())
                .and_then(|f| f.sync_all().map_err(|e| e.to_string()))
                .and_then(|()| std::fs::rename(&self.tmp, &self.path).map_err(|e| e.to_string())),
            None => Err(self.failed.take().unwrap_or_default()),
        };
        if let Err(e) = synced {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(format!("{}: cannot write: {e}", self.path.display()));
        }
        self.listed.fnv64 = self.hash.hex();
        self.tmp = PathBuf::new();
        Ok(std::mem::take(&mut self.listed))
    }
}

impl Drop for BlockWriter {
    fn drop(&mut self) {
        drop(self.file.take());
        if !self.tmp.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

fn sync_folder(dir: &Path) -> Result<(), String> {
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| format!("{}: cannot flush the folder: {e}", dir.display()))
}

/// Whether `name` is a plain file name (no folder, no `..`): a manifest names files in
/// its own folder only.
fn plain(name: &str) -> bool {
    !name.is_empty() && name != "." && name != ".." && !name.contains(['/', '\\'])
}

/// Numbers as the checkpoint's files hold them (8 bytes each, little-endian).
pub fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn f64_from(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

/// A file of the checkpoint folder read back a block of rows at a time, in the file's
/// order (a frame: the displacement's rows, then the intact flags' rows), so that no
/// reader holds it whole; its size is checked first and its checksum at the end
/// ([`BlockReader::finish`]).
pub struct BlockReader {
    path: PathBuf,
    file: std::io::BufReader<std::fs::File>,
    hash: Fnv,
    fnv64: String,
}

impl BlockReader {
    /// Opens `dir/listed.name`: an error unless it has the size `listed` gives.
    pub fn open(dir: &Path, listed: &Listed) -> Result<Self, String> {
        let path = dir.join(&listed.name);
        Self::open_checked(dir, listed).map_err(|e| match e {
            Checked::Unreadable(e) => format!("{}: {e}", path.display()),
            Checked::Changed => Self::changed(&path),
        })
    }

    /// [`BlockReader::open`], its failure told apart: unreadable (a FIFO in the file's
    /// place too: [`crate::files::open_regular`]), or not of the size listed.
    fn open_checked(dir: &Path, listed: &Listed) -> Result<Self, Checked> {
        let path = dir.join(&listed.name);
        let (file, len) =
            crate::files::open_regular(&path).map_err(|e| Checked::Unreadable(e.to_string()))?;
        if len != listed.bytes {
            return Err(Checked::Changed);
        }
        Ok(BlockReader {
            file: std::io::BufReader::new(file),
            path,
            hash: Fnv::default(),
            fnv64: listed.fnv64.clone(),
        })
    }

    /// Opens the frame `f` in `dir` of a lattice of `particles` and `triangles`: an error
    /// unless the file has a frame's size and the size `f` lists.
    pub fn frame(
        dir: &Path,
        f: &FrameInfo,
        particles: usize,
        triangles: usize,
    ) -> Result<Self, String> {
        let path = dir.join(&f.file);
        let want = frame_size(particles, triangles) as u64;
        let meta = std::fs::metadata(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        if !meta.is_file() {
            return Err(format!("{}: not a regular file", path.display()));
        }
        let len = meta.len();
        if len != want {
            return Err(format!("{}: {len} bytes, expected {want}", path.display()));
        }
        BlockReader::open(dir, &f.listed())
    }

    /// Read long after it was written or checked (a run's result takes every frame): what
    /// changed it since (an edit, another run) must not reach the result.
    fn changed(path: &Path) -> String {
        format!(
            "{}: does not match its checksum in {MANIFEST}: the file changed since it was written",
            path.display()
        )
    }

    fn bytes(&mut self, n: usize) -> Result<Vec<u8>, String> {
        self.next_bytes(n)
            .map_err(|e| format!("{}: {e}", self.path.display()))
    }

    /// The next `n` bytes, hashed.
    fn next_bytes(&mut self, n: usize) -> std::io::Result<Vec<u8>> {
        let mut b = vec![0; n];
        self.file.read_exact(&mut b)?;
        self.hash.bytes(&b);
        Ok(b)
    }

    /// The next `values` numbers.
    pub fn numbers(&mut self, values: usize) -> Result<Vec<f64>, String> {
        self.bytes(8 * values).map(|b| f64_from(&b))
    }

    /// The displacement of the next `rows` particles.
    pub fn displacement(&mut self, rows: usize) -> Result<Vec<f64>, String> {
        self.numbers(2 * rows)
    }

    /// The intact flags (1 intact, 0 broken) of the next `rows` triangles' pieces.
    pub fn intact(&mut self, rows: usize) -> Result<Vec<u8>, String> {
        self.bytes(3 * rows)
            .map(|b| b.into_iter().map(|x| u8::from(x != 0)).collect())
    }

    /// An error unless the whole file was read and matches its checksum.
    pub fn finish(mut self) -> Result<(), String> {
        let mut rest = [0u8; 1];
        let more = self.file.read(&mut rest).map_or(true, |n| n > 0);
        if more || self.hash.hex() != self.fnv64 {
            return Err(Self::changed(&self.path));
        }
        Ok(())
    }
}

/// The file of the frame of step `step`.
pub fn frame_file(step: usize) -> String {
    format!("frame-{step:06}.bin")
}

impl FrameInfo {
    /// The frame of step `step`, at `deflection` and `load`, in the file `listed`.
    pub fn new(step: usize, deflection: f64, load: f64, listed: Listed) -> Self {
        FrameInfo {
            step,
            deflection,
            load,
            file: listed.name,
            bytes: listed.bytes,
            fnv64: listed.fnv64,
        }
    }

    /// Its file as a manifest lists it.
    pub fn listed(&self) -> Listed {
        Listed {
            name: self.file.clone(),
            bytes: self.bytes,
            fnv64: self.fnv64.clone(),
        }
    }
}

/// Makes each of the checkpoint folders `dirs` (if it is not there and `make`) and locks
/// it for this process (an advisory lock, released when the process ends, however it
/// ends): a second run writing into a folder removed the first one's files (each
/// checkpoint clears what its manifest does not list) and overwrote its frames. A folder
/// another process holds is refused, and those made here removed; one that is not there
/// and not to be made is left to the reading of the checkpoint to report.
pub fn lock_folders(
    dirs: &[PathBuf],
    make: bool,
) -> Result<Vec<std::fs::File>, crate::error::Error> {
    use crate::error::Error;
    let mut made = Vec::new();
    let locked = dirs
        .iter()
        .filter(|dir| make || dir.is_dir())
        .map(|dir| {
            if !dir.exists() {
                std::fs::create_dir_all(dir).map_err(|e| {
                    Error::of_io(format!("{}: cannot create: {e}", dir.display()), &e)
                })?;
                made.push(dir.clone());
            }
            let folder = std::fs::File::open(dir)
                .map_err(|e| Error::Input(format!("{}: cannot open: {e}", dir.display())))?;
            match folder.try_lock() {
                Ok(()) => Ok(folder),
                Err(std::fs::TryLockError::WouldBlock) => Err(Error::Input(format!(
                    "{}: another run is writing its checkpoints into this folder: wait for it to end, or give another --out",
                    dir.display()
                ))),
                Err(std::fs::TryLockError::Error(e)) => Err(Error::Input(format!(
                    "{}: cannot lock: {e}",
                    dir.display()
                ))),
            }
        })
        .collect::<Result<Vec<_>, Error>>();
    if locked.is_err() {
        made.iter().for_each(|d| {
            let _ = std::fs::remove_dir(d);
        });
    }
    locked
}

/// Completes the checkpoint of `saved` in `dir`, whose solution is the file `dofs`
/// (written there, [`dofs_file`], as its step's frame): the state, then the manifest
/// last (should either fail, the step's files are removed); then removes the
/// files of older checkpoints and frames `saved` no longer lists, and temporary files a
/// run killed while it wrote them left (the folder is this run's: [`lock_folders`]).
pub fn commit(dir: &Path, saved: &Saved, dofs: Listed) -> Result<(), String> {
    let step = saved.state.steps_done;
    // What this checkpoint adds, removed if it fails before its manifest is in place: no
    // manifest lists them, and they would take the room a resumed run needs.
    let dofs_name = dofs.name.clone();
    let unlisted = |e: String| {
        for name in [state_file(step), dofs_name.clone(), frame_file(step)] {
            let _ = std::fs::remove_file(dir.join(name));
        }
        e
    };
    let json = serde_json::to_vec(saved).map_err(|e| e.to_string())?;
    let state = write_durably(dir, &state_file(step), &json).map_err(unlisted)?;
    let manifest = Manifest {
        format: FORMAT.into(),
        steps_done: step,
        state: state.name.clone(),
        dofs: dofs.name.clone(),
        files: [state, dofs]
            .into_iter()
            .chain(saved.frames.iter().map(FrameInfo::listed))
            .collect(),
    };
    let text = serde_json::to_vec_pretty(&manifest).map_err(|e| e.to_string())?;
    // The renames above reach the disk before the manifest that names their files.
    sync_folder(dir)
        .and_then(|()| write_durably(dir, MANIFEST, &text))
        .map_err(unlisted)?;
    sync_folder(dir)?;
    let keep: Vec<&str> = manifest.files.iter().map(|f| f.name.as_str()).collect();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let ours = ["state-", "dofs-", "frame-"]
                .iter()
                .any(|p| name.starts_with(p))
                || name.contains(".partial-");
            if ours && !keep.contains(&name.as_str()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    Ok(())
}

/// Reads the checkpoint in `dir` (checking every file it names, a block at a time), and
/// refuses it unless it belongs to `expect`; returns its state and its solution's file
/// (to read with a [`BlockReader`]).
pub fn read(dir: &Path, expect: &Identity) -> Result<(Saved, Listed), String> {
    let bad = |what: String| format!("--resume {}: {what}", dir.display());
    let manifest_path = dir.join(MANIFEST);
    if !dir.is_dir() {
        let what = match std::fs::metadata(dir) {
            Ok(_) => "not a folder (a checkpoint is a folder, OUT/SCENE_METHOD_checkpoint)".into(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => "no such folder".into(),
            Err(e) => format!("cannot read: {e}"),
        };
        return Err(bad(what));
    }
    let missing = std::fs::symlink_metadata(&manifest_path)
        .is_err_and(|e| e.kind() == std::io::ErrorKind::NotFound);
    if missing {
        return Err(bad(format!(
            "no {MANIFEST}: not a checkpoint folder, or no checkpoint was completed"
        )));
    }
    let text = crate::files::read_limited(&manifest_path, MAX_TEXT).map_err(bad)?;
    let m: Manifest =
        serde_json::from_str(&text).map_err(|e| bad(format!("{MANIFEST} is corrupt: {e}")))?;
    if m.format != FORMAT {
        return Err(bad(format!(
            "{MANIFEST}: format '{}', expected '{FORMAT}'",
            m.format
        )));
    }
    let listed = |name: &str| {
        m.files
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| bad(format!("{MANIFEST} does not list {name}")))
    };
    let (state_listed, dofs_listed) = (listed(&m.state)?.clone(), listed(&m.dofs)?.clone());
    if state_listed.bytes > MAX_TEXT {
        return Err(bad(format!(
            "{}: {} bytes, more than the limit of {MAX_TEXT}",
            m.state, state_listed.bytes
        )));
    }
    for f in &m.files {
        if !plain(&f.name) {
            return Err(bad(format!(
                "{MANIFEST} names '{}', not a file of its folder",
                f.name
            )));
        }
    }
    // The state first: a checkpoint of another run, or with frames of another size, is
    // refused before its frames are read.
    let mut state_json = Vec::new();
    verify(dir, &state_listed, |block| {
        state_json.extend_from_slice(block)
    })
    .map_err(bad)?;
    let saved: Saved = serde_json::from_slice(&state_json)
        .map_err(|e| bad(format!("{} is corrupt: {e}", m.state)))?;
    let id = &saved.identity;
    if id.rules != expect.rules {
        return Err(bad(format!(
            "the checkpoint was written under revision {} of the breaking rules, this hlsm-par uses revision {}: its run cannot be continued the same way; start it again",
            id.rules, expect.rules
        )));
    }
    if id != expect {
        return Err(bad(format!(
            "the checkpoint is of another run (scene {} with {}): {}",
            id.scene,
            id.method,
            id.differences(expect).join("; ")
        )));
    }
    let steps_done = saved.state.steps_done;
    if m.steps_done != steps_done {
        return Err(bad(format!(
            "{MANIFEST} says {} steps done, {} {steps_done}: corrupt checkpoint",
            m.steps_done, m.state
        )));
    }
    // The names the refusals of the content give ([`state_file`], [`dofs_file`]).
    if m.state != state_file(steps_done) || m.dofs != dofs_file(steps_done) {
        return Err(bad(format!(
            "{MANIFEST} names {} and {} for step {steps_done}, not {} and {}: corrupt checkpoint",
            m.state,
            m.dofs,
            state_file(steps_done),
            dofs_file(steps_done)
        )));
    }
    let steps: Vec<usize> = saved.frames.iter().map(|f| f.step).collect();
    let ascending = steps.windows(2).all(|w| w[0] < w[1]);
    if !ascending || steps.last().is_some_and(|&last| last > steps_done) {
        return Err(bad(format!(
            "the frames' steps {steps:?} are not ascending up to the {steps_done} steps done: corrupt checkpoint"
        )));
    }
    // The results read every frame at the end: one of another size would fail the run
    // there, after its checkpoint had been rewritten.
    let frame = frame_size(id.lattice[0], id.lattice[1]) as u64;
    for f in &saved.frames {
        if !plain(&f.file) || !m.files.contains(&f.listed()) {
            return Err(bad(format!(
                "frame '{}' is not listed in {MANIFEST} with its size and checksum",
                f.file
            )));
        }
        if f.bytes != frame {
            return Err(bad(format!(
                "{}: {} bytes, a frame of this lattice ({} particles, {} triangles) has {frame}: corrupt checkpoint",
                f.file, f.bytes, id.lattice[0], id.lattice[1]
            )));
        }
    }
    if dofs_listed.bytes % 8 != 0 {
        return Err(bad(format!(
            "{}: {} bytes, not a whole number of values: corrupt checkpoint",
            m.dofs, dofs_listed.bytes
        )));
    }
    // Then every other file, a block at a time: a frame or the solution is never held
    // whole; their numbers are checked on the way (finite displacements, intact flags
    // of 0 or 1).
    let values = id.lattice[0] as u64 * 16;
    for f in m.files.iter().filter(|f| f.name != m.state) {
        let is_frame = saved.frames.iter().any(|s| s.file == f.name);
        let numbers = if f.name == m.dofs {
            f.bytes
        } else if is_frame {
            values
        } else {
            0
        };
        let (mut at, mut finite, mut flags) = (0u64, true, true);
        verify(dir, f, |block| {
            // Blocks are whole numbers of values, and the flags start on a value's end.
            let split = numbers.saturating_sub(at).min(block.len() as u64) as usize;
            finite &= f64_from(&block[..split]).iter().all(|v| v.is_finite());
            flags &= !is_frame || block[split..].iter().all(|&b| b <= 1);
            at += block.len() as u64;
        })
        .map_err(bad)?;
        if !finite {
            return Err(bad(format!("{} holds a number that is not finite", f.name)));
        }
        if !flags {
            return Err(bad(format!(
                "{}: an intact flag that is neither 0 nor 1: corrupt checkpoint",
                f.name
            )));
        }
    }
    Ok((saved, dofs_listed))
}

/// [`check_file`] with its failure said as a refusal of the checkpoint.
fn verify(dir: &Path, f: &Listed, each: impl FnMut(&[u8])) -> Result<(), String> {
    check_file(dir, f, each).map_err(|c| match c {
        Checked::Unreadable(e) => format!(
            "{} is missing or unreadable ({e}): partial checkpoint",
            f.name
        ),
        Checked::Changed => format!(
            "{} does not match its checksum in {MANIFEST}: corrupt checkpoint",
            f.name
        ),
    })
}

/// Why a listed file failed its check.
enum Checked {
    /// It cannot be read (or is not there).
    Unreadable(String),
    /// Its size or checksum is not the listed one.
    Changed,
}

/// Reads the file `f` of `dir` a block at a time, handing each block to `each`, and
/// checks its size and checksum against the listed ones.
fn check_file(dir: &Path, f: &Listed, mut each: impl FnMut(&[u8])) -> Result<(), Checked> {
    /// Bytes read at a time (a whole number of values).
    const BLOCK: u64 = 1 << 20;
    let mut reader = BlockReader::open_checked(dir, f)?;
    let mut left = f.bytes;
    while left > 0 {
        let n = left.min(BLOCK);
        let block = reader
            .next_bytes(n as usize)
            .map_err(|e| Checked::Unreadable(e.to_string()))?;
        each(&block);
        left -= n;
    }
    reader.finish().map_err(|_| Checked::Changed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint of `saved` with the solution `dofs`, as a run writes it.
    fn write(dir: &Path, saved: &Saved, dofs: &[f64]) -> Result<(), String> {
        let mut w = BlockWriter::create(dir, &dofs_file(saved.state.steps_done));
        w.write(&f64_bytes(dofs));
        commit(dir, saved, w.finish()?)
    }

    /// The checkpoint in `dir` with its solution, read as a resumed run reads it.
    fn read(dir: &Path, expect: &Identity) -> Result<(Saved, Vec<f64>), String> {
        let (saved, dofs) = super::read(dir, expect)?;
        let mut r = BlockReader::open(dir, &dofs)?;
        let values = r.numbers(dofs.bytes as usize / 8)?;
        r.finish().map(|()| (saved, values))
    }

    /// The frame of `bytes` at step `step`, as a run writes it.
    fn write_frame(
        dir: &Path,
        step: usize,
        deflection: f64,
        load: f64,
        bytes: &[u8],
    ) -> Result<FrameInfo, String> {
        let mut w = BlockWriter::create(dir, &frame_file(step));
        w.write(bytes);
        Ok(FrameInfo::new(step, deflection, load, w.finish()?))
    }

    /// A frame of the test lattice (3 particles, 1 triangle): six displacement values of
    /// bytes 7, then the intact flags 1, 1, 0.
    fn frame_bytes() -> Vec<u8> {
        [vec![7u8; 48], vec![1, 1, 0]].concat()
    }

    fn saved() -> Saved {
        let lattice = crate::lattice::Lattice {
            points: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            triangles: vec![[0, 1, 2]],
        };
        Saved {
            identity: Identity::new("s", "lsm", Strategy::All, 10, lattice.id(), 1.0, "p"),
            state: State {
                steps_done: 3,
                order: vec![2, 0],
                curve: vec![(0.0, 0.0), (0.1, 2.0)],
                ..State::default()
            },
            frames: vec![],
        }
    }

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hlsm-ckpt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_checkpoint_reads_back_and_refuses_another_run() {
        let d = dir("roundtrip");
        let s = saved();
        write(&d, &s, &[1.5, -2.0]).unwrap();
        let (back, dofs) = read(&d, &s.identity).unwrap();
        assert_eq!(back, s);
        assert_eq!(dofs, vec![1.5, -2.0]);
        let mut other = s.identity.clone();
        other.method = "fem".into();
        let e = read(&d, &other).unwrap_err();
        assert!(
            e.contains("checkpoint is of another run (scene s with lsm): method lsm there, fem in this run"),
            "{e}"
        );
        // An event run has no load steps (its identity's 0 is not a count).
        let mut event = s.identity.clone();
        (event.strategy, event.steps) = (Strategy::Event.name().into(), 0);
        let e = read(&d, &event).unwrap_err();
        assert!(
            e.contains("strategy all there, event in this run; load steps 10 there, none (event) in this run"),
            "{e}"
        );
        // Written under other breaking rules (an older hlsm-par: no revision).
        let mut older = s.clone();
        older.identity.rules = 1;
        write(&d, &older, &[1.5, -2.0]).unwrap();
        let e = read(&d, &s.identity).unwrap_err();
        assert!(e.contains("revision 1 of the breaking rules"), "{e}");
        // An identity without the field reads as revision 1.
        let mut json = serde_json::to_value(&s.identity).unwrap();
        json.as_object_mut().unwrap().remove("rules");
        let old: Identity = serde_json::from_value(json).unwrap();
        assert_eq!(old.rules, 1);
        assert_eq!(s.identity.rules, BREAKING_RULES);
        // A newer checkpoint replaces the older files, and a killed run's temporary ones.
        std::fs::write(d.join("MANIFEST.partial-412.json"), "{").unwrap();
        std::fs::write(d.join("dofs-000009.partial-7.bin"), "").unwrap();
        let mut s2 = s.clone();
        s2.state.steps_done = 4;
        write(&d, &s2, &[0.0, 0.0]).unwrap();
        let names: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// A checkpoint (in a folder of `name`) with one frame of the right size, read back.
    fn with_frame(name: &str) -> (PathBuf, Saved) {
        let d = dir(name);
        let mut s = saved();
        s.frames
            .push(write_frame(&d, 3, 0.1, 2.0, &frame_bytes()).unwrap());
        write(&d, &s, &[1.0]).unwrap();
        assert!(read(&d, &s.identity).is_ok());
        (d, s)
    }

    #[test]
    fn another_runs_checkpoint_is_refused_before_its_frames_are_read() {
        let (d, s) = with_frame("state-first");
        // A frame that cannot be read: the identity says first that it is of no use.
        std::fs::remove_file(d.join(&s.frames[0].file)).unwrap();
        std::fs::create_dir(d.join(&s.frames[0].file)).unwrap();
        let mut other = s.identity.clone();
        other.method = "fem".into();
        let e = read(&d, &other).unwrap_err();
        assert!(e.contains("checkpoint is of another run"), "{e}");
        let e = read(&d, &s.identity).unwrap_err();
        assert!(
            e.contains("frame-000003.bin is missing or unreadable"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_frame_the_state_describes_otherwise_than_the_manifest_is_refused() {
        let (d, s) = with_frame("frame");
        // The state says one size, the manifest (and the file) another: the state
        // edited and its checksum in the manifest made anew.
        let mpath = d.join(MANIFEST);
        let mut m: Manifest = serde_json::from_slice(&std::fs::read(&mpath).unwrap()).unwrap();
        let mut forged = s.clone();
        forged.frames[0].bytes = 52;
        let json = serde_json::to_vec(&forged).unwrap();
        std::fs::write(d.join(&m.state), &json).unwrap();
        let entry = m.files.iter_mut().find(|f| f.name == m.state).unwrap();
        (entry.bytes, entry.fnv64) = (json.len() as u64, Fnv::of(&json));
        std::fs::write(&mpath, serde_json::to_vec(&m).unwrap()).unwrap();
        let e = read(&d, &s.identity).unwrap_err();
        assert!(e.contains("with its size and checksum"), "{e}");
        // A frame past the steps done, signed again; a manifest whose steps are not the
        // state's.
        let mut late = s.clone();
        late.frames[0].step = 4;
        write(&d, &late, &[1.0]).unwrap();
        let e = read(&d, &s.identity).unwrap_err();
        assert!(
            e.contains("the frames' steps [4] are not ascending up to the 3 steps done"),
            "{e}"
        );
        write(&d, &s, &[1.0]).unwrap();
        let mut m: Manifest = serde_json::from_slice(&std::fs::read(&mpath).unwrap()).unwrap();
        m.steps_done = 2;
        std::fs::write(&mpath, serde_json::to_vec(&m).unwrap()).unwrap();
        let e = read(&d, &s.identity).unwrap_err();
        assert!(e.contains("says 2 steps done"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Replaces `name` in the checkpoint `d` by `bytes` and signs it again in the
    /// manifest (and in the state, for a frame): a forgery the checksums cannot find.
    fn resign(d: &Path, name: &str, bytes: &[u8]) {
        std::fs::write(d.join(name), bytes).unwrap();
        let mpath = d.join(MANIFEST);
        let mut m: Manifest = serde_json::from_slice(&std::fs::read(&mpath).unwrap()).unwrap();
        let state_path = d.join(&m.state);
        let mut state: Saved =
            serde_json::from_slice(&std::fs::read(&state_path).unwrap()).unwrap();
        for f in state.frames.iter_mut().filter(|f| f.file == name) {
            (f.bytes, f.fnv64) = (bytes.len() as u64, Fnv::of(bytes));
        }
        let json = serde_json::to_vec(&state).unwrap();
        std::fs::write(&state_path, &json).unwrap();
        for f in &mut m.files {
            if f.name == name {
                (f.bytes, f.fnv64) = (bytes.len() as u64, Fnv::of(bytes));
            }
            if f.name == m.state {
                (f.bytes, f.fnv64) = (json.len() as u64, Fnv::of(&json));
            }
        }
        std::fs::write(&mpath, serde_json::to_vec(&m).unwrap()).unwrap();
    }

    #[test]
    fn a_frame_or_solution_of_another_size_is_refused_though_signed() {
        // A frame's size follows from the lattice: one of another size, signed in the
        // manifest and the state, was read at the end of the continued run, which then
        // failed with its checkpoint rewritten.
        let (d, s) = with_frame("frame-size");
        resign(&d, &s.frames[0].file, &[7u8; 50]);
        let e = read(&d, &s.identity).unwrap_err();
        assert!(
            e.contains("frame-000003.bin: 50 bytes, a frame of this lattice (3 particles, 1 triangles) has 51: corrupt checkpoint"),
            "{e}"
        );
        // A frame of the right size, signed again, with a number or a flag no run writes:
        // it went into the results (a hostile pass).
        let mut nan = frame_bytes();
        nan[8..16].copy_from_slice(&f64::NAN.to_le_bytes());
        resign(&d, &s.frames[0].file, &nan);
        let e = read(&d, &s.identity).unwrap_err();
        assert!(
            e.ends_with("frame-000003.bin holds a number that is not finite"),
            "{e}"
        );
        let mut flag = frame_bytes();
        flag[49] = 2;
        resign(&d, &s.frames[0].file, &flag);
        let e = read(&d, &s.identity).unwrap_err();
        assert!(
            e.ends_with(
                "frame-000003.bin: an intact flag that is neither 0 nor 1: corrupt checkpoint"
            ),
            "{e}"
        );
        std::fs::write(d.join(&s.frames[0].file), frame_bytes()).unwrap();
        write(&d, &s, &[1.0]).unwrap();
        resign(&d, &dofs_file(3), &[0u8; 12]);
        let e = read(&d, &s.identity).unwrap_err();
        assert!(
            e.contains("dofs-000003.bin: 12 bytes, not a whole number of values"),
            "{e}"
        );
        // The manifest names the files the refusals name.
        write(&d, &s, &[1.0]).unwrap();
        let mpath = d.join(MANIFEST);
        let mut m: Manifest = serde_json::from_slice(&std::fs::read(&mpath).unwrap()).unwrap();
        std::fs::rename(d.join(&m.dofs), d.join("dofs-000002.bin")).unwrap();
        let listed = m.files.iter_mut().find(|f| f.name == m.dofs).unwrap();
        listed.name = "dofs-000002.bin".into();
        m.dofs = listed.name.clone();
        std::fs::write(&mpath, serde_json::to_vec(&m).unwrap()).unwrap();
        let e = read(&d, &s.identity).unwrap_err();
        assert!(
            e.contains("names state-000003.json and dofs-000002.bin for step 3"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_checkpoint_folder_another_run_holds_is_refused() {
        let d = dir("lock");
        let other = dir("lock-made");
        let held = lock_folders(std::slice::from_ref(&d), true).unwrap();
        assert!(d.is_dir());
        // Refused while held (flock: another open of the folder conflicts, in this
        // process too), and the folder it made for the other is gone.
        let e = lock_folders(&[other.clone(), d.clone()], true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("another run is writing its checkpoints"), "{e}");
        assert!(!other.exists());
        drop(held);
        let again = lock_folders(std::slice::from_ref(&d), true).unwrap();
        drop(again);
        // A folder to resume from is never made.
        let missing = dir("lock-missing");
        assert!(lock_folders(std::slice::from_ref(&missing), false)
            .unwrap()
            .is_empty());
        assert!(!missing.exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_frame_changed_after_it_was_written_is_refused() {
        let d = dir("frame-changed");
        let bytes: Vec<u8> = (0..(2 * 16 + 3)).map(|i| i as u8).collect();
        let f = write_frame(&d, 5, 0.1, 2.0, &bytes).unwrap();
        // Read in two blocks of rows, as two ranks take them.
        let read = || {
            let mut r = BlockReader::frame(&d, &f, 2, 1)?;
            let u = [r.displacement(1)?, r.displacement(1)?].concat();
            let intact = [r.intact(0)?, r.intact(1)?].concat();
            r.finish().map(|()| (u, intact))
        };
        let (u, intact) = read().unwrap();
        assert_eq!(u, f64_from(&bytes[..32]));
        assert_eq!(intact, vec![1, 1, 1]);
        let mut other = bytes.clone();
        other[3] ^= 1;
        std::fs::write(d.join(&f.file), &other).unwrap();
        let e = read().unwrap_err();
        assert!(e.contains("does not match its checksum"), "{e}");
        other.push(0);
        std::fs::write(d.join(&f.file), &other).unwrap();
        let e = read().unwrap_err();
        assert!(e.contains("36 bytes, expected 35"), "{e}");
        std::fs::remove_file(d.join(&f.file)).unwrap();
        std::fs::create_dir(d.join(&f.file)).unwrap();
        let e = read().unwrap_err();
        assert!(e.ends_with("frame-000005.bin: not a regular file"), "{e}");
        // A FIFO in its place is refused, not waited on (an open for reading waits for a
        // writer).
        std::fs::remove_dir(d.join(&f.file)).unwrap();
        crate::petsc::make_fifo(&d.join(&f.file)).unwrap();
        let e = BlockReader::open(&d, &f.listed()).err().unwrap();
        assert!(e.ends_with("frame-000005.bin: not a regular file"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_file_written_by_blocks_is_whole_or_not_there() {
        let d = dir("blocks");
        let mut w = BlockWriter::create(&d, "x.bin");
        w.write(b"abc");
        w.write(b"de");
        let listed = w.finish().unwrap();
        assert_eq!((listed.bytes, listed.fnv64), (5, Fnv::of(b"abcde")));
        assert_eq!(std::fs::read(d.join("x.bin")).unwrap(), b"abcde");
        // Dropped unfinished (a checkpoint whose other file failed): nothing is left.
        let mut w = BlockWriter::create(&d, "y.bin");
        w.write(b"abc");
        drop(w);
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, ["x.bin"]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_checkpoint_that_fails_before_its_manifest_leaves_none_of_its_files() {
        let d = dir("failed-commit");
        let s = saved();
        let step = s.state.steps_done;
        let frame = write_frame(&d, step, 0.1, 2.0, &frame_bytes()).unwrap();
        let mut w = BlockWriter::create(&d, &dofs_file(step));
        w.write(&f64_bytes(&[1.0]));
        let dofs = w.finish().unwrap();
        // The manifest cannot be renamed into place over a folder.
        std::fs::create_dir(d.join(MANIFEST)).unwrap();
        let mut with_frame = s.clone();
        with_frame.frames.push(frame);
        assert!(commit(&d, &with_frame, dofs).is_err());
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, [MANIFEST], "{left:?}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn numbers_read_back_to_the_last_bit() {
        // serde_json without its exact float parsing read this strength 1 ulp off, and
        // the checkpoint of its own run was refused as another run's.
        let d = dir("exact");
        let lattice = crate::lattice::Lattice {
            points: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            triangles: vec![[0, 1, 2]],
        };
        let mut s = saved();
        s.identity = Identity::new(
            "s",
            "lsm",
            Strategy::All,
            10,
            lattice.id(),
            1.1990323272683179,
            "p",
        );
        s.state.curve = vec![(0.0, 0.0), (0.1, 1.1990323272683179), (0.2, 2.0f64.sqrt())];
        write(&d, &s, &[1.0 / 3.0, -2.0]).unwrap();
        let (back, dofs) = read(&d, &s.identity).unwrap();
        assert_eq!(back, s);
        assert_eq!(dofs, vec![1.0 / 3.0, -2.0]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_corrupt_or_partial_checkpoint_is_refused() {
        let d = dir("corrupt");
        let s = saved();
        write(&d, &s, &[1.0, 2.0]).unwrap();
        let dofs = d.join("dofs-000003.bin");
        std::fs::write(&dofs, [0u8; 16]).unwrap();
        assert!(read(&d, &s.identity).unwrap_err().contains("checksum"));
        std::fs::remove_file(&dofs).unwrap();
        assert!(read(&d, &s.identity)
            .unwrap_err()
            .contains("partial checkpoint"));
        std::fs::remove_file(d.join(MANIFEST)).unwrap();
        assert!(read(&d, &s.identity)
            .unwrap_err()
            .contains("no MANIFEST.json"));
        // Something else in its place is named for what it is.
        std::fs::create_dir(d.join(MANIFEST)).unwrap();
        let e = read(&d, &s.identity).unwrap_err();
        assert!(e.ends_with("MANIFEST.json: not a regular file"), "{e}");
        std::fs::remove_dir(d.join(MANIFEST)).unwrap();
        crate::petsc::make_fifo(&d.join(MANIFEST)).unwrap();
        let e = read(&d, &s.identity).unwrap_err();
        assert!(e.ends_with("MANIFEST.json: not a regular file"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
