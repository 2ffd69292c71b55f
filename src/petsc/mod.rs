//! A small safe layer over PETSc: RAII objects tied to the [`Petsc`] session by a
//! lifetime, every error code turned into an [`Error`] with PETSc's message. All `unsafe`
//! of the crate lives in this module (with the one call to the C allocator that Rust
//! and PETSc share, [`return_free_heap`], and the one asking the C library for free disk
//! space, [`free_disk_bytes`]).

mod disk;
mod ffi;
mod heap;
mod is;
mod ksp;
mod mat;
mod nullspace;
mod partitioning;
mod shell;
mod vector;

pub use disk::{free_disk_bytes, make_fifo};
pub use heap::return_free_heap;
pub use is::IndexSet;
pub use ksp::{Ksp, KspSettings, SolveOutcome};
pub use mat::Matrix;
pub use nullspace::NullSpace;
pub use partitioning::{partition_graph, GraphRows};
pub use shell::BlockOperator;
pub use vector::Vector;

use mpi::raw::AsRaw;
use std::ffi::{c_char, CStr, CString};
use std::marker::PhantomData;

/// PETSc's integer type (32-bit in Debian's build, 64-bit with the feature `petsc64`).
pub type Int = ffi::PetscInt;

/// Bits of PETSc's index type in this build.
pub const INDEX_BITS: u32 = Int::BITS;

/// Whether `n` is a PETSc index in this build.
pub fn fits_index(n: usize) -> bool {
    Int::try_from(n).is_ok()
}

/// A failed PETSc call: its error code and PETSc's own description.
#[derive(Debug, Clone)]
pub struct Error {
    /// PETSc error code (non-zero).
    pub code: i32,
    /// PETSc's generic text for the code and the specific message of the call.
    pub message: String,
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PETSc error {}: {}", self.code, self.message)
    }
}

impl std::error::Error for Error {}

/// Result of a PETSc call.
pub type Result<T> = std::result::Result<T, Error>;

/// Turns a PETSc error code into a `Result`, fetching PETSc's messages on failure.
fn check(code: ffi::PetscErrorCode) -> Result<()> {
    if code == 0 {
        return Ok(());
    }
    let mut text: *const c_char = std::ptr::null();
    let mut specific: *mut c_char = std::ptr::null_mut();
    // SAFETY: PetscErrorMessage only writes the two pointers to static strings.
    unsafe { ffi::PetscErrorMessage(code, &mut text, &mut specific) };
    let read = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: PETSc returns NUL-terminated static strings.
            unsafe { CStr::from_ptr(p) }
                .to_string_lossy()
                .trim()
                .to_string()
        }
    };
    let (text, specific) = (read(text), read(specific));
    let message = match (text.is_empty(), specific.is_empty()) {
        (_, true) => text,
        (true, false) => specific,
        (false, false) => format!("{text}: {specific}"),
    };
    Err(Error { code, message })
}

fn cstring(s: &str) -> CString {
    CString::new(s).expect("PETSc strings have no NUL byte")
}

/// The `(name, value)` pairs of `PetscOptionsGetAll`'s text (`-a 1 -b -c x`), names
/// without their dash: a word that starts with a dash and a letter is a name, the words
/// after it up to the next name its value (`-1` is a value).
fn options_of(text: &str) -> Vec<(String, Option<String>)> {
    let mut out: Vec<(String, Option<String>)> = Vec::new();
    for word in text.split_whitespace() {
        let name = word
            .strip_prefix('-')
            .filter(|w| w.starts_with(|c: char| c.is_ascii_alphabetic()));
        match (name, out.last_mut()) {
            (Some(n), _) => out.push((n.to_string(), None)),
            (None, Some((_, value))) => match value {
                Some(v) => *v = format!("{v} {word}"),
                None => *value = Some(word.to_string()),
            },
            (None, None) => {}
        }
    }
    out
}

