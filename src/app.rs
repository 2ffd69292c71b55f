//! The program's commands: run (build the scene, then per method partition, assemble,
//! solve and write results; rank 0 prints the table), mesh, inspect and study. Every
//! phase that ranks run on their own ends in [`agree`], so an error on any rank ends
//! every rank.

use crate::cli::{self, Command, Options};
use crate::error::{agree, Error};
use crate::files;
use crate::io::{self, summary};
use crate::methods::Method;
use crate::names::Named;
use crate::petsc::{Int, Petsc};
use crate::scenes::{self, file::SceneSource};
use crate::session::{RunOptions, Session};
use crate::show::sig;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::{Path, PathBuf};

/// Runs hlsm-par with `args` (program name first) on `world`.
pub fn run(world: &SimpleCommunicator, args: &[String]) -> Result<(), Error> {
    let root = world.rank() == 0;
    match agree(world, cli::parse(args).map_err(Error::Input))? {
        Command::Print(text) => {
            if root {
                crate::say!("{}", text.trim_end());
            }
            Ok(())
        }
        Command::Mesh { options, png } => mesh(world, &options, png.as_deref()),
        Command::Inspect { options } => inspect(world, &options),
        Command::Study {
            info,
            out,
            quick,
            petsc_args,
        } => {
            let given = vec![options_source(COMMAND_LINE, &petsc_args[1..])];
            let sources = agree(world, start_up_options(given, None))?;
            let petsc = Petsc::init(world, &petsc_args)?;
            let checked = check_petsc_options(&petsc, world.size() as usize);
            agree(world, checked.map_err(|e| sourced(e, &sources)))?;
            let probed = crate::solve::check_solver_options(&petsc, world, None);
            agree(world, probed.map_err(|e| read_sourced(e, &petsc, &sources)))?;
            let result =
                Session::new(&petsc, world).and_then(|s| crate::study::run(&s, info, &out, quick));
            report_unused(&petsc, root)?;
            result
        }
        Command::Run {
            options,
            petsc_args,
        } => {
            let source = open(world, &options.scene)?;
            let defaults = agree(world, source.defaults().map_err(Error::Input))?;
            // The scene's PETSc options come first, then the solver preset's, so the
            // command line's win.
            let solver = options.solver.or(defaults.solver);
            let preset: Vec<String> = solver
                .map_or(&[][..], |s| s.options())
                .iter()
                .map(|o| o.to_string())
                .collect();
            let given = vec![
                options_source(
                    &format!("{}: defaults.petsc", source.source()),
                    &defaults.petsc,
                ),
                options_source(
                    &match options.solver {
                        Some(_) => "--solver".to_string(),
                        None => format!("{}: defaults.solver", source.source()),
                    },
                    &preset,
                ),
                options_source(COMMAND_LINE, &petsc_args[1..]),
            ];
            let mut all = vec![petsc_args[0].clone()];
            for g in &given {
                all.extend(g.words.iter().cloned());
            }
            let sources = agree(world, start_up_options(given, Some(&options.out)))?;
            let petsc = Petsc::init(world, &all)?;
            let checked = check_petsc_options(&petsc, world.size() as usize);
            agree(world, checked.map_err(|e| sourced(e, &sources)))?;
            let probed = crate::solve::check_solver_options(&petsc, world, Some(&options.out));
            agree(world, probed.map_err(|e| read_sourced(e, &petsc, &sources)))?;
            let result = solve_all(&petsc, world, &options, &source);
            report_unused(&petsc, root)?;
            result
        }
    }
}

/// Bad input unless PETSc's start-up files (`.petscrc`), and every options file named in
/// them, in the PETSc options `given` or in `PETSC_OPTIONS`, can be read (PETSc reads
/// them on rank 0 alone at start-up) and PETSc can take the values of the options it
/// reads as it starts and ends ([`crate::solve::startup`]), from each of them, named in
/// the message, for a run whose result folder is `out` (a study's is not given: a study
/// that fails removes the folder it made, before PETSc writes its log at its end).
fn start_up_options(
    given: Vec<files::OptionsSource>,
    out: Option<&Path>,
) -> Result<Vec<files::OptionsSource>, Error> {
    let petscrc = !given
        .iter()
        .any(|g| crate::solve::startup::skips_petscrc(&g.words));
    let sources = files::petsc_options_files(petscrc, given).map_err(Error::Input)?;
    for source in &sources {
        let stray = crate::solve::startup::stray(&source.words).map_or(Ok(()), Err);
        stray
            .and_then(|()| crate::solve::startup::check(&source.words, out))
            .map_err(|e| Error::Input(format!("{}: {e}", source.name)))?;
    }
    Ok(sources)
}

/// `e` saying where its option came from when that is not the command line: an
/// [`Error::PetscOption`] from `sources`, the last that gives it (PETSc keeps the last
/// value).
fn sourced(e: Error, sources: &[files::OptionsSource]) -> Error {
    let Error::PetscOption { name, message } = e else {
        return e;
    };
    let message = match given_elsewhere(&name, sources) {
        Some(s) => format!("{message} (given in {})", s.name),
        None => message,
    };
    Error::PetscOption { name, message }
}

/// The source of the PETSc option `name` among `sources` when that is not the command
/// line: the last that gives it (PETSc keeps the last value).
fn given_elsewhere<'s>(
    name: &str,
    sources: &'s [files::OptionsSource],
) -> Option<&'s files::OptionsSource> {
    sources
        .iter()
        .rev()
        .find(|s| s.words.iter().any(|w| w.eq_ignore_ascii_case(name)))
        .filter(|s| s.name != COMMAND_LINE)
}

/// `e`, a value the solver's set-up refused (whose message lists the options PETSc had
/// read, not which of them), saying where those of them came from that the command line
/// did not give.
fn read_sourced(e: Error, petsc: &Petsc, sources: &[files::OptionsSource]) -> Error {
    let Error::Input(message) = e else {
        return e;
    };
    let elsewhere: Vec<String> = petsc
        .read_options()
        .unwrap_or_default()
        .iter()
        .filter_map(|o| {
            let name = o.split(' ').next()?;
            given_elsewhere(name, sources).map(|s| format!("{name} given in {}", s.name))
        })
        .collect();
    if elsewhere.is_empty() {
        return Error::Input(message);
    }
    Error::Input(format!("{message}; {}", elsewhere.join(", ")))
}

/// What messages call the PETSc options of the command line.
const COMMAND_LINE: &str = "the command line";

/// The PETSc options of a source named `name`.
fn options_source(name: &str, words: &[String]) -> files::OptionsSource {
    files::OptionsSource {
        name: name.into(),
        words: words.to_vec(),
    }
}

