//! PETSc's start-up options: those PETSc reads inside `PetscInitialize`, or in
//! `PetscFinalize` after the results are written, as a logical value, a number, a choice
//! or a viewer. PETSc refused a bad value there with its own error trace and exit 1
//! (`-malloc_debug bad`, `-log_view ::bad_format`), or at the very end with exit 0 and
//! the results written (`-options_left bad`). Their values are therefore checked before
//! PETSc starts, wherever PETSc would read them: `PETSC_OPTIONS`, the command line, the
//! scene's `[defaults] petsc` and the options files these name.

use super::viewer_defect;
use std::path::Path;

/// What a start-up option's value must be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Takes {
    /// A logical value as PETSc reads one: none, or `true`, `yes`, `on`, `1`, `false`,
    /// `no`, `off`, `0` in any case.
    Logical,
    /// A finite number >= 0.
    Amount,
    /// One of these words, in any case.
    Choice(&'static [&'static str]),
    /// A viewer, `type:file:format:mode` ([`viewer_defect`]).
    Viewer,
    /// A file PETSc writes, or nothing ([`crate::files::unwritable`]): `-history
    /// /proc/x` crashed PETSc (SIGSEGV).
    File,
    /// A file name to which each rank adds `.RANK` (`.0` stands for them), or nothing:
    /// `-log_trace /proc/x` printed an error trace on every rank.
    FilePerRank,
}

/// The start-up options PETSc 3.18 refused a bad value of (each measured with `bad` as
/// its value on the default beam), and what each takes.
pub const START_UP: &[(&str, Takes)] = &[
    ("-error_output_none", Takes::Logical),
    ("-error_output_stdout", Takes::Logical),
    ("-fp_trap", Takes::Logical),
    ("-get_total_flops", Takes::Logical),
    ("-history", Takes::File),
    ("-log_all", Takes::Logical),
    ("-log_sync", Takes::Logical),
    ("-log_trace", Takes::FilePerRank),
    ("-log_view", Takes::Viewer),
    ("-log_view_memory", Takes::Logical),
    ("-malloc", Takes::Logical),
    ("-malloc_coalesce", Takes::Logical),
    ("-malloc_debug", Takes::Logical),
    ("-malloc_dump", Takes::Logical),
    ("-malloc_hbw", Takes::Logical),
    ("-malloc_info", Takes::Logical),
    ("-malloc_requested_size", Takes::Logical),
    ("-malloc_view_threshold", Takes::Amount),
    ("-memory_view", Takes::Logical),
    ("-mpi_return_on_error", Takes::Logical),
    ("-no_signal_handler", Takes::Logical),
    ("-on_error_abort", Takes::Logical),
    ("-on_error_mpiabort", Takes::Logical),
    ("-options_left", Takes::Logical),
    ("-options_monitor", Takes::Logical),
    ("-options_monitor_cancel", Takes::Logical),
    ("-options_view", Takes::Logical),
    ("-petsc_ci", Takes::Logical),
    ("-petsc_ci_portable_error_output", Takes::Logical),
    ("-petsc_sleep", Takes::Amount),
    ("-saws_options", Takes::Logical),
    ("-skip_petscrc", Takes::Logical),
    ("-use_gpu_aware_mpi", Takes::Logical),
    ("-viewfromoptions", Takes::Logical),
    ("-x_virtual", Takes::Logical),
    ("-device_enable", Takes::Choice(&["none", "lazy", "eager"])),
];

/// Whether option `name` (with or without its dash, in any case) is a start-up option
/// whose value is no viewer, though its name says `view` or `monitor` (`-options_view`,
/// `-memory_view`, `-malloc_view_threshold`).
pub fn takes_no_viewer(name: &str) -> bool {
    let name = name.trim_start_matches('-');
    START_UP
        .iter()
        .any(|(n, t)| *t != Takes::Viewer && n[1..].eq_ignore_ascii_case(name))
}

/// Whether PETSc reads `value` as a logical value (`PetscOptionsStringToBool`, but for
/// the empty value, which it reads as true).
pub fn is_logical(value: &str) -> bool {
    ["true", "yes", "on", "1", "false", "no", "off", "0"]
        .iter()
        .any(|w| w.eq_ignore_ascii_case(value))
}