fn read_cstr(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: callers pass NUL-terminated strings owned by PETSc.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// Whether a [`Petsc`] session was made in this process (PETSc cannot be initialised twice).
static INITIALISED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// An initialised PETSc on an MPI communicator; finalises PETSc when dropped, which
/// must happen before MPI is finalised.
pub struct Petsc {
    comm: ffi::MPI_Comm,
    _not_send: PhantomData<*const ()>,
}

impl Petsc {
    /// Initialises PETSc on `comm` with `args` (program name first, then PETSc options),
    /// so options from the command line, `PETSC_OPTIONS` and `-options_file` apply.
    /// Only one session may exist in a process: a second `init` is an error.
    pub fn init<C: AsRaw<Raw = mpi::ffi::MPI_Comm>>(comm: &C, args: &[String]) -> Result<Petsc> {
        if INITIALISED.swap(true, std::sync::atomic::Ordering::SeqCst) {
            return Err(Error {
                code: -1,
                message:
                    "PETSc is already initialised in this process (one Petsc session at a time)"
                        .into(),
            });
        }
        let raw: ffi::MPI_Comm = comm.as_raw();
        // PETSc keeps argv for the whole session: leak it on purpose.
        let strings: Vec<CString> = args.iter().map(|a| cstring(a)).collect();
        let mut ptrs: Vec<*mut c_char> = strings.into_iter().map(|s| s.into_raw()).collect();
        ptrs.push(std::ptr::null_mut());
        let argv: &'static mut [*mut c_char] = Box::leak(ptrs.into_boxed_slice());
        let argc: &'static mut i32 = Box::leak(Box::new(args.len() as i32));
        let argv_ptr: &'static mut *mut *mut c_char = Box::leak(Box::new(argv.as_mut_ptr()));
        // SAFETY: MPI is initialised; argc/argv live for the rest of the process.
        unsafe {
            ffi::PETSC_COMM_WORLD = raw;
            check(ffi::PetscInitialize(
                argc,
                argv_ptr,
                std::ptr::null(),
                std::ptr::null(),
            ))?;
            check(ffi::PetscPushErrorHandler(
                Some(ffi::PetscReturnErrorHandler),
                std::ptr::null_mut(),
            ))?;
            // PETSc's signal handler takes SIGPIPE too and aborts the job when the output
            // is closed (`hlsm-par | head`); as before PETSc, a write to a closed pipe
            // fails instead, and the program's printing ignores that (`crate::say`).
            libc::signal(libc::SIGPIPE, libc::SIG_IGN);
        }
        Ok(Petsc {
            comm: raw,
            _not_send: PhantomData,
        })
    }

    pub(crate) fn comm(&self) -> ffi::MPI_Comm {
        self.comm
    }

    /// The number of ranks of PETSc's communicator.
    pub fn ranks(&self) -> usize {
        let mut n = 0;
        // SAFETY: a valid communicator; MPI writes the size.
        unsafe { mpi::ffi::MPI_Comm_size(self.comm, &mut n) };
        n as usize
    }

    /// Options set by the user that no PETSc object read, as `(name, value)`.
    pub fn unused_options(&self) -> Result<Vec<(String, Option<String>)>> {
        let mut n: Int = 0;
        let mut names: *mut *mut c_char = std::ptr::null_mut();
        let mut values: *mut *mut c_char = std::ptr::null_mut();
        // SAFETY: PETSc allocates the arrays; we copy them and hand them back.
        unsafe {
            check(ffi::PetscOptionsLeftGet(
                std::ptr::null_mut(),
                &mut n,
                &mut names,
                &mut values,
            ))?;
            let mut out = Vec::with_capacity(n as usize);
            for i in 0..n as usize {
                let name = read_cstr(*names.add(i));
                let value = *values.add(i);
                let value = (!value.is_null()).then(|| read_cstr(value));
                out.push((name, value));
            }
            check(ffi::PetscOptionsLeftRestore(
                std::ptr::null_mut(),
                &mut n,
                &mut names,
                &mut values,
            ))?;
            Ok(out)
        }
    }

    /// Every option of the database, `(name, value)` with the name without its dash, in
    /// the database's order.
    pub fn options(&self) -> Result<Vec<(String, Option<String>)>> {
        let mut all: *mut c_char = std::ptr::null_mut();
        // SAFETY: PETSc allocates the string; we copy it and free it with PETSc.
        let text = unsafe {
            check(ffi::PetscOptionsGetAll(std::ptr::null_mut(), &mut all))?;
            let text = read_cstr(all);
            ffi::PetscFreeA(
                1,
                line!() as i32,
                c"options".as_ptr(),
                c"petsc/mod.rs".as_ptr(),
                &mut all as *mut *mut c_char as *mut std::ffi::c_void,
            );
            text
        };
        Ok(options_of(&text))
    }

    /// The options of the database that PETSc has read so far, each as `-name` or
    /// `-name value`, in the database's order.
    pub fn read_options(&self) -> Result<Vec<String>> {
        let mut out = Vec::new();
        for (name, value) in self.options()? {
            let n = cstring(&name);
            let mut used: ffi::PetscBool = 0;
            // SAFETY: valid NUL-terminated name, output flag.
            check(unsafe { ffi::PetscOptionsUsed(std::ptr::null_mut(), n.as_ptr(), &mut used) })?;
            if used != 0 {
                out.push(match value {
                    Some(v) => format!("-{name} {v}"),
                    None => format!("-{name}"),
                });
            }
        }
        Ok(out)
    }

    /// Whether the options database holds `name` (e.g. `-help`); marks it used.
    pub fn has_option(&self, name: &str) -> Result<bool> {
        let name = cstring(name);
        let mut set: ffi::PetscBool = 0;
        // SAFETY: valid NUL-terminated name, output flag.
        check(unsafe {
            ffi::PetscOptionsHasName(
                std::ptr::null_mut(),
                std::ptr::null(),
                name.as_ptr(),
                &mut set,
            )
        })?;
        Ok(set != 0)
    }

    /// The value of option `name` in the options database (`Some("")` if set without a
    /// value); PETSc marks it used, as every read does.
    pub fn option(&self, name: &str) -> Result<Option<String>> {
        let n = cstring(name);
        let mut buf = vec![0 as c_char; 256];
        let mut set: ffi::PetscBool = 0;
        // SAFETY: valid NUL-terminated name; PETSc writes at most `buf.len()` bytes.
        check(unsafe {
            ffi::PetscOptionsGetString(
                std::ptr::null_mut(),
                std::ptr::null(),
                n.as_ptr(),
                buf.as_mut_ptr(),
                buf.len(),
                &mut set,
            )
        })?;
        if set == 0 {
            return Ok(None);
        }
        Ok(Some(read_cstr(buf.as_ptr())))
    }

    /// Sets `name` (with `value`, if any) in the options database, as if given on the
    /// command line.
    pub fn set_option(&self, name: &str, value: Option<&str>) -> Result<()> {
        let n = cstring(name);
        let v = value.map(cstring);
        // SAFETY: valid NUL-terminated strings; PETSc copies them.
        check(unsafe {
            ffi::PetscOptionsSetValue(
                std::ptr::null_mut(),
                n.as_ptr(),
                v.as_ref().map_or(std::ptr::null(), |v| v.as_ptr()),
            )
        })
    }

    /// Removes `name` from the options database.
    pub fn clear_option(&self, name: &str) -> Result<()> {
        let n = cstring(name);
        // SAFETY: valid NUL-terminated name.
        check(unsafe { ffi::PetscOptionsClearValue(std::ptr::null_mut(), n.as_ptr()) })
    }

    /// Sets `options` until the returned scope drops, which puts back what the database
    /// held before (a value from the command line, or nothing).
    pub fn scoped_options(&self, options: &[(&str, Option<&str>)]) -> Result<OptionsScope<'_>> {
        let mut scope = OptionsScope {
            petsc: self,
            before: Vec::new(),
        };
        for &(name, value) in options {
            scope.before.push((name.to_string(), self.option(name)?));
            self.set_option(name, value)?;
        }
        Ok(scope)
    }

    /// Removes `names` from the options database until the returned scope drops, which
    /// puts back what it held.
    pub fn hidden_options(&self, names: &[String]) -> Result<OptionsScope<'_>> {
        let mut scope = OptionsScope {
            petsc: self,
            before: Vec::new(),
        };
        for name in names {
            scope.before.push((name.clone(), self.option(name)?));
            self.clear_option(name)?;
        }
        Ok(scope)
    }

    /// Registers a named log stage, so `-log_view` reports this phase separately.
    pub fn stage(&self, name: &str) -> Result<LogStage<'_>> {
        let c = cstring(name);
        let mut id: ffi::PetscLogStage = 0;
        // SAFETY: PETSc copies the name.
        check(unsafe { ffi::PetscLogStageRegister(c.as_ptr(), &mut id) })?;
        Ok(LogStage {
            id,
            _p: PhantomData,
        })
    }
}