/// What a PETSc option the solver reads takes.
#[derive(Clone, Copy, PartialEq)]
enum PetscNumber {
    /// A finite number.
    Real,
    /// A finite number >= 0.
    NonNegative,
    /// An integer >= 0 (PETSc reads `1e3` as no integer).
    Count,
    /// An integer >= 1.
    Positive,
    /// An integer from the first bound to the second: a count of vectors or levels that
    /// PETSc allocates at once.
    Within(u32, u32),
    /// A finite number strictly between the bounds.
    Between(f64, f64),
    /// A finite number above the bound.
    Above(f64),
}

/// PETSc options the solver reads as numbers: checked once PETSc has them, so that a
/// bad value is bad input before anything is written.
const SOLVER_NUMBERS: &[(&str, PetscNumber)] = &[
    ("-ksp_rtol", PetscNumber::NonNegative),
    ("-ksp_atol", PetscNumber::NonNegative),
    // The residual may grow by this factor before the solve counts as diverged: at 1 or
    // below every solve diverged at its first residual.
    ("-ksp_divtol", PetscNumber::Above(1.0)),
    // 0 stopped every solve before it began.
    ("-ksp_max_it", PetscNumber::Positive),
    ("-pc_gamg_agg_nsmooths", PetscNumber::Count),
    ("-mg_levels_ksp_max_it", PetscNumber::Count),
    ("-pc_gamg_threshold", PetscNumber::Real),
    ("-pc_mg_levels", PetscNumber::Count),
    // 0 and below ended ML's job (exit 255) or crashed it, 1000 crashed it.
    ("-pc_ml_maxNlevels", PetscNumber::Within(1, 100)),
];

/// PETSc options the solver reads as numbers under any prefix (none, `-mg_levels_`,
/// `-sub_`, `-mg_coarse_sub_`, ...), by the end of their names: checked as
/// [`SOLVER_NUMBERS`] are.
const ANY_PREFIX_NUMBERS: &[(&str, PetscNumber)] = &[
    // Vectors kept per restart or truncation: 0 crashed PETSc (SIGFPE), 1e8 too (SIGSEGV,
    // allocating them).
    ("ksp_gmres_restart", PetscNumber::Within(1, 10_000)),
    ("ksp_fcg_mmax", PetscNumber::Within(1, 10_000)),
    ("ksp_pipefcg_mmax", PetscNumber::Within(1, 10_000)),
    ("ksp_pipegcr_mmax", PetscNumber::Within(1, 10_000)),
    // PETSc keeps them unchecked: outside (0, 2) SOR diverged or gave no solution (exit
    // 1), a NaN shift failed the solve.
    ("pc_sor_omega", PetscNumber::Between(0.0, 2.0)),
    ("pc_sor_diagonal_shift", PetscNumber::Real),
];

/// Whether the option `name` (without its dash) is `suffix` under some prefix.
fn ends_as(name: &str, suffix: &str) -> bool {
    let (name, suffix) = (name.to_ascii_lowercase(), suffix.to_ascii_lowercase());
    name == suffix || name.ends_with(&format!("_{suffix}"))
}

/// Bad input unless each option of [`ANY_PREFIX_NUMBERS`] is what it takes, and no
/// Eisenstat omega but 1 is given: PETSc 3.18 crashed with any other on hlsm-par's
/// matrices on one rank (a segmentation fault in `MatMultDiagonalBlock_SeqAIJ_Inode`)
/// and had no method for them on more (`MatMultDiagonalBlock` of the off-rank part).
fn any_prefix_numbers(petsc: &Petsc) -> Result<(), Error> {
    for (name, value) in petsc.options()? {
        let value = value.unwrap_or_default();
        if ends_as(&name, "pc_eisenstat_omega") && value.parse::<f64>() != Ok(1.0) {
            return Err(Error::option(format!("-{name}"), format!(" '{value}': PETSc 3.18's Eisenstat takes only omega 1 on hlsm-par's matrices (any other crashed it on one rank and failed on more)"
            )));
        }
        for &(suffix, kind) in ANY_PREFIX_NUMBERS {
            if ends_as(&name, suffix) {
                petsc_number(&format!("-{name}"), &value, kind)?;
            }
        }
    }
    Ok(())
}

/// The matrix types hlsm-par assembles into (`-mat_type`): AIJ and BAIJ in their
/// forms, and AIJPERM. Others fail, or worse: SBAIJ keeps one triangle (its
/// preallocation and constraints would differ), SELL and dense crashed PETSc, AIJSELL's
/// solve diverged, AIJCRL cannot be copied, IS and KAIJ take no blocked values.
const MAT_TYPES: &[&str] = &[
    "aij",
    "seqaij",
    "mpiaij",
    "baij",
    "seqbaij",
    "mpibaij",
    "aijperm",
    "seqaijperm",
    "mpiaijperm",
];

/// PETSc's words for a default value, which its number options also take.
const PETSC_DEFAULTS: &[&str] = &["default", "petsc_default", "decide", "petsc_decide"];

/// The PETSc options checked once PETSc has them, before anything is solved or written:
/// bad input unless each of [`SOLVER_NUMBERS`] that is given is what it takes or one of
/// PETSc's default words, hlsm-par's switches have no value, the block operator is not
/// both asked for and viewed, `-mat_type` is one of [`MAT_TYPES`], no multigrid option
/// is one that crashed PETSc, and every `-hlsm_` option is one of hlsm-par's.
fn check_petsc_options(petsc: &Petsc, ranks: usize) -> Result<(), Error> {
    for &(name, kind) in SOLVER_NUMBERS {
        if let Some(value) = petsc.option(name)? {
            petsc_number(name, &value, kind)?;
        }
    }
    any_prefix_numbers(petsc)?;
    block_counts(petsc, ranks)?;
    // hlsm-par's own switches: set or not, with no value (a value such as `false` would
    // read as set).
    for name in [
        crate::solve::scaling::NO_DOF_SCALING,
        crate::solve::nearnull::RIGID_ONLY,
    ] {
        if let Some(value) = petsc.option(name)?.filter(|v| !v.is_empty()) {
            return Err(Error::option(
                name,
                format!(" '{value}': a switch takes no value"),
            ));
        }
    }
    // PETSc views a shell as its type alone and writes nothing of it.
    let block = crate::solve::BLOCK_OPERATOR;
    let asked = crate::solve::block_operator_setting(petsc)? == Some(true);
    if let Some(viewer) = crate::solve::operator_viewer(petsc)?.filter(|_| asked) {
        return Err(Error::option(viewer, format!(" with {block}: the operator is then the block copy, which PETSc can neither show nor write; -ksp_view_pmat gives the assembled matrix"
        )));
    }
    matrix_type(petsc)?;
    multigrid(petsc)?;
    preconditioner(petsc)?;
    own_options(petsc)
}

