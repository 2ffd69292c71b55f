//! Result files: HDF5 with an XDMF companion for ParaView, and the JSON run summary.
//! Every file is written under a temporary name and renamed, so a crash never leaves a
//! half-written file under the final name.

pub mod chart;
pub mod draw;
pub mod hdf5;
pub mod summary;
pub mod xdmf;

use std::path::{Path, PathBuf};

/// The temporary name a file is written under before it is renamed to `path`
/// (`NAME.partial-PID.EXT`: the extension stays, for writers that look at it).
pub fn temporary_name(path: &Path) -> PathBuf {
    temporary_name_for(path, std::process::id())
}

/// The temporary name of `path` for the process `id` (for a file every rank writes
/// together: rank 0's id, which every rank knows).
pub fn temporary_name_for(path: &Path, id: u32) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.partial-{id}.{}", ext.to_string_lossy()),
        None => format!("{stem}.partial-{id}"),
    };
    path.with_file_name(name)
}

/// Writes `path` through `write` on a temporary name, then renames it into place.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), String> {
    let tmp = temporary_name(path);
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|e| format!("{}: cannot rename: {e}", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The message of a drawing's failure at `path`: plotters wraps the system's reason in
/// its error types' debug text (`... ImageError(IoError(Custom { kind: Other, error: "No
/// space left on device (os error 28)" }))`), which is unwrapped to that reason.
pub fn drawing_error(path: &Path, e: impl std::fmt::Display) -> String {
    let text = e.to_string();
    let reason = text
        .rsplit_once("error: \"")
        .and_then(|(_, r)| r.split_once('"'))
        .map_or(text.as_str(), |(r, _)| r);
    format!("{}: {reason}", path.display())
}

/// Writes a text file atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), String> {
    write_atomically(path, |tmp| {
        std::fs::write(tmp, text).map_err(|e| format!("{}: {e}", path.display()))
    })
}

/// Files written under temporary names and renamed into place together by
/// [`FileSet::commit`]: a failure part way (a full disk) leaves none of them, and no
/// temporary file, behind.
#[derive(Default)]
pub struct FileSet {
    staged: Vec<(PathBuf, PathBuf)>,
}

impl FileSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `path`'s content through `write` on its temporary name.
    pub fn stage(
        &mut self,
        path: &Path,
        write: impl FnOnce(&Path) -> Result<(), String>,
    ) -> Result<(), String> {
        let tmp = temporary_name(path);
        self.staged.push((tmp.clone(), path.to_path_buf()));
        write(&tmp)
    }

    /// Takes `tmp`, already written, to be renamed to `path` with the others (or
    /// removed if they fail).
    pub fn adopt(&mut self, tmp: PathBuf, path: &Path) {
        self.staged.push((tmp, path.to_path_buf()));
    }

    /// Stages a text file.
    pub fn text(&mut self, path: &Path, text: &str) -> Result<(), String> {
        self.stage(path, |tmp| {
            std::fs::write(tmp, text).map_err(|e| format!("{}: {e}", path.display()))
        })
    }

    /// Renames every staged file into place; returns their final paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, String> {
        let staged = std::mem::take(&mut self.staged);
        let mut done = Vec::new();
        for (k, (tmp, path)) in staged.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                self.staged = staged[k..].to_vec();
                done.iter().for_each(|p| drop(std::fs::remove_file(p)));
                return Err(format!("{}: cannot rename: {e}", path.display()));
            }
            done.push(path.clone());
        }
        Ok(done)
    }
}

impl Drop for FileSet {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drawing_error_is_the_system_reason() {
        let p = Path::new("out/x.png");
        let wrapped = "backend error: Drawing backend error: ImageError(IoError(Custom { kind: Other, error: \"No space left on device (os error 28)\" }))";
        assert_eq!(
            drawing_error(p, wrapped),
            "out/x.png: No space left on device (os error 28)"
        );
        assert_eq!(drawing_error(p, "plain"), "out/x.png: plain");
    }
}