impl Drop for Petsc {
    fn drop(&mut self) {
        // SAFETY: every PETSc object borrows `self`, so all were destroyed before this.
        // PETSc's finalize resets SIGPIPE to its default (end the process): ignored again,
        // as Rust has it, so that a closed output stays a failed write.
        unsafe {
            // The handler pushed at start-up (else `-malloc_dump` reports it).
            ffi::PetscPopErrorHandler();
            ffi::PetscFinalize();
            libc::signal(libc::SIGPIPE, libc::SIG_IGN);
        }
    }
}

/// A registered PETSc log stage.
#[derive(Clone, Copy)]
pub struct LogStage<'p> {
    id: ffi::PetscLogStage,
    _p: PhantomData<&'p Petsc>,
}

impl<'p> LogStage<'p> {
    /// Enters this stage; [`LogStage::pop`] leaves it.
    pub fn push(&self) -> Result<()> {
        // SAFETY: a registered stage id.
        check(unsafe { ffi::PetscLogStagePush(self.id) })
    }

    /// Leaves the stage entered last.
    pub fn pop() -> Result<()> {
        // SAFETY: pops the stage pushed last (callers pair it with `push`).
        check(unsafe { ffi::PetscLogStagePop() })
    }
}

/// Options set for a while (see [`Petsc::scoped_options`]); dropping it restores the
/// database.
pub struct OptionsScope<'p> {
    petsc: &'p Petsc,
    before: Vec<(String, Option<String>)>,
}