/// Bad input unless PETSc option `name`'s `value` is what `kind` takes or one of PETSc's
/// default words.
fn petsc_number(name: &str, value: &str, kind: PetscNumber) -> Result<(), Error> {
    let word = PETSC_DEFAULTS.iter().any(|w| w.eq_ignore_ascii_case(value));
    let fits = match kind {
        // PETSc reads them as its index type (`-ksp_max_it 2147483648` wrapped, and the
        // solve stopped after one iteration).
        PetscNumber::Count => value.parse::<Int>().is_ok_and(|n| n >= 0),
        PetscNumber::Positive => value.parse::<Int>().is_ok_and(|n| n >= 1),
        PetscNumber::Within(lo, hi) => value.parse::<u32>().is_ok_and(|n| n >= lo && n <= hi),
        PetscNumber::Between(lo, hi) => value.parse::<f64>().is_ok_and(|x| x > lo && x < hi),
        PetscNumber::Above(lo) => value.parse::<f64>().is_ok_and(|x| x.is_finite() && x > lo),
        _ => value
            .parse::<f64>()
            .is_ok_and(|x| x.is_finite() && (kind == PetscNumber::Real || x >= 0.0)),
    };
    if word || fits {
        return Ok(());
    }
    let want = match kind {
        PetscNumber::Real => "a finite number".to_string(),
        PetscNumber::NonNegative => "a finite number >= 0".to_string(),
        PetscNumber::Count => format!("a whole number from 0 to {}", Int::MAX),
        PetscNumber::Positive => format!("a whole number from 1 to {}", Int::MAX),
        PetscNumber::Within(lo, hi) => format!("a whole number from {lo} to {hi}"),
        PetscNumber::Between(lo, hi) => format!("a number between {lo} and {hi}"),
        PetscNumber::Above(lo) => format!("a finite number above {lo}"),
    };
    Err(Error::option(name, format!(" '{value}': expected {want}")))
}

/// Bad input unless every block count (`-pc_bjacobi_blocks`, `-sub_pc_asm_blocks`, ...)
/// is a whole number >= 1, and `-pc_asm_blocks` gives each of the `ranks` a block
/// (with PC asm): PETSc 3.18 refused it on the ranks left without one only, while the
/// others went on. The start-up probe does not see block counts (its rows may not
/// reach them); a count past a rank's rows is checked on each rank's part
/// (`Session::check`).
fn block_counts(petsc: &Petsc, ranks: usize) -> Result<(), Error> {
    for (name, value) in petsc.unused_options()? {
        if !crate::solve::counts_blocks(&name) {
            continue;
        }
        let (name, value) = (format!("-{name}"), value.unwrap_or_default());
        // PETSc's default words fail as block counts ("Must have positive blocks").
        let Some(n) = value.parse::<Int>().ok().filter(|&n| n >= 1) else {
            return Err(Error::option(
                &name,
                format!(" '{value}': expected a whole number from 1 to {}", Int::MAX),
            ));
        };
        let n = n as usize;
        let asm = pc_type(petsc)? == "asm";
        if asm && name.eq_ignore_ascii_case("-pc_asm_blocks") && n < ranks {
            return Err(Error::option(
                &name,
                format!(" '{value}': fewer blocks than the {ranks} ranks (each rank needs one)"),
            ));
        }
    }
    Ok(())
}

/// Bad input unless `-mat_type` is one of [`MAT_TYPES`] and the preconditioner can
/// take it.
fn matrix_type(petsc: &Petsc) -> Result<(), Error> {
    let Some(kind) = petsc.option("-mat_type")? else {
        return Ok(());
    };
    let lower = kind.to_ascii_lowercase();
    if !MAT_TYPES.contains(&lower.as_str()) {
        return Err(Error::option(
            "-mat_type",
            format!(
                " '{kind}': hlsm-par assembles into {}",
                MAT_TYPES.join(", ")
            ),
        ));
    }
    let pc = pc_type(petsc)?;
    if lower.contains("baij") && (pc == "gamg" || pc == "ml") {
        return Err(Error::option("-mat_type", format!(" '{kind}' with PC {pc}: PETSc 3.18's {pc} needs an AIJ matrix; BAIJ takes jacobi, pbjacobi, bjacobi, hypre or a direct solve"
        )));
    }
    Ok(())
}

/// The PC type the options give, or the default solver's.
fn pc_type(petsc: &Petsc) -> Result<String, Error> {
    Ok(petsc
        .option("-pc_type")?
        .unwrap_or_else(|| crate::solve::DEFAULT_PC.into())
        .to_ascii_lowercase())
}

/// Bad input for preconditioners that PETSc sets up from the command line but cannot
/// apply: every solve with them failed.
fn preconditioner(petsc: &Petsc) -> Result<(), Error> {
    let pc = pc_type(petsc)?;
    let why = match pc.as_str() {
        "shell" => "a shell PC applies a routine set in code, and hlsm-par sets none",
        "composite" if petsc.option("-pc_composite_pcs")?.is_none() => {
            "PC composite needs its parts: -pc_composite_pcs (e.g. jacobi,sor)"
        }
        _ => return Ok(()),
    };
    Err(Error::option("-pc_type", format!(" {pc}: {why}")))
}

/// Bad input for multigrid options that crashed PETSc 3.18 (a segmentation fault, not an
/// error): levels for PCMG, which hlsm-par gives no hierarchy, and a `preonly`
/// smoother, which GAMG and ML crash on when they free it.
fn multigrid(petsc: &Petsc) -> Result<(), Error> {
    if pc_type(petsc)? == "mg" && petsc.option("-pc_mg_levels")?.is_some() {
        return Err(Error::option(
            "-pc_mg_levels",
            " with PC mg: hlsm-par gives PCMG no grid hierarchy (interpolation); -pc_type gamg builds one",
        ));
    }
    for name in crate::solve::level_options("type") {
        if petsc
            .option(&name)?
            .is_some_and(|v| v.eq_ignore_ascii_case("preonly"))
        {
            return Err(Error::option(&name, " preonly: PETSc 3.18 crashes freeing a preonly smoother of GAMG or ML; use a smoother KSP (chebyshev, the default, or richardson)"));
        }
    }
    Ok(())
}

/// Bad input if an option of hlsm-par's namespace (`-hlsm_`) is none of its own: PETSc
/// would only warn at the end, after a run without it.
fn own_options(petsc: &Petsc) -> Result<(), Error> {
    let own = crate::solve::OWN_OPTIONS;
    for (name, _) in petsc.unused_options()? {
        let name = format!("-{}", name.to_ascii_lowercase());
        if name.starts_with("-hlsm_") && !own.contains(&name.as_str()) {
            return Err(Error::option(&name, format!(": not an option of hlsm-par's, which are {} (a value follows its option after a space)",
                own.join(", ")
            )));
        }
    }
    Ok(())
}

