//! Helpers for tests that run the `hlsm-par` binary under `mpirun`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// How long a run may take before it counts as a hang ([`mpirun`]).
pub const HANG_S: u64 = 120;

/// `mpirun --oversubscribe`, ended after [`HANG_S`] (a hang fails the test), with the
/// environment OpenMPI needs here; add `-n N` and the program.
pub fn mpirun() -> Command {
    mpirun_for(HANG_S)
}

/// [`mpirun`] ended after `seconds`: for runs that take a minute alone (a study), which
/// the tests running beside them on two cores may slow down several-fold.
pub fn mpirun_for(seconds: u64) -> Command {
    let mut c = Command::new("timeout");
    c.args([&seconds.to_string(), "mpirun", "--oversubscribe"])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .env("OMPI_MCA_pml", "ob1")
        .env_remove("PETSC_OPTIONS");
    c
}

/// The example `name` (a file in `tests/examples`), which cargo builds beside the test
/// binaries' folder.
pub fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let path = exe
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("examples")
        .join(name);
    assert!(path.exists(), "{}", path.display());
    path
}

/// Runs `mpirun -n ranks hlsm-par args...`.
pub fn hlsm(ranks: usize, args: &[&str]) -> Output {
    hlsm_for(HANG_S, ranks, args)
}

/// [`hlsm`] ended after `seconds` ([`mpirun_for`]).
pub fn hlsm_for(seconds: u64, ranks: usize, args: &[&str]) -> Output {
    mpirun_for(seconds)
        .args(["-n", &ranks.to_string()])
        .arg(env!("CARGO_BIN_EXE_hlsm-par"))
        .args(args)
        .output()
        .expect("mpirun runs")
}

/// Like [`hlsm`], panicking with the output unless the run succeeded.
pub fn hlsm_ok(ranks: usize, args: &[&str]) -> Output {
    hlsm_ok_for(HANG_S, ranks, args)
}

/// Like [`hlsm_for`], panicking with the output unless the run succeeded.
pub fn hlsm_ok_for(seconds: u64, ranks: usize, args: &[&str]) -> Output {
    let out = hlsm_for(seconds, ranks, args);
    let timed_out = out.status.code() == Some(124);
    assert!(
        out.status.success(),
        "hlsm-par {args:?} failed{}:\n{}\n{}",
        if timed_out {
            format!(" (ended after {seconds} s)")
        } else {
            String::new()
        },
        text(&out.stdout),
        text(&out.stderr)
    );
    out
}

/// Output bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A fresh, empty folder for one test, removed when the test passes (kept when it
/// panics, to look at).
pub fn scratch(name: &str) -> Scratch {
    // The tests of one binary run as threads of one process: the count keeps two tests
    // that use the same name out of each other's folder.
    static MADE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("hlsm-par-test-{name}-{pid}-{n}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

/// A test's folder (see [`scratch`]).
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

/// The path `out` in a fresh scratch folder (see [`scratch`]), not made: for a run to
/// write into, or to show it wrote nothing. The folder lives as long as the path (a
/// `scratch(name).join("out")` would remove it at once, and leave behind what the run
/// then writes there).
pub fn scratch_out(name: &str) -> ScratchFile {
    let dir = scratch(name);
    let path = dir.0.join("out");
    ScratchFile { _dir: dir, path }
}

impl Scratch {
    /// Writes `text` to the file `name` in this folder, which lives as long as the file.
    pub fn file(self, name: &str, text: &str) -> ScratchFile {
        let path = self.0.join(name);
        std::fs::write(&path, text).unwrap();
        ScratchFile { _dir: self, path }
    }
}

/// A file in a test's folder, which it keeps (see [`Scratch::file`]).
pub struct ScratchFile {
    _dir: Scratch,
    path: PathBuf,
}

impl std::ops::Deref for ScratchFile {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for ScratchFile {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A 2-column or 3-column dataset of a result file, flattened.
pub fn dataset(file: &Path, name: &str) -> Vec<f64> {
    let f = hdf5::File::open(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    f.dataset(name).unwrap().read_raw::<f64>().unwrap()
}

/// The JSON run summary, read into its type (a missing or renamed key fails here).
pub fn summary(file: &Path) -> hlsm_par::io::summary::Summary {
    let s = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
}

/// A JSON file of another command (mesh, inspect), untyped.
pub fn json(file: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    serde_json::from_str(&s).unwrap()
}

/// Largest difference relative to the largest magnitude of `a`.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}