impl Drop for OptionsScope<'_> {
    fn drop(&mut self) {
        for (name, value) in self.before.iter().rev() {
            // Setting or removing a value PETSc holds fails only on a corrupt database.
            let _ = match value {
                Some(v) => self
                    .petsc
                    .set_option(name, (!v.is_empty()).then_some(v.as_str())),
                None => self.petsc.clear_option(name),
            };
        }
    }
}

/// The viewer formats PETSc's options parser takes (`ascii_info`, ..., compared ignoring
/// case), as in `-ksp_view ::ascii_info`. Read from PETSc's own table, which needs no
/// initialised PETSc: options read inside `PetscInitialize` are checked with it first.
pub fn viewer_formats() -> Vec<String> {
    // SAFETY: PETSc's exported, NULL-terminated table of format names.
    enum_names(unsafe { ffi::PetscViewerFormats.as_ptr() })
}

/// The viewer file modes PETSc's options parser takes (`append`, ..., ignoring case), as
/// in `-ksp_view :out.txt::append`; like [`viewer_formats`], without PETSc initialised.
pub fn file_modes() -> Vec<String> {
    // SAFETY: PETSc's exported, NULL-terminated table of file mode names.
    enum_names(unsafe { ffi::PetscFileModes.as_ptr() })
}

/// The value names of PETSc's enum name table `names`: a static C array of the values'
/// names followed by the enum's name, its prefix and NULL.
fn enum_names(names: *const *const std::os::raw::c_char) -> Vec<String> {
    let mut all = Vec::new();
    // SAFETY: `names` is one of PETSc's exported tables, read up to its NULL; its
    // strings are static.
    unsafe {
        while !(*names.add(all.len())).is_null() {
            all.push(read_cstr(*names.add(all.len())));
        }
    }
    all.truncate(all.len().saturating_sub(2));
    all
}

#[cfg(test)]
mod tests {
    use super::options_of;

    #[test]
    fn the_options_text_splits_into_names_and_values() {
        let pairs = |t: &str| options_of(t);
        assert_eq!(
            pairs(" -pc_type bjacobi -sub_pc_factor_levels -1 -ksp_view -a b c"),
            vec![
                ("pc_type".to_string(), Some("bjacobi".to_string())),
                ("sub_pc_factor_levels".to_string(), Some("-1".to_string())),
                ("ksp_view".to_string(), None),
                ("a".to_string(), Some("b c".to_string())),
            ]
        );
        assert!(pairs("").is_empty());
    }
}