/// Opens the scene on every rank; a file one rank cannot read stops all.
fn open(world: &SimpleCommunicator, scene: &str) -> Result<SceneSource, Error> {
    agree(world, scenes::open(scene).map_err(Error::Input))
}

/// Warns about PETSc options nothing used; called even after a failure, since a misspelt
/// option is a likely cause.
fn report_unused(petsc: &Petsc, root: bool) -> Result<(), Error> {
    let unused = petsc.unused_options()?;
    if root {
        // PETSc reports the unused options itself under `-options_left`, and counts
        // that option as one.
        let left = |name: &str| name.eq_ignore_ascii_case("options_left");
        for (name, value) in unused.into_iter().filter(|(n, _)| !left(n)) {
            let value = value.map(|v| format!(" {v}")).unwrap_or_default();
            crate::tell!("warning: PETSc option -{name}{value} was not used");
        }
    }
    Ok(())
}

/// Checks, before anything is solved, that the results can be written: `out` is (or can
/// be made) a writable folder, and `json` may take the summary ([`files::json_target`]).
/// Creates `out`.
fn check_outputs(out: &Path, json: &Path) -> Result<(), Error> {
    let json_dir = files::folder_of(json);
    let check = || {
        if files::is_checkpoint_folder(out) {
            return Err(Error::Input(format!(
                "--out {}: a fracture checkpoint's folder: give the results a place of their own",
                out.display()
            )));
        }
        if let Some(checkpoint) = files::inside_checkpoint(out) {
            return Err(Error::Input(format!(
                "--out {}: inside the fracture checkpoint's folder {}: give the results a place of their own",
                out.display(),
                checkpoint.display()
            )));
        }
        files::json_name("--json", json).map_err(Error::Input)?;
        if json == out {
            return Err(Error::Input(format!(
                "--json {}: the result folder (--out) has this name",
                json.display()
            )));
        }
        // A folder that takes no files is --out's fault, not the summary's: --out first
        // where it exists. Where it does not, a summary elsewhere is checked before --out
        // is made (a bad name must not leave it made), one inside it once it is.
        if json_dir == out && !out.is_dir() {
            files::writable_folder("--out", out)?;
            return files::file_target("--json", json);
        }
        if out.is_dir() {
            files::writable_folder("--out", out)?;
            files::file_target("--json", json)
        } else {
            files::file_target("--json", json)?;
            files::writable_folder("--out", out)
        }
    };
    check()
}

/// The `mesh` command: build the lattice, print its quality, optionally draw it.
fn mesh(world: &SimpleCommunicator, options: &Options, png: Option<&Path>) -> Result<(), Error> {
    let png_ok = match png {
        Some(p) if !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) => {
            Err(Error::Input(format!(
                "--png {}: the drawing is a PNG file: give a name ending in .png",
                p.display()
            )))
        }
        Some(p) => files::file_target("--png", p),
        None => Ok(()),
    }
    .and_then(|()| {
        options
            .json
            .as_deref()
            .map_or(Ok(()), |j| files::json_target("--json", j))
    });
    agree(world, png_ok)?;
    let source = open(world, &options.scene)?;
    agree(world, mesh_no_effect(&options.overrides, &source))?;
    let scene = agree(
        world,
        source.build(&options.overrides).map_err(Error::Input),
    )?;
    let written = if world.rank() == 0 {
        write_mesh(&scene, options, png)
    } else {
        Ok(())
    };
    agree(world, written)
}

fn write_mesh(scene: &scenes::Scene, options: &Options, png: Option<&Path>) -> Result<(), Error> {
    let q = scene.quality;
    let mean_bond = scene.lattice.mean_bond_length();
    crate::say!(
        "{}: {} particles, {} triangles, minimum angle {:.2} deg, worst aspect ratio {:.3}, mean bond {}",
        scene.name, q.particles, q.triangles, q.min_angle_deg, q.max_aspect_ratio, sig(mean_bond, 4)
    );
    // A polygon of thousands of named edges has as many parts: the first few, and a count.
    const SHOWN_PARTS: usize = 20;
    let mut parts: Vec<String> = scene
        .parts
        .iter()
        .take(SHOWN_PARTS)
        .map(|(k, v)| format!("{k} ({} edges)", v.len()))
        .collect();
    if scene.parts.len() > SHOWN_PARTS {
        parts.push(format!(
            "and {} more (all in --json)",
            scene.parts.len() - SHOWN_PARTS
        ));
    }
    crate::say!("boundary parts: {}", parts.join(", "));
    if let Some(png) = png {
        io::draw::mesh_png(png, scene).map_err(Error::Output)?;
        crate::say!("drawing: {}", png.display());
    }
    if let Some(json) = &options.json {
        let v = serde_json::json!({
            "scene": scene.name,
            "mesh": q,
            "mean_bond_length": mean_bond,
            "bond_pieces": scene.lattice.bond_pieces(),
            "parts": scene.parts.iter().map(|(k, v)| (k.clone(), v.len())).collect::<std::collections::BTreeMap<_, _>>(),
        });
        write_json(json, &v)?;
    }
    Ok(())
}

fn write_json(path: &Path, v: &impl serde::Serialize) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(v).map_err(|e| Error::Output(e.to_string()))?;
    io::write_text(path, &text).map_err(Error::Output)
}

/// The `inspect` command (rank 0 computes and prints).
fn inspect(world: &SimpleCommunicator, options: &Options) -> Result<(), Error> {
    let target = options
        .json
        .as_deref()
        .map_or(Ok(()), |j| files::json_target("--json", j));
    agree(world, target)?;
    let source = open(world, &options.scene)?;
    let mut overrides = options.overrides.clone();
    let auto = source.method_choice(&overrides) == crate::methods::MethodChoice::Auto;
    // A scene whose runs choose their method for a target: inspect every method.
    if auto && overrides.method.is_none() {
        overrides.method = Some(crate::methods::MethodChoice::All);
    }
    let built = source
        .methods(&overrides)
        .and_then(|m| source.build(&overrides).map(|s| (m, s)));
    let (methods, scene) = agree(world, built.map_err(Error::Input))?;
    let plain = if overrides.method == Some(crate::methods::MethodChoice::Auto) {
        Err(Error::Input(format!(
            "{}: method auto chooses a method for a target error, which inspect does not run: give a method",
            source.source()
        )))
    } else {
        no_effect(&overrides, &methods, &source, &[], false)
    };
    agree(world, plain)?;
    let written = if world.rank() == 0 {
        report_inspections(&scene, methods, options.json.as_deref())
    } else {
        Ok(())
    };
    agree(world, written)
}