/// Whether PETSc reads `value` as the logical value false.
pub fn is_false(value: &str) -> bool {
    ["false", "no", "off", "0"]
        .iter()
        .any(|w| w.eq_ignore_ascii_case(value))
}

/// Whether the PETSc arguments `words` turn PETSc's start-up files (`.petscrc`) off:
/// `-skip_petscrc` with no value or a true one (PETSc reads it from its arguments alone).
pub fn skips_petscrc(words: &[String]) -> bool {
    pairs(words).into_iter().any(|(name, value)| {
        name.eq_ignore_ascii_case("-skip_petscrc") && value.is_none_or(|v| !is_false(v))
    })
}

/// Whether PETSc reads `token` as an option name (`PetscOptionsValidKey`): a dash (or
/// two) and a letter, so that `-1e-3` is a value.
fn is_key(token: &str) -> bool {
    let rest = token
        .strip_prefix('-')
        .map(|r| r.strip_prefix('-').unwrap_or(r));
    rest.and_then(|r| r.chars().next())
        .is_some_and(|c| c.is_ascii_alphabetic())
}

/// A word of PETSc arguments as PETSc walks them.
enum Walked<'a> {
    /// An option and its value (the next word unless that is an option).
    Option(&'a str, Option<&'a str>),
    /// A word that is no option and follows no option: PETSc skips it.
    Stray(&'a str),
}

/// PETSc arguments `tokens` as PETSc walks them.
fn walk(tokens: &[String]) -> Vec<Walked<'_>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        if !is_key(&tokens[i]) {
            out.push(Walked::Stray(&tokens[i]));
            i += 1;
            continue;
        }
        let value = tokens.get(i + 1).filter(|t| !is_key(t));
        out.push(Walked::Option(&tokens[i], value.map(String::as_str)));
        i += 1 + usize::from(value.is_some());
    }
    out
}

/// The options of PETSc arguments `tokens` with their values, paired as PETSc pairs them
/// (an option's value is the next token unless that is an option).
pub fn pairs(tokens: &[String]) -> Vec<(&str, Option<&str>)> {
    walk(tokens)
        .into_iter()
        .filter_map(|w| match w {
            Walked::Option(name, value) => Some((name, value)),
            Walked::Stray(_) => None,
        })
        .collect()
}

/// What PETSc would silently make nothing of in the PETSc arguments `tokens`, if
/// anything: a word that is no option and follows one's value (PETSc skips it), or an
/// option and its value in one word (`"-ksp_max_it 3"`: PETSc takes the whole as a
/// name, which nothing reads).
pub fn stray(tokens: &[String]) -> Option<String> {
    walk(tokens).into_iter().find_map(|w| match w {
        Walked::Stray(word) => Some(format!("'{word}' is no option and follows no option")),
        Walked::Option(name, _) if name.contains(char::is_whitespace) => Some(format!(
            "'{name}': an option and its value in one word (give them as two)"
        )),
        Walked::Option(..) => None,
    })
}

/// What is wrong with `value` for an option that takes `takes`, if anything.
fn defect(name: &str, takes: Takes, value: Option<&str>, out: Option<&Path>) -> Option<String> {
    let v = value.unwrap_or_default();
    match takes {
        Takes::Logical => (!v.is_empty() && !is_logical(v))
            .then(|| "expected a logical value (true, false, yes, no, on, off, 1, 0)".into()),
        Takes::Amount => (!v.parse::<f64>().is_ok_and(|x| x.is_finite() && x >= 0.0))
            .then(|| "expected a finite number >= 0".into()),
        Takes::Choice(words) => (!words.iter().any(|w| w.eq_ignore_ascii_case(v)))
            .then(|| format!("expected one of {}", words.join(", "))),
        Takes::Viewer => viewer_defect(name, v, out),
        Takes::File => (!v.is_empty())
            .then(|| crate::files::unwritable(v, out))
            .flatten(),
        Takes::FilePerRank => (!v.is_empty())
            .then(|| crate::files::unwritable(&format!("{v}.0"), out))
            .flatten(),
    }
}

