//! Reading input files within limits: a regular file (not a device or a pipe) of at most
//! a given size, so a hostile path cannot make a run read without end. And the paths
//! results go to, checked before a run writes (and the folders it made removed if it
//! fails).

use crate::error::Error;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Reads a regular file of at most `limit` bytes as text.
pub fn read_limited(path: &Path, limit: u64) -> Result<String, String> {
    let bytes = read_bytes_limited(path, limit)?;
    String::from_utf8(bytes).map_err(|_| format!("{}: not a UTF-8 text file", path.display()))
}

/// Opens the regular file `path` for reading, and its size: opened without waiting (a
/// pipe put in its place would hold the open until something writes to it), nor taking a
/// terminal, and checked on the open file, not the name; anything else is the error "not
/// a regular file".
pub fn open_regular(path: &Path) -> std::io::Result<(std::fs::File, u64)> {
    use std::os::unix::fs::OpenOptionsExt;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    Ok((file, meta.len()))
}

/// Reads a regular file of at most `limit` bytes ([`open_regular`]).
pub fn read_bytes_limited(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let name = path.display();
    let (file, len) = open_regular(path).map_err(|e| format!("{name}: {e}"))?;
    if len > limit {
        return Err(format!(
            "{name}: {len} bytes, more than the limit of {limit}"
        ));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("{name}: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!("{name}: more than the limit of {limit} bytes"));
    }
    Ok(bytes)
}

/// Makes `dir` a folder this process can write in (creating it if need be), or says why
/// not, naming the option `flag` that gave it.
pub fn writable_folder(flag: &str, dir: &Path) -> Result<(), Error> {
    let name = dir.display();
    // An empty name wrote into the working folder without a word.
    if dir.as_os_str().is_empty() {
        return Err(Error::Input(format!(
            "{flag} '': no folder named (give one; '.' is the working folder)"
        )));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Input(format!("{flag} {name}: not a folder")));
    }
    if !dir.exists() && std::fs::symlink_metadata(dir).is_ok() {
        return Err(Error::Input(format!(
            "{flag} {name}: a link that leads nowhere (dangling, or a loop)"
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::of_io(format!("{flag} {name}: cannot create: {e}"), &e))?;
    takes_files(dir)
        .map_err(|e| Error::of_io(format!("{flag} {name}: cannot write there: {e}"), &e))
}

/// What keeps PETSc from writing the file `name` that a viewer, a log or a history option
/// names, if anything: a folder as the file, a folder that does not exist or takes no new
/// file (`/proc`), or a file there that cannot be written. The run's result folder `out`,
/// if given, need not exist yet: the run makes it (and refuses to start if it cannot)
/// before PETSc writes a file there, and keeps it. PETSc's names `stdout` and `stderr`, and devices, pipes and links
/// (`/dev/stdout`), are left to PETSc.
pub fn unwritable(name: &str, out: Option<&Path>) -> Option<String> {
    if name == "stdout" || name == "stderr" {
        return None;
    }
    let path = Path::new(name);
    if path.is_dir() {
        return Some(format!("{name} is a folder, not a file"));
    }
    match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.is_file() => std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .err()
            .map(|e| format!("{name} cannot be written: {e}")),
        Ok(_) => None,
        Err(_) => {
            let dir = folder_of(path);
            if !dir.exists() && out.is_some_and(|o| same_folder(dir, o)) {
                INTO_OUT.store(true, std::sync::atomic::Ordering::Relaxed);
                return None;
            }
            if !dir.is_dir() {
                return Some(format!("folder {} does not exist", dir.display()));
            }
            takes_files(dir)
                .err()
                .map(|e| format!("folder {} takes no new file: {e}", dir.display()))
        }
    }
}

/// Set once [`unwritable`] has let a PETSc file into a result folder not made yet.
static INTO_OUT: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether PETSc writes a file into the run's result folder (at its end, for a log): a
/// run that fails must then keep the folder it made, even empty (PETSc could not open
/// the log in a folder removed, and the job was aborted).
pub fn petsc_writes_into_out() -> bool {
    INTO_OUT.load(std::sync::atomic::Ordering::Relaxed)
}

/// The outermost of `out` and the folders above it that are not there yet: what making
/// `out` makes (none if `out` is there).
pub fn to_be_made(out: &Path) -> Option<PathBuf> {
    out.ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
        .last()
        .map(Path::to_path_buf)
}

/// Removes the folder `out` and the folders above it up to `made`, those a run made
/// ([`to_be_made`]), while they are empty and PETSc is not to write a file there
/// ([`petsc_writes_into_out`]). Those not made after all (a disk with room for the
/// first only) are passed over.
pub fn remove_if_made(out: &Path, made: Option<&Path>) {
    let Some(top) = made else { return };
    if petsc_writes_into_out() {
        return;
    }
    for folder in out.ancestors() {
        let gone = !folder.exists() || std::fs::remove_dir(folder).is_ok();
        if !gone || folder == top {
            return;
        }
    }
}

/// Whether the paths `a` and `b` name the same folder as written (`./x/` and `x` do).
fn same_folder(a: &Path, b: &Path) -> bool {
    let parts = |p| Path::components(p).filter(|c| *c != std::path::Component::CurDir);
    parts(a).eq(parts(b))
}

/// The folder a file `path` lies in (`.` for a bare name).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Whether this process can make a file in the folder `dir` (by making and removing one).
pub fn takes_files(dir: &Path) -> std::io::Result<()> {
    let probe = dir.join(format!(".hlsm-par-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"")?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// The file extensions of what hlsm-par reads or writes besides JSON: a JSON summary
/// given one of these names would stand in for (or overwrite) such a file.
const NOT_JSON: &[&str] = &["h5", "xmf", "csv", "toml", "msh", "png", "svg", "md"];

/// Checks that `path` may take a JSON summary (option `flag`): [`json_name`] and
/// [`file_target`].
pub fn json_target(flag: &str, path: &Path) -> Result<(), Error> {
    json_name(flag, path).map_err(Error::Input)?;
    file_target(flag, path)
}

/// Checks that `path` is not named like an input or a result (option `flag`), nor lies
/// in a fracture run's checkpoint folder (`*_checkpoint`: a summary there could
/// overwrite its `MANIFEST.json` or a state).
pub fn json_name(flag: &str, path: &Path) -> Result<(), String> {
    if path.parent().is_some_and(is_checkpoint_folder) || inside_checkpoint(path).is_some() {
        return Err(format!(
            "{flag} {}: in a fracture checkpoint's folder: give the summary a place of its own",
            path.display()
        ));
    }
    if let Some(ext) = path.extension().and_then(|e| e.to_str()) {
        if NOT_JSON.iter().any(|x| x.eq_ignore_ascii_case(ext)) {
            return Err(format!(
                "{flag} {}: a .{ext} name is for another kind of file: give the summary a name ending in .json",
                path.display()
            ));
        }
    }
    Ok(())
}

/// Whether `dir` is named as a fracture run's checkpoint folder (`*_checkpoint`), or
/// holds a checkpoint's manifest (a checkpoint folder renamed, or reached by a link).
pub fn is_checkpoint_folder(dir: &Path) -> bool {
    dir.file_name()
        .is_some_and(|d| d.to_string_lossy().ends_with("_checkpoint"))
        || holds_checkpoint_manifest(dir)
}

/// The name of a fracture checkpoint's manifest.
pub const CHECKPOINT_MANIFEST: &str = "MANIFEST.json";
/// How a checkpoint's manifest begins its format's name (`"format": "... 2"`).
pub const CHECKPOINT_FORMAT: &str = "hlsm-par fracture checkpoint";

/// Whether `dir` holds a fracture checkpoint's manifest: a regular `MANIFEST.json` whose
/// first bytes name the checkpoint format (another tool's manifest is no checkpoint).
fn holds_checkpoint_manifest(dir: &Path) -> bool {
    let Ok((file, _)) = open_regular(&dir.join(CHECKPOINT_MANIFEST)) else {
        return false;
    };
    let mut head = Vec::new();
    let _ = file.take(4096).read_to_end(&mut head);
    names_checkpoint_format(&String::from_utf8_lossy(&head))
}

/// Whether JSON text `head` has a key `"format"` whose value begins with the checkpoint
/// format's name, however the JSON is spaced.
fn names_checkpoint_format(head: &str) -> bool {
    head.match_indices("\"format\"").any(|(at, key)| {
        let rest = head[at + key.len()..].trim_start();
        rest.strip_prefix(':').is_some_and(|value| {
            value
                .trim_start()
                .starts_with(&format!("\"{CHECKPOINT_FORMAT}"))
        })
    })
}

/// Where `path` leads: made absolute, each part that exists followed through its links,
/// and `..` taken after them as the system takes it (`gone/../a` is `a`: `gone` is made
/// and left again; `link/..` is the parent of where `link` leads).
fn resolved(path: &Path) -> Option<PathBuf> {
    use std::path::Component;
    let mut at = PathBuf::new();
    for part in std::path::absolute(path).ok()?.components() {
        match part {
            Component::ParentDir => {
                at.pop();
            }
            Component::CurDir => {}
            other => {
                at.push(other);
                if let Ok(real) = std::fs::canonicalize(&at) {
                    at = real;
                }
            }
        }
    }
    Some(at)
}

/// The fracture checkpoint folder that `path` lies in, if any: a folder above it (as
/// written, or where its links lead) that holds a checkpoint's manifest. Results or a
/// summary there would be taken for the checkpoint's files.
pub fn inside_checkpoint(path: &Path) -> Option<PathBuf> {
    // A relative path starts in the working folder; `a/kept/../r` is `a/r`.
    resolved(path)?
        .ancestors()
        .find(|a| holds_checkpoint_manifest(a))
        .map(Path::to_path_buf)
}

/// Checks that nothing but a file (or a link, which the rename of a finished file
/// replaces) stands where a result file goes, before the run that writes it: a folder
/// there failed the run at its end, after solving.
pub fn result_targets(paths: &[PathBuf]) -> Result<(), String> {
    for path in paths {
        let Ok(meta) = std::fs::symlink_metadata(path) else {
            continue;
        };
        let what = if meta.is_dir() {
            "a folder"
        } else if meta.is_file() || meta.file_type().is_symlink() {
            continue;
        } else {
            "a device, pipe or socket"
        };
        return Err(format!(
            "--out: {} is {what} where a result file goes: remove it or give another --out",
            path.display()
        ));
    }
    Ok(())
}

/// Checks that a file may be written at `path` (option `flag`): it names a file, not a
/// folder, a device, a pipe or a link, in a folder that exists and takes new files.
pub fn file_target(flag: &str, path: &Path) -> Result<(), Error> {
    let name = path.display();
    if path.file_name().is_none() || path.to_string_lossy().ends_with('/') {
        return Err(Error::Input(format!("{flag} {name}: not a file name")));
    }
    let long = path.file_name().map_or(0, |n| n.len());
    if long > MAX_FILE_NAME_BYTES {
        return Err(Error::Input(format!(
            "{flag} {name}: a file name of {long} bytes, longer than the {MAX_FILE_NAME_BYTES} a file is written under (its temporary name adds to it, and the system takes 255)"
        )));
    }
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        if meta.is_dir() {
            return Err(Error::Input(format!("{flag} {name}: is a folder")));
        }
        if !meta.is_file() {
            return Err(Error::Input(format!(
                "{flag} {name}: exists and is not a regular file (a link, device or pipe)"
            )));
        }
    }
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(Error::Input(format!(
            "{flag} {name}: the folder {} does not exist",
            dir.display()
        )));
    }
    takes_files(dir)
        .map_err(|e| Error::of_io(format!("{flag} {name}: cannot write there: {e}"), &e))
}

/// The longest file name a result is written under: the system's 255 bytes less what
/// the temporary name adds (`.partial-PID`, `crate::io`).
pub const MAX_FILE_NAME_BYTES: usize = 255 - 24;

/// PETSc's options that name a file it reads at start-up (on one rank, which would fail
/// alone).
const OPTIONS_FILES: &[&str] = &["-options_file", "-options_file_yaml"];

/// Options files may name options files this deep.
const MAX_OPTIONS_NESTING: usize = 8;
/// The largest options file read for the options files it names.
const MAX_OPTIONS_FILE_BYTES: u64 = 1 << 20;

/// Checks that every file named by `-options_file` (or `-options_file_yaml`) in the PETSc
/// arguments `args` is a regular file this process can read, and so on for the options
/// files that a (plain) options file names.
pub fn options_files(args: &[String]) -> Result<(), String> {
    let source = OptionsSource {
        name: String::new(),
        words: args.to_vec(),
    };
    nested_options_files(source, 0, &mut Vec::new())
}

/// [`options_files`] of `source`, pushing onto `sources` each plain options file it names
/// (after the files that file names), then `source` without them.
fn nested_options_files(
    source: OptionsSource,
    depth: usize,
    sources: &mut Vec<OptionsSource>,
) -> Result<(), String> {
    let mut rest = source.words.iter();
    let mut plain = Vec::new();
    while let Some(a) = rest.next() {
        if !OPTIONS_FILES.contains(&a.as_str()) {
            plain.push(a.clone());
            continue;
        }
        let Some(path) = rest.next() else {
            return Err(format!("{a}: expected a file name after it"));
        };
        let meta = std::fs::metadata(path).map_err(|e| format!("{a} {path}: {e}"))?;
        if !meta.is_file() {
            return Err(format!("{a} {path}: not a regular file"));
        }
        std::fs::File::open(path).map_err(|e| format!("{a} {path}: cannot read: {e}"))?;
        if a == "-options_file" {
            if depth == MAX_OPTIONS_NESTING {
                return Err(format!(
                    "{a} {path}: options files nested more than {MAX_OPTIONS_NESTING} deep"
                ));
            }
            let text = read_limited(Path::new(path), MAX_OPTIONS_FILE_BYTES)?;
            let words = options_file_words(&text).map_err(|e| format!("{a} {path}: {e}"))?;
            let file = OptionsSource {
                name: format!("{a} {path}"),
                words,
            };
            nested_options_files(file, depth + 1, sources)
                .map_err(|e| format!("{a} {path}: {e}"))?;
        }
    }
    sources.push(OptionsSource {
        name: source.name,
        words: plain,
    });
    Ok(())
}

/// The words of a plain PETSc options file `text`, refused where PETSc 3.18 refuses its
/// lines (inside `PetscInitialize`, on rank 0 alone, which left the other ranks waiting):
/// each line, up to a `#`, is empty, an option with at most one value (a value in double
/// quotes may hold spaces), or `alias NAME VALUE`.
fn options_file_words(text: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or_default();
        let mut tokens: Vec<String> = Vec::new();
        for w in line.split_whitespace() {
            match tokens.last_mut() {
                Some(open)
                    if open.starts_with('"') && (open.len() == 1 || !open.ends_with('"')) =>
                {
                    open.push(' ');
                    open.push_str(w);
                }
                _ => tokens.push(w.to_string()),
            }
        }
        let at = |what: String| format!("line {}: {what}", n + 1);
        match tokens.first().map(String::as_str) {
            None => continue,
            Some("alias") if tokens.len() != 3 => {
                return Err(at("an alias takes a name and a value".into()))
            }
            Some("alias") => {}
            Some(first) if !first.starts_with('-') => {
                return Err(at(format!(
                    "'{first}' is no option (an option starts with -)"
                )))
            }
            Some(first) if tokens.len() > 2 => {
                return Err(at(format!(
                    "'{}' after {first}'s value: one option per line",
                    tokens[2]
                )))
            }
            Some(_) => words.extend(tokens),
        }
    }
    Ok(words)
}

/// Where PETSc reads options from, and its words: `PETSC_OPTIONS`, the command line, a
/// plain options file.
#[derive(Clone, Debug, PartialEq)]
pub struct OptionsSource {
    /// What a message calls it (`PETSC_OPTIONS`, `-options_file a.txt`).
    pub name: String,
    /// Its words, options files named in it left out.
    pub words: Vec<String>,
}

/// [`options_files`] of PETSc's start-up files ([`petscrc_files`], when `petscrc`), of
/// the environment's `PETSC_OPTIONS` and of `given` (the command line's PETSc arguments,
/// a scene's, a preset's); what PETSc reads from them all, each plain options file's
/// words a source of their own (YAML options files are checked but not read).
pub fn petsc_options_files(
    petscrc: bool,
    given: Vec<OptionsSource>,
) -> Result<Vec<OptionsSource>, String> {
    let env = OptionsSource {
        name: "PETSC_OPTIONS".into(),
        words: std::env::var("PETSC_OPTIONS")
            .unwrap_or_default()
            .split_whitespace()
            .map(str::to_string)
            .collect(),
    };
    let mut sources = Vec::new();
    if petscrc {
        for path in petscrc_files() {
            let text = read_limited(&path, MAX_OPTIONS_FILE_BYTES)?;
            let name = path.display().to_string();
            let words = options_file_words(&text).map_err(|e| format!("{name}: {e}"))?;
            nested_options_files(
                OptionsSource {
                    name: name.clone(),
                    words,
                },
                1,
                &mut sources,
            )
            .map_err(|e| format!("{name}: {e}"))?;
        }
    }
    nested_options_files(env, 0, &mut sources).map_err(|e| format!("PETSC_OPTIONS: {e}"))?;
    for source in given {
        nested_options_files(source, 0, &mut sources)?;
    }
    Ok(sources)
}

/// The options files PETSc 3.18 reads as it starts unless told to skip them, those of
/// them that are files: `$HOME/.petscrc`, `.petscrc` and `petscrc` in the working folder.
pub fn petscrc_files() -> Vec<std::path::PathBuf> {
    let home = std::env::var_os("HOME").map(|h| Path::new(&h).join(".petscrc"));
    home.into_iter()
        .chain([".petscrc", "petscrc"].map(std::path::PathBuf::from))
        .filter(|p| p.is_file())
        .collect()
}

/// This machine's memory in bytes (`MemTotal` in `/proc/meminfo`), if it can be read.
pub fn machine_memory() -> Option<u64> {
    let text = read_limited(Path::new("/proc/meminfo"), 1 << 16).ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

#[cfg(test)]
mod tests {
    use super::{machine_memory, options_file_words, unwritable};
    use std::path::{Path, PathBuf};

    #[test]
    fn a_petsc_file_may_go_into_the_result_folder_the_run_makes() {
        let fresh = std::env::temp_dir().join(format!("hlsm-par-fresh-{}", std::process::id()));
        let log = format!("{}/log.txt", fresh.display());
        let missing = format!("folder {} does not exist", fresh.display());
        assert_eq!(unwritable(&log, None), Some(missing.clone()));
        assert_eq!(unwritable(&log, Some(&fresh)), None);
        // The same folder however written; another one is no excuse.
        assert_eq!(unwritable(&log, Some(&fresh.join("."))), None);
        assert_eq!(unwritable(&log, Some(&fresh.join("x"))), Some(missing));
        assert_eq!(
            unwritable("./fresh-out/log.txt", Some(Path::new("fresh-out/"))),
            None
        );
        // A folder that exists is checked as before.
        assert!(unwritable("/proc/x", Some(Path::new("/proc"))).is_some());
    }

    #[test]
    fn only_a_regular_file_within_the_limit_is_read() {
        let d = std::env::temp_dir().join(format!("hlsm-par-limited-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let file = d.join("f.txt");
        std::fs::write(&file, "12345").unwrap();
        assert_eq!(super::read_limited(&file, 5).unwrap(), "12345");
        let e = super::read_limited(&file, 4).unwrap_err();
        assert!(
            e.ends_with("f.txt: 5 bytes, more than the limit of 4"),
            "{e}"
        );
        assert!(super::read_limited(&d, 5)
            .unwrap_err()
            .ends_with("not a regular file"));
        // A pipe is refused, not waited on for a writer.
        let fifo = d.join("pipe");
        crate::petsc::make_fifo(&fifo).unwrap();
        let e = super::read_limited(&fifo, 5).unwrap_err();
        assert!(e.ends_with("pipe: not a regular file"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_checkpoint_manifest_is_known_however_its_json_is_spaced() {
        let yes = [
            "{\n  \"format\": \"hlsm-par fracture checkpoint 2\",",
            "{\"format\":\"hlsm-par fracture checkpoint 2\"}",
            "{\"steps_done\": 3, \"format\" :\n \"hlsm-par fracture checkpoint 9\"}",
        ];
        let no = [
            "{\"format\": \"npm\"}",
            "{\"name\": \"format\", \"x\": \"hlsm-par fracture checkpoint\"}",
            "",
        ];
        assert!(yes.iter().all(|h| super::names_checkpoint_format(h)));
        assert!(no.iter().all(|h| !super::names_checkpoint_format(h)));
    }

    #[test]
    fn a_path_is_resolved_as_the_system_goes_through_it() {
        let d = std::env::temp_dir().join(format!("hlsm-par-resolved-{}", std::process::id()));
        let kept = d.join("kept");
        std::fs::create_dir_all(&kept).unwrap();
        let link = d.join("link");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&kept, &link).unwrap();
        let real = std::fs::canonicalize(&d).unwrap();
        let r = |p: PathBuf| super::resolved(&p).unwrap();
        assert_eq!(r(d.join("gone/../kept/new")), real.join("kept/new"));
        assert_eq!(r(d.join("kept/../r")), real.join("r"));
        assert_eq!(r(link.join("sub")), real.join("kept/sub"));
        assert_eq!(r(link.join("..").join("x")), real.join("x"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn this_machine_has_memory() {
        let bytes = machine_memory().expect("/proc/meminfo has MemTotal");
        assert!(bytes > 1 << 28, "{bytes}");
    }

    #[test]
    fn options_file_lines_are_read_as_petsc_reads_them() {
        let text = "# a comment\n-ksp_type cg # the solver\n\n-ksp_monitor\n-ksp_view \"ascii:a b.txt\"\nalias -a -ksp_rtol\n";
        assert_eq!(
            options_file_words(text).unwrap(),
            [
                "-ksp_type",
                "cg",
                "-ksp_monitor",
                "-ksp_view",
                "\"ascii:a b.txt\""
            ]
        );
        for (bad, what) in [
            (
                "-ksp_type cg -pc_type jacobi\n",
                "line 1: '-pc_type' after -ksp_type's value",
            ),
            ("\nksp_type cg\n", "line 2: 'ksp_type' is no option"),
            ("alias -a\n", "line 1: an alias takes a name and a value"),
        ] {
            let e = options_file_words(bad).unwrap_err();
            assert!(e.contains(what), "{bad:?}: {e}");
        }
    }
}