/// Rank 0's part of `inspect`: the spectra of `methods` on `scene` printed and, with
/// `json`, written there.
fn report_inspections(
    scene: &crate::scenes::Scene,
    methods: Vec<Method>,
    json: Option<&Path>,
) -> Result<(), Error> {
    crate::say!(
        "{}: {} particles, {} triangles",
        scene.name,
        scene.lattice.points.len(),
        scene.lattice.triangles.len()
    );
    let all: Vec<crate::inspect::Inspection> = methods
        .into_iter()
        .map(|m| crate::inspect::inspect(scene, m))
        .collect();
    for i in &all {
        crate::say!("{}", crate::inspect::describe(i).trim_end_matches('\n'));
    }
    match json {
        // One shape for one method or several (it was the object itself for one, a
        // list without the scene for several).
        Some(json) => write_json(
            json,
            &serde_json::json!({ "scene": scene.name, "inspections": all }),
        ),
        None => Ok(()),
    }
}

/// Bad input for `mesh`: a flag that the lattice does not depend on (the method, its
/// springs, the material, the fracture steps), or one that changes nothing on this
/// lattice ([`no_effect`]).
fn mesh_no_effect(o: &scenes::file::Overrides, source: &SceneSource) -> Result<(), Error> {
    let solver_only = [
        ("--method", o.method.is_some()),
        ("--layout", o.layout.is_some()),
        ("--subsprings", o.subsprings.is_some()),
        ("--recovery", o.recovery.is_some()),
        ("--calibration", o.calibration.is_some()),
        ("--nu", o.nu.is_some()),
        ("--young", o.young.is_some()),
        ("--plane", o.plane.is_some()),
        ("--steps", o.steps.is_some()),
        ("--strategy", o.strategy.is_some()),
    ];
    if let Some((flag, _)) = solver_only.iter().find(|f| f.1) {
        return Err(Error::Input(format!(
            "{flag}: no effect on the mesh (it depends on the geometry and the lattice options alone)"
        )));
    }
    no_effect(o, &[], source, &[], false)
}