/// Bad input (a one-line message naming the option) if PETSc arguments `tokens` give a
/// start-up option a value PETSc would refuse, for a run whose result folder is `out`
/// ([`crate::files::unwritable`]).
pub fn check(tokens: &[String], out: Option<&Path>) -> Result<(), String> {
    for (name, value) in pairs(tokens) {
        let Some(&(_, takes)) = START_UP.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)) else {
            continue;
        };
        if let Some(what) = defect(name, takes, value, out) {
            return Err(format!(
                "PETSc option {name} {}: {what}",
                value.unwrap_or_default()
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_string).collect()
    }

    #[test]
    fn options_pair_with_their_values_as_petsc_pairs_them() {
        let t = words("-a 1 -b -c -1e-3 -d --e x stray -f");
        assert_eq!(
            pairs(&t),
            vec![
                ("-a", Some("1")),
                ("-b", None),
                ("-c", Some("-1e-3")),
                ("-d", None),
                ("--e", Some("x")),
                ("-f", None),
            ]
        );
    }

    #[test]
    fn words_petsc_would_skip_are_found() {
        assert_eq!(stray(&words("-a 1 -b -c -1e-3")), None);
        assert_eq!(stray(&[]), None);
        assert!(stray(&words("garbage"))
            .unwrap()
            .contains("'garbage' is no option"));
        assert!(stray(&words("-a 1 x")).unwrap().contains("'x'"));
        let joined = vec!["-ksp_max_it 3".to_string()];
        assert!(stray(&joined).unwrap().contains("one word"));
        // A value may hold spaces.
        let spaced = vec!["-ksp_view".to_string(), "ascii:a b.txt".to_string()];
        assert_eq!(stray(&spaced), None);
    }

    #[test]
    fn start_up_values_petsc_refuses_are_found() {
        for good in [
            "-options_left",
            "-options_left no -malloc_debug TRUE",
            "-petsc_sleep 0.5 -device_enable LAZY",
            "-log_view",
            "-log_view :log.txt:ascii_info_detail",
            "-ksp_view bad",
            "-log_trace",
            "-log_trace /tmp/trace -history /tmp/history.txt",
            "-log_view :/dev/stdout",
        ] {
            assert_eq!(
                check(&words(good), Some(Path::new("results"))),
                Ok(()),
                "{good}"
            );
        }
        for (bad, what) in [
            ("-options_left bad", "-options_left bad: expected a logical"),
            (
                "-MALLOC_DEBUG maybe",
                "-MALLOC_DEBUG maybe: expected a logical",
            ),
            (
                "-petsc_sleep -1",
                "-petsc_sleep -1: expected a finite number",
            ),
            ("-petsc_sleep inf", "expected a finite number"),
            ("-device_enable always", "expected one of none, lazy, eager"),
            ("-log_view ::bad_format", "unknown viewer format bad_format"),
            (
                "-log_view :x.txt:ascii_info:bad_mode",
                "unknown file mode bad_mode",
            ),
            ("-log_view bogus", "unknown viewer type bogus"),
            // PETSc's error there hung the job at its end.
            ("-log_view :/proc/x", "folder /proc takes no new file"),
            // It crashed PETSc (SIGSEGV) as it started.
            (
                "-history /proc/x",
                "-history /proc/x: folder /proc takes no new file",
            ),
            ("-log_trace /proc/x", "folder /proc takes no new file"),
            (
                "-log_trace /nonexistent-dir/x",
                "folder /nonexistent-dir does not exist",
            ),
            ("-history /tmp", "/tmp is a folder, not a file"),
        ] {
            let e = check(&words(bad), Some(Path::new("results"))).unwrap_err();
            assert!(e.contains(what), "{bad}: {e}");
        }
        // -log_trace FILE writes FILE.0, FILE.1, ...: a folder named FILE is no matter.
        let folder = std::env::temp_dir().join(format!("hlsm-par-trace-{}", std::process::id()));
        std::fs::create_dir_all(&folder).unwrap();
        let trace = vec!["-log_trace".to_string(), folder.display().to_string()];
        assert_eq!(check(&trace, Some(Path::new("results"))), Ok(()));
        let _ = std::fs::remove_dir(&folder);
    }

    #[test]
    fn start_up_options_named_like_viewers_take_no_viewer() {
        assert!(takes_no_viewer("-options_view"));
        assert!(takes_no_viewer("malloc_view_threshold"));
        assert!(!takes_no_viewer("-log_view"));
        assert!(!takes_no_viewer("-ksp_view"));
    }
}