/// Flags, each with whether the command line gave it.
type Given<'a> = &'a [(&'a str, bool)];

/// Bad input: a flag that would change nothing in this run (as a PETSc option that no
/// object reads is reported), so that a user does not take a run for what it is not.
fn no_effect(
    o: &scenes::file::Overrides,
    methods: &[Method],
    source: &SceneSource,
    switches: Given<'_>,
    allow_spurious: bool,
) -> Result<(), Error> {
    let names: Vec<&str> = methods.iter().map(|m| m.kind().name()).collect();
    let run = if names.is_empty() {
        "the mesh command".to_string()
    } else {
        format!("methods {}", names.join(", "))
    };
    let hlsm = methods.iter().any(|m| m.has_strain_dofs());
    let springs = methods.iter().any(|m| m.has_springs());
    let gmsh = source.is_gmsh();
    let disturbed = source.structure(o).disturbed();
    let moves = source.moves_particles(o);
    // Per reason: the flags it concerns (and whether each was given), and whether the
    // reason holds for this run.
    let groups: [(Given<'_>, bool, &str); 8] = [
        (
            &[
                ("--layout", o.layout.is_some()),
                ("--subsprings", o.subsprings.is_some()),
                ("--recovery", o.recovery.is_some()),
            ],
            !hlsm,
            "only hlsm has sub springs and strain DOFs",
        ),
        (switches, !hlsm, "only hlsm has strain DOFs"),
        (
            &[("--recovery", o.recovery.is_some())],
            source.is_fracture() && !names.is_empty(),
            "a fracture run recovers no strains: its results are the displacements, the broken units and the curve",
        ),
        (
            &[("--allow-spurious-modes", allow_spurious)],
            !hlsm,
            "only hlsm has layouts and calibrations with spurious modes",
        ),
        (
            &[("--calibration", o.calibration.is_some())],
            !springs,
            "fem has no springs",
        ),
        (
            &[
                ("--lattice-size", o.lattice_size.is_some()),
                ("--structure", o.structure.is_some()),
                ("--lattice-angle", o.lattice_angle.is_some()),
            ],
            gmsh,
            "a Gmsh mesh is read as it is",
        ),
        (
            &[
                ("--seed", o.seed.is_some()),
                ("--disturbance", o.disturbance.is_some()),
            ],
            gmsh || !disturbed,
            "only structures b and d move particles at random",
        ),
        (
            &[("--seed", o.seed.is_some())],
            !gmsh && disturbed && !moves,
            "a disturbance of 0 moves no particle",
        ),
    ];
    let on = if gmsh { " on a Gmsh mesh" } else { "" };
    for (flags, holds, why) in groups {
        if let Some((flag, _)) = flags.iter().find(|f| f.1).filter(|_| holds) {
            return Err(Error::Input(format!(
                "{flag}: no effect on this run ({why}; this run: {run}{on})"
            )));
        }
    }
    Ok(())
}

/// Solves every method the run asks for; a method that fails is reported (its old result
/// files removed) and the others still run. The summary lists exactly what this run
/// wrote, and what failed.
fn solve_all(
    petsc: &Petsc,
    world: &SimpleCommunicator,
    options: &Options,
    source: &SceneSource,
) -> Result<(), Error> {
    let session =
        Session::new(petsc, world)?.with_partitioner(options.partitioner, options.ordering);
    let methods = agree(
        world,
        source.methods(&options.overrides).map_err(Error::Input),
    )?;
    let switches = [
        crate::solve::scaling::NO_DOF_SCALING,
        crate::solve::nearnull::RIGID_ONLY,
    ]
    .map(|name| petsc.option(name).map(|v| (name, v.is_some())));
    let switches = switches.into_iter().collect::<Result<Vec<_>, _>>()?;
    agree(
        world,
        no_effect(
            &options.overrides,
            &methods,
            source,
            &switches,
            options.allow_spurious_modes,
        ),
    )?;
    if let Some(target) = &options.target {
        return target_run(&session, source, options, methods, target);
    }
    if source.method_choice(&options.overrides) == crate::methods::MethodChoice::Auto {
        return agree(
            world,
            Err(Error::Input(format!(
                "{}: method auto chooses a method for a target error: give --target-error E, or another method",
                source.source()
            ))),
        );
    }
    let prep = session.prepare(source, &options.overrides)?;
    if let Some(spec) = &prep.scene.fracture {
        return fracture_all(&session, &prep, &methods, options, spec);
    }
    let fracture_only = [
        ("--checkpoint-every", options.checkpoint_every.is_some()),
        ("--resume", options.resume.is_some()),
        ("--reuse-growth", options.reuse_growth.is_some()),
    ];
    if let Some((flag, _)) = fracture_only.iter().find(|f| f.1) {
        return agree(
            world,
            Err(Error::Input(format!(
                "{flag}: the scene {} has no [fracture] table: it is not a fracture test",
                prep.scene.name
            ))),
        );
    }
    let opts = RunOptions {
        write: Some(&options.out),
        reassemble: options.reassemble,
        allow_spurious_modes: options.allow_spurious_modes,
        solver_guard: true,
    };
    for &m in &methods {
        agree(world, session.check(&prep, m, &opts))?;
    }
    let json = options.json.clone().unwrap_or_else(|| {
        options
            .out
            .join(format!("{}_summary.json", prep.scene.name))
    });
    let root = session.root();
    let made = files::to_be_made(&options.out);
    agree(
        world,
        if root {
            crate::session::check_result_paths(&options.out, &prep.scene, &methods)
                .and_then(|()| check_outputs(&options.out, &json))
                .inspect_err(|_| files::remove_if_made(&options.out, made.as_deref()))
        } else {
            Ok(())
        },
    )?;
    let mut runs = Vec::new();
    let mut failed = Vec::new();
    let mut first_error = None;
    let mut earlier = None;
    for (done, &method) in methods.iter().enumerate() {
        match session.run(&prep, method, &opts) {
            Ok(r) => {
                // Each row as its run ends: a log shows what a killed job finished.
                if let Some(run) = r {
                    if root {
                        if runs.is_empty() {
                            print_table_head(&run);
                            // An earlier run's summary no longer says what the folder
                            // holds: a job killed from here on leaves none.
                            earlier = summary::take_if_summary(&json);
                        }
                        if let Some(e) = &earlier {
                            summary::remove_stale_probe_files(&options.out, e, &run);
                        }
                        print_table_row(&run);
                    }
                    runs.push(run);
                }
            }
            // Bad input ends the run on every rank (the verdict is shared), and leaves
            // nothing this run wrote (the earlier methods' results; this one's come after
            // its solve).
            Err(e) if e.exit_code() == 2 => {
                if root {
                    for &m in &methods[..done] {
                        crate::session::remove_results(&options.out, &prep.scene, m);
                    }
                    files::remove_if_made(&options.out, made.as_deref());
                }
                return Err(e);
            }
            Err(e) => {
                if root {
                    crate::session::remove_results(&options.out, &prep.scene, method);
                }
                failed.push(summary::FailedRun {
                    method: method.name().into(),
                    reason: e.to_string(),
                });
                first_error.get_or_insert(e);
            }
        }
    }
    let written = if root {
        print_table_foot(&runs);
        for f in &failed {
            crate::say!("{:<6} failed: {}", f.method, f.reason);
        }
        write_json(&json, &summary::Summary { runs, failed })
            .map(|()| crate::say!("summary: {}", json.display()))
    } else {
        Ok(())
    };
    finish(world, written, first_error)
}

/// A run to a target error: the plan checked (bad input before anything is solved),
/// the outputs checked, then the sequence.
fn target_run(
    session: &Session<'_>,
    source: &SceneSource,
    options: &Options,
    methods: Vec<Method>,
    target: &crate::target::TargetOptions,
) -> Result<(), Error> {
    let world = session.world();
    let elsewhere = [
        ("--checkpoint-every", options.checkpoint_every.is_some()),
        ("--resume", options.resume.is_some()),
        ("--reuse-growth", options.reuse_growth.is_some()),
        ("--reassemble", options.reassemble),
    ];
    if let Some((flag, _)) = elsewhere.iter().find(|f| f.1) {
        return agree(
            world,
            Err(Error::Input(format!(
                "{flag}: does not go with --target-error"
            ))),
        );
    }
    let target = crate::target::TargetOptions {
        auto: target.auto
            || source.method_choice(&options.overrides) == crate::methods::MethodChoice::Auto,
        ..target.clone()
    };
    let plan = crate::target::plan(session, source, &options.overrides, methods, &target)?;
    let opts = RunOptions {
        allow_spurious_modes: options.allow_spurious_modes,
        ..RunOptions::default()
    };
    plan.check(session, &opts)?;
    let json = options
        .json
        .clone()
        .unwrap_or_else(|| options.out.join(format!("{}_target.json", plan.scene())));
    // Bad input (exit 2) before a refused quantity (exit 1), which then leaves no folder
    // made for it: both before anything is solved.
    let made = files::to_be_made(&options.out);
    agree(
        world,
        if session.root() {
            crate::session::check_result_paths(&options.out, plan.scene_spec(), plan.methods())
                .and_then(|()| check_outputs(&options.out, &json))
                .inspect_err(|_| files::remove_if_made(&options.out, made.as_deref()))
        } else {
            Ok(())
        },
    )?;
    plan.refuse_singular(session).inspect_err(|_| {
        if session.root() {
            files::remove_if_made(&options.out, made.as_deref());
        }
    })?;
    crate::target::run(session, plan, source, &options.out, &json, &opts)
}

/// The end of a run: the summary written (rank 0's verdict for all), then the first
/// method's failure, if any, as the run's outcome.
fn finish(
    world: &SimpleCommunicator,
    written: Result<(), Error>,
    first_error: Option<Error>,
) -> Result<(), Error> {
    // A run's failure is the cause; a summary that could not be written after it (the
    // same full disk, say) is said after it, not instead.
    let (written, first_error) = match (written, first_error) {
        (Err(w), Some(e)) => (Err(e.then(w)), None),
        other => other,
    };
    agree(world, written)?;
    match first_error {
        Some(e) => agree(world, Err(e)),
        None => Ok(()),
    }
}

/// The fracture test of every method: each method's run is reported, one that fails
/// does not stop the others, and the JSON summary lists what ran and what failed.
fn fracture_all(
    session: &Session<'_>,
    prep: &crate::session::Prepared,
    methods: &[Method],
    options: &Options,
    spec: &crate::fracture::FractureSpec,
) -> Result<(), Error> {
    use crate::fracture::run::{check_saved, identity, read_checkpoint, run, FractureOptions};
    let world = session.world();
    let every = options
        .checkpoint_every
        .unwrap_or(crate::fracture::DEFAULT_CHECKPOINT_EVERY);
    let growth = options
        .reuse_growth
        .unwrap_or(crate::solve::resolve::REUSE_GROWTH);
    let checks = if every == 0 {
        Err(Error::Input(
            "--checkpoint-every 0: must be a whole number >= 1".into(),
        ))
    } else if !(0.0..=1e6).contains(&growth) {
        Err(Error::Input(format!(
            "--reuse-growth {}: must be a number from 0 to 1e6",
            crate::show::written(growth)
        )))
    } else if options.resume.is_some() && methods.len() != 1 {
        Err(Error::Input(
            "--resume continues one method's run: give --method fem, lsm or hlsm".into(),
        ))
    } else {
        Ok(())
    };
    agree(world, checks)?;
    let opts = RunOptions {
        allow_spurious_modes: options.allow_spurious_modes,
        ..RunOptions::default()
    };
    for &m in methods {
        agree(world, session.check(prep, m, &opts))?;
    }
    let json = options.json.clone().unwrap_or_else(|| {
        options
            .out
            .join(format!("{}_summary.json", prep.scene.name))
    });
    crate::fracture::run::check_result_paths(&options.out, &prep.scene.name, methods)?;
    let made = files::to_be_made(&options.out);
    agree(
        world,
        if session.root() {
            // The folders first: check_outputs makes --out.
            check_checkpoint_folders(&options.out, &prep.scene.name, methods, options)
                .and_then(|()| check_outputs(&options.out, &json))
                .inspect_err(|_| files::remove_if_made(&options.out, made.as_deref()))
        } else {
            Ok(())
        },
    )?;
    let folder =
        |m: Method| crate::fracture::checkpoint::folder(&options.out, &prep.scene.name, m.name());
    let fresh: Vec<bool> = methods.iter().map(|&m| !folder(m).exists()).collect();
    let in_use: Vec<PathBuf> = methods
        .iter()
        .map(|&m| options.resume.clone().unwrap_or_else(|| folder(m)))
        .collect();
    // What bad input leaves: nothing this run wrote (the checkpoint folders it made, the
    // result folder it made).
    let abandon = || {
        if session.root() {
            for (&m, _) in methods.iter().zip(&fresh).filter(|f| *f.1) {
                let _ = std::fs::remove_dir_all(folder(m));
            }
            files::remove_if_made(&options.out, made.as_deref());
        }
    };
    // Held to the end of the run: another run into these folders is refused.
    let locks = if session.root() {
        crate::fracture::checkpoint::lock_folders(&in_use, options.resume.is_none())
    } else {
        Ok(Vec::new())
    };
    let _locks = agree(world, locks).inspect_err(|_| abandon())?;
    let mut resumed = match &options.resume {
        Some(dir) => {
            let id = identity(prep, methods[0], spec);
            let read = read_checkpoint(world, dir, &id).and_then(|(saved, dofs)| {
                let checked = check_saved(prep, methods[0], spec, dir, &saved, &dofs)
                    .and_then(|()| resumed_folder_takes_files(session.root(), dir, &saved));
                agree(world, checked).map(|()| (saved, dofs))
            });
            Some(read.inspect_err(|_| abandon())?)
        }
        None => None,
    };
    let fopts = FractureOptions {
        out: options.out.clone(),
        checkpoint_every: every,
        resume: options.resume.clone(),
        allow_spurious_modes: options.allow_spurious_modes,
        reuse_growth: growth,
    };
    let mut summary = crate::fracture::summary::FractureSummary::default();
    let mut first_error = None;
    let remove_results = |method: Method| {
        let stem = format!("{}_{}", prep.scene.name, method.name());
        let files = crate::fracture::output::ResultFiles::of(&options.out, &stem);
        for f in files.all() {
            let _ = std::fs::remove_file(f);
        }
    };
    for (done, &method) in methods.iter().enumerate() {
        match run(session, prep, method, spec, &fopts, resumed.take()) {
            Ok(r) => summary.runs.extend(r),
            // Bad input ends the run on every rank (the verdict is shared), and leaves
            // nothing this run wrote: the earlier methods' results, the checkpoint
            // folders it made.
            Err(e) if e.exit_code() == 2 => {
                if session.root() {
                    methods[..done].iter().for_each(|&m| remove_results(m));
                }
                abandon();
                return Err(e);
            }
            Err(e) => {
                if session.root() {
                    remove_results(method);
                }
                summary.failed.push(summary::FailedRun {
                    method: method.name().into(),
                    reason: e.to_string(),
                });
                first_error.get_or_insert(e);
            }
        }
    }
    if session.root() {
        // A folder made for a run that ended before its first checkpoint.
        for (&m, _) in methods.iter().zip(&fresh).filter(|f| *f.1) {
            let _ = std::fs::remove_dir(folder(m));
        }
    }
    let written = if session.root() {
        print_fracture_table(&summary);
        write_json(&json, &summary).map(|()| crate::say!("summary: {}", json.display()))
    } else {
        Ok(())
    };
    finish(world, written, first_error)
}

/// Before solving: each method's checkpoint folder is a folder that takes files, or can
/// be made one (the folder a run resumes from is checked with its checkpoint,
/// [`resumed_folder_takes_files`]), and nothing but a file stands where a result file
/// goes. Either failed the run only at its first checkpoint or its end.
fn check_checkpoint_folders(
    out: &Path,
    scene: &str,
    methods: &[Method],
    options: &Options,
) -> Result<(), Error> {
    for m in methods {
        let stem = format!("{scene}_{}", m.name());
        let results = crate::fracture::output::ResultFiles::of(out, &stem).all();
        files::result_targets(&results).map_err(Error::Input)?;
        if options.resume.is_some() {
            continue;
        }
        let dir = crate::fracture::checkpoint::folder(out, scene, m.name());
        if dir.exists() && !dir.is_dir() {
            return Err(Error::Input(format!(
                "{}: the checkpoint folder is a file: remove it or give another --out",
                dir.display()
            )));
        }
        if dir.is_dir() {
            files::takes_files(&dir).map_err(|e| {
                Error::of_io(format!(
                    "{}: the checkpoint folder takes no new file ({e}): make room or make it writable, or give another --out",
                    dir.display()
                ), &e)
            })?;
        }
    }
    Ok(())
}

/// Before a continued run solves: the folder it continues takes files, as its next
/// checkpoint goes there (a finished run's results go to --out only). Rank 0's check.
fn resumed_folder_takes_files(
    root: bool,
    dir: &Path,
    saved: &crate::fracture::checkpoint::Saved,
) -> Result<(), Error> {
    if !root || saved.state.done {
        return Ok(());
    }
    files::takes_files(dir).map_err(|e| {
        Error::of_io(format!(
            "--resume {}: cannot write there ({e}): a continued run writes its checkpoints into the folder it continues",
            dir.display()
        ), &e)
    })
}

/// `shown`, or a dash where there were no solves to show it of.
fn or_dash(solves: usize, shown: String) -> String {
    if solves == 0 {
        "-".into()
    } else {
        shown
    }
}

fn print_fracture_table(s: &crate::fracture::summary::FractureSummary) {
    if let Some(r) = s.runs.first() {
        crate::say!(
            "{} fracture ({} strategy): {} particles, mean bond {}, tensile strength {}, {}",
            r.scene,
            r.strategy,
            r.particles,
            sig(r.mean_bond_length, 4),
            r.tensile_strength,
            crate::names::count(r.ranks, "rank")
        );
        if let Some(line) = r
            .partition
            .as_ref()
            .and_then(|p| shown_partition(p, r.ranks))
        {
            crate::say!("{line}");
        }
        crate::say!(
            "{:<6} {:>10} {:>12} {:>8} {:>6} {:>9} {:>10} {:>11} {:>7} {:>11} {:>8}",
            "method",
            "peak_load",
            "deflection",
            "broken",
            "steps",
            "resolves",
            "first_s",
            "resolve_s",
            "ratio",
            "break_ratio",
            "total_s"
        );
    }
    for r in &s.runs {
        let c = &r.cost;
        crate::say!(
            "{:<6} {:>10} {:>12} {:>8} {:>6} {:>9} {:>10} {:>11} {:>7} {:>11} {:>8.2}",
            r.method,
            sig(r.peak_load, 6),
            sig(r.deflection_at_peak, 5),
            r.broken_pieces,
            r.steps,
            r.resolves,
            sig(c.first_solve_s, 3),
            or_dash(r.resolves, sig(c.mean_resolve_s, 3)),
            or_dash(r.resolves, format!("{:.3}", c.resolve_ratio)),
            or_dash(c.after_break.solves, format!("{:.3}", c.after_break.ratio)),
            c.total_s
        );
        use crate::fracture::output::FRAGMENT_LINES;
        for f in r.fragments.iter().take(FRAGMENT_LINES) {
            crate::say!(
                "       step {}: fragment of {} particles at {} taken out of the solve",
                f.step,
                f.particles,
                crate::show::point(f.at)
            );
        }
        let more = r.fragments.len().saturating_sub(FRAGMENT_LINES);
        if more > 0 {
            crate::say!("       and {more} more fragments (all in the summary's fragments)");
        }
        for n in &r.notes {
            crate::say!("       note: {n}");
        }
        if r.calibration == "triangle" && r.method != "fem" {
            crate::say!("       calibration triangle: springs fitted per triangle");
        }
    }
    for f in &s.failed {
        crate::say!("{:<6} failed: {}", f.method, f.reason);
    }
}

/// The split's line, when there is a split or an order to show.
fn shown_partition(p: &summary::PartitionSummary, ranks: usize) -> Option<String> {
    (ranks > 1 || !matches!(p.ordering.as_str(), "natural" | "")).then(|| partition_line(p))
}

/// The split's quality in one line.
fn partition_line(p: &summary::PartitionSummary) -> String {
    let q = &p.quality;
    let order = match p.ordering.as_str() {
        "natural" | "" => String::new(),
        o => format!(", {o} order"),
    };
    let empty = match q.empty_parts {
        0 => String::new(),
        n => format!(
            "; {n} {} no particle (too few particles per rank for {}: use fewer ranks or --partitioner geometric)",
            if n == 1 { "rank owns" } else { "ranks own" },
            p.partitioner
        ),
    };
    format!(
        "partition {}{order}: edge cut {} of {} bonds ({:.3} %), ghosts {:.3} % of the particles, imbalance {:.4}{empty}",
        p.partitioner,
        q.edge_cut,
        q.edges,
        100.0 * q.edge_cut as f64 / q.edges.max(1) as f64,
        100.0 * q.ghost_fraction,
        q.imbalance
    )
}

/// The table's head: the scene, the split, the column names (from the first run).
fn print_table_head(first: &summary::RunSummary) {
    let q = &first.mesh;
    crate::say!(
        "{} scene: {} particles, {} triangles, mean bond {}, min angle {:.1} deg, {}, E = {:e}, nu = {}, plane {}",
        first.scene, first.particles, first.triangles, sig(first.mean_bond_length, 4), q.min_angle_deg, crate::names::count(first.ranks, "rank"), first.e, first.nu, first.plane
    );
    if let Some(line) = first
        .partition
        .as_ref()
        .and_then(|p| shown_partition(p, first.ranks))
    {
        crate::say!("{line}");
    }
    // A scene without a headline has no headline columns (they read "-  - reference").
    let headline = first.headline.as_ref().map_or(String::new(), |h| {
        format!(" {:>14} {:>12} {:>9}", h.name, "- reference", "rel")
    });
    crate::say!(
        "{:<6} {:>9} {:>9} {:>6} {:>11} {:>9}{headline}",
        "method",
        "particles",
        "DOFs",
        "iters",
        "assemble_s",
        "solve_s",
    );
}

/// One run's row of the table, with its notes.
fn print_table_row(r: &summary::RunSummary) {
    let headline = r.headline.as_ref().map_or(String::new(), |h| {
        // No relative error against a reference of 0 (the JSON's null).
        let rel = match 100.0 * h.rel_error {
            p if !p.is_finite() => "-".into(),
            // Below the column's two decimals: its size, not `-0.00%`.
            p if p != 0.0 && p.abs() < 0.005 => format!("{p:+.1e}%"),
            p => crate::show::percent(p, 2, true),
        };
        format!(
            " {:>14} {:>12} {rel:>9}",
            format!("{:.6e}", h.value),
            format!("{:.3e}", h.value - h.reference)
        )
    });
    crate::say!(
        "{:<6} {:>9} {:>9} {:>6} {:>11.3} {:>9.3}{headline}",
        r.method,
        r.particles,
        r.dofs,
        r.ksp.iterations,
        r.timings_s.assemble,
        r.timings_s.solve,
    );
    if r.negative_ks && r.fit.is_none() {
        crate::say!(
            "       note: ks = {:.4e} < 0 for nu = {} (plane {}): negative shear springs",
            r.ks,
            r.nu,
            r.plane
        );
    }
    for n in &r.notes {
        crate::say!("       note: {n}");
    }
    if let Some(f) = &r.fit {
        crate::say!(
                "       calibration triangle: {} triangles fit exactly, {} by least squares (worst residual {:.2}%), {} with a negative spring",
                f.exact,
                f.least_squares,
                100.0 * f.worst_residual,
                f.negative
            );
    }
}

/// The table's foot: the headline's reference and every run's L2 errors.
fn print_table_foot(runs: &[summary::RunSummary]) {
    let Some(first) = runs.first() else { return };
    if let Some(h) = &first.headline {
        crate::say!("reference {}: {:.4e}", h.name, h.reference);
    }
    for r in runs {
        let errors: Vec<String> = r
            .probes
            .iter()
            .filter_map(|p| {
                p.rel_l2_error
                    .filter(|_| p.x.len() > 1)
                    .map(|e| format!("{} {}", p.name, crate::show::percent(100.0 * e, 3, false)))
            })
            .chain(
                r.body_l2_error
                    .map(|e| format!("body L2 {}", crate::show::percent(100.0 * e, 3, false))),
            )
            .collect();
        if !errors.is_empty() {
            crate::say!("{:<6} L2 errors: {}", r.method, errors.join(", "));
        }
    }
}
