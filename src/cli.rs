//! The command line. PETSc's one-dash `-options` (with their values) are split off first
//! and go to PETSc's options database; hlsm-par's own `--flags` are parsed by clap, so
//! `--help`, `--version`, "did you mean" and the messages follow its conventions and the
//! help is generated from the definitions below. Values are parsed here (strings to
//! numbers and enums) and validated by the scene builder.

use crate::lattice::generate::Structure;
use crate::methods::hlsm::Layout;
use crate::methods::material::Plane;
use crate::methods::MethodChoice;
use crate::names::Named;
use crate::scenes::file::Overrides;
use crate::scenes::Strategy;
use crate::study::{StudyInfo, STUDIES};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use std::path::PathBuf;

/// A clap value parser for a [`Named`] enum: its names are the possible values.
fn named<T: Named + Clone + Send + Sync>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(T::NAMES.iter().map(|(_, n)| PossibleValue::new(*n)))
        .map(|s: String| T::parse(&s).expect("clap admits only the names"))
}

/// A number flag's value: what Rust reads, except a nonzero number too small for a double,
/// which it reads as 0 (`1e-1000`), or too large, which it reads as infinity (`1e400`):
/// the flag's check would then name 0 or inf.
fn number(text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|e| format!("{e}"))?;
    let mantissa = text.split(['e', 'E']).next().unwrap_or("");
    if v == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c)) {
        return Err("too small to tell from 0 in double precision".into());
    }
    if v.is_infinite() && !text.to_ascii_lowercase().contains("inf") {
        return Err("too large for a double (past 1.8e308)".into());
    }
    Ok(v)
}

/// A file or folder flag's value: any path but one with a control character (a newline
/// in `--out` split the run's messages over two lines).
fn path(text: &str) -> Result<PathBuf, String> {
    match text.chars().find(|c| c.is_control()) {
        Some(c) => Err(format!(
            "a name with a control character ({}) is refused",
            c.escape_debug()
        )),
        None => Ok(PathBuf::from(text)),
    }
}

fn study_names() -> PossibleValuesParser {
    PossibleValuesParser::new(
        STUDIES
            .iter()
            .map(|s| PossibleValue::new(s.name).help(s.description)),
    )
}

const ABOUT: &str =
    "2D elasticity with lattice spring models (linear DLSM, high-order LSM) and CST \
finite elements, assembled and solved with PETSc across MPI ranks";

const LONG_ABOUT: &str =
    "2D elasticity with lattice spring models (linear DLSM, high-order LSM) and CST \
finite elements, assembled and solved with PETSc across MPI ranks.

With no arguments it solves the built-in scene, the paper's beam (60 x 6 m, E = 1 GPa, 2 kN at \
the top midpoint), with fem, lsm and hlsm into one table.

SCENE is a shipped scene (beam, plate_hole, brazilian_disc, crack_plate, fracture_3pb, \
fracture_3pb_platens, cantilever, tension_square) or a scene file ending in .toml; scene values are the defaults of the options.";

const PETSC_HELP: &str = "PETSc options (one dash) go to PETSc's options database, as do \
PETSC_OPTIONS and -options_file FILE; give them after the scene. The default solver is \
-ksp_type cg -pc_type gamg -ksp_rtol 1e-10 -ksp_atol 0 -pc_gamg_threshold 0.01, for example:
  -ksp_type minres -pc_type jacobi                another Krylov method and preconditioner
  -ksp_type preonly -pc_type lu -pc_factor_mat_solver_type mumps   a direct solve
  -ksp_monitor -ksp_view                          watch and describe the solver
  -log_view                                       time per stage: mesh, partition, distribute, assemble, solve (setup in it), output
Options PETSc did not use are reported as warnings at the end of the run.

Exit codes: 0 success, 1 solve or runtime failure, 2 bad input.";

/// hlsm-par's command line (without the PETSc options).
#[derive(Parser, Debug)]
#[command(
    name = "hlsm-par",
    version,
    about = ABOUT,
    long_about = LONG_ABOUT,
    after_help = PETSC_HELP,
    subcommand_precedence_over_arg = true,
    allow_negative_numbers = true,
    disable_help_subcommand = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    run: RunArgs,
}

/// The scene and the values that override its lattice and material.
#[derive(Args, Debug, Clone, Default)]
struct SceneArgs {
    /// The scene: a shipped name or a .toml file [default: beam]
    #[arg(value_name = "SCENE")]
    scene_pos: Option<String>,
    /// The scene (same as the positional SCENE)
    #[arg(long, value_name = "NAME|FILE")]
    scene: Option<String>,
    /// Target bond length [default: the scene's]
    #[arg(long, value_parser = number, value_name = "L")]
    lattice_size: Option<f64>,
    /// Lattice structure (paper Fig. 14): a Delaunay, b a disturbed, c regular, d c disturbed [default: the scene's, else c]
    #[arg(long, value_parser = named::<Structure>())]
    structure: Option<Structure>,
    /// Largest random move of structures b, d, as a fraction of the size, in [0, 0.5) [default: the scene's, else 0.2]
    #[arg(long, value_parser = number, value_name = "F")]
    disturbance: Option<f64>,
    /// Seed of the random moves [default: the scene's, else 1]
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Turn the rows of structures c, d by DEG degrees from x, -360 to 360; the first row runs through the body's lowest point in the turned frame (-90: along the left edge) [default: the scene's, else 0]
    #[arg(long, value_parser = number, value_name = "DEG", allow_negative_numbers = true)]
    lattice_angle: Option<f64>,
    /// Piece springs: lattice (the paper's, from the lattice-wide alpha) or triangle (each triangle's six springs fitted to the continuum energy) [default: the scene's, else lattice]
    #[arg(long, value_parser = named::<crate::methods::calibration::Calibration>())]
    calibration: Option<crate::methods::calibration::Calibration>,
    /// How the rows of a regular rectangle (structure c) end on its left and right edges: half (30-60-90 half cells) or obtuse (a particle every other row: 30-120-30 cells, which springs fitted per triangle fit) [default: the scene's, else half]
    #[arg(long, value_parser = named::<crate::lattice::regular::RowEnds>())]
    row_ends: Option<crate::lattice::regular::RowEnds>,
    /// Where hlsm's particle strain is evaluated: centroid (of each adjacent triangle), particle (the enriched strain at the particle), linear (B u only), subsprings (mean over the sub-spring points) [default: the scene's, else centroid]
    #[arg(long, value_parser = named::<crate::fields::Recovery>())]
    recovery: Option<crate::fields::Recovery>,
    /// Plane stress or plane strain [default: the scene's]
    #[arg(long, value_parser = named::<Plane>())]
    plane: Option<Plane>,
    /// Poisson's ratio, -1 < V < 0.5 [default: the scene's]
    #[arg(long, value_parser = number, value_name = "V", allow_negative_numbers = true)]
    nu: Option<f64>,
    /// Young's modulus, 1e-100 < E <= 1e100 [default: the scene's]
    #[arg(long, value_parser = number, value_name = "E")]
    young: Option<f64>,
    /// The most particles a lattice may have (estimated before it is built) [default: 4000000]
    #[arg(long, value_name = "N")]
    max_particles: Option<usize>,
}

/// Which methods, and hlsm's sub springs.
#[derive(Args, Debug, Clone, Default)]
struct MethodArgs {
    /// Method(s) to run; auto (with --target-error): the one predicted to reach it cheapest [default: the scene's, else all]
    #[arg(long, value_parser = named::<MethodChoice>())]
    method: Option<MethodChoice>,
    /// hlsm sub-spring layout, Table 1 [default: the scene's, else d]
    #[arg(long, value_parser = named::<Layout>())]
    layout: Option<Layout>,
    /// hlsm sub springs per bond piece, 1 to 64 [default: the scene's, else 2]
    #[arg(long, value_name = "N")]
    subsprings: Option<usize>,
    /// A solver preset, expanded to PETSc options that PETSc options on the command line override: gamg (CG + GAMG, the default), hypre (CG + BoomerAMG, nodal), ml (CG + ML with the near-null space), mumps (LU), jacobi (CG + Jacobi)
    #[arg(long, value_parser = named::<crate::presets::Solver>())]
    solver: Option<crate::presets::Solver>,
}

#[derive(Args, Debug, Clone, Default)]
struct RunArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    methods: MethodArgs,
    /// Folder for the result files
    #[arg(long, value_parser = path, value_name = "DIR", default_value = "results")]
    out: PathBuf,
    /// JSON summary [default: DIR/SCENE_summary.json; a --target-error run: DIR/SCENE_target.json]
    #[arg(long, value_parser = path, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Also time a second assembly into the same nonzero pattern (the fracture path)
    #[arg(long)]
    reassemble: bool,
    /// Run hlsm layouts a, c (or 1 sub spring), or hlsm with springs fitted per triangle, despite their spurious zero- or negative-energy modes
    #[arg(long)]
    allow_spurious_modes: bool,
    /// How the particles are split over the ranks: metis (k-way on the whole graph, rank 0), ptscotch (PT-Scotch through PETSc's MatPartitioning, on the graph spread over the ranks), geometric (recursive coordinate bisection on every rank: the cheapest; on the shipped scenes its cut is within 3 % of METIS's but for one, +12 %) [default: geometric]
    #[arg(long, value_parser = named::<crate::partition::Partitioner>())]
    partitioner: Option<crate::partition::Partitioner>,
    /// The order of the particles (the solver's rows) inside each rank's part: natural (the lattice's rows) or rcm (reverse Cuthill-McKee, bandwidth-reducing) [default: natural]
    #[arg(long, value_parser = named::<crate::partition::Ordering>())]
    ordering: Option<crate::partition::Ordering>,
    #[command(flatten)]
    fracture: FractureArgs,
    #[command(flatten)]
    target: TargetArgs,
}

/// A run to a target error.
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Target error (the lattice an accuracy needs)")]
struct TargetArgs {
    /// Refine the lattice from the scene's size until the estimated relative error of the headline probe (or --target) is at most E, 0 < E < 1; exit 1 if it is not reached or cannot be trusted
    #[arg(long, value_parser = number, value_name = "E", allow_negative_numbers = true)]
    target_error: Option<f64>,
    /// The probe the target error is on: a point or line probe of the scene [default: the scene's headline]
    #[arg(long, value_name = "PROBE")]
    target: Option<String>,
    /// Lattice size ratio between levels, 1.1 to 4 [default: 1.41421356, twice the particles per level]
    #[arg(long, value_parser = number, value_name = "R")]
    target_ratio: Option<f64>,
    /// Do not stop at a sequence that cannot be trusted: continue to the particle limit and report it
    #[arg(long)]
    target_error_anyway: bool,
}

impl TargetArgs {
    /// The target options, checked; `None` without `--target-error`.
    fn options(&self, auto: bool) -> Result<Option<crate::target::TargetOptions>, String> {
        let Some(error) = self.target_error else {
            let lone = [
                ("--target", self.target.is_some()),
                ("--target-ratio", self.target_ratio.is_some()),
                ("--target-error-anyway", self.target_error_anyway),
                ("--method auto", auto),
            ];
            return match lone.iter().find(|f| f.1) {
                Some((flag, _)) => Err(format!(
                    "{flag}: belongs to a run to a target error: give --target-error E too"
                )),
                None => Ok(None),
            };
        };
        if !(error.is_finite() && error > 0.0 && error < 1.0) {
            return Err(format!(
                "--target-error {}: must be a relative error in (0, 1), e.g. 0.01 for 1 %",
                crate::show::written(error)
            ));
        }
        if error < crate::target::SMALLEST_TARGET {
            return Err(format!(
                "--target-error {}: below {:e}, finer than a double-precision solve resolves",
                crate::show::written(error),
                crate::target::SMALLEST_TARGET
            ));
        }
        let ratio = self.target_ratio.unwrap_or(crate::target::DEFAULT_RATIO);
        if !(ratio.is_finite() && (1.1..=4.0).contains(&ratio)) {
            return Err(format!(
                "--target-ratio {}: must be a number from 1.1 to 4",
                crate::show::written(ratio)
            ));
        }
        Ok(Some(crate::target::TargetOptions {
            error,
            probe: self.target.clone(),
            anyway: self.target_error_anyway,
            ratio,
            auto,
        }))
    }
}

/// A fracture test's options (scenes with a `[fracture]` table).
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Fracture (scenes with a [fracture] table)")]
struct FractureArgs {
    /// Load steps from 0 to the prescribed displacement, 1 to 1000000 (not with strategy event, which solves once per breaking) [default: the scene's, else 100]
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// all: every unit over its limit per re-solve; critical: the worst one; event: sequentially linear [default: the scene's, else all]
    #[arg(long, value_parser = named::<Strategy>())]
    strategy: Option<Strategy>,
    /// A checkpoint (and a saved frame) every K steps or events, K >= 1 [default: 10]
    #[arg(long, value_name = "K")]
    checkpoint_every: Option<usize>,
    /// Continue the run whose checkpoint folder is DIR (OUT/SCENE_METHOD_checkpoint)
    #[arg(long, value_parser = path, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// Rebuild the preconditioner once a re-solve takes more than G x (+3) the iterations of the solve after the last build; 0: after every solve of more than 3 iterations [default: 1.5]
    #[arg(long, value_parser = number, value_name = "G")]
    reuse_growth: Option<f64>,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// Build the lattice only: print its quality, optionally draw it
    Mesh {
        #[command(flatten)]
        scene: SceneArgs,
        /// Draw particles, bonds, supports (blue), and loads and prescribed displacements (red
        /// arrows) into a PNG file
        #[arg(long, value_parser = path, value_name = "FILE")]
        png: Option<PathBuf>,
        /// The mesh quality as JSON
        #[arg(long, value_parser = path, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Spectra of the triangle matrices per shape and of the assembled, constrained system
    Inspect {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        methods: MethodArgs,
        /// The inspection as JSON
        #[arg(long, value_parser = path, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Run a verification study into DIR: report.md, CSV data and PNG/SVG charts
    Study {
        /// The study (required unless --list is given)
        #[arg(value_parser = study_names(), required_unless_present = "list")]
        name: Option<String>,
        /// Output folder [default: results/study/NAME]
        #[arg(long, value_parser = path, value_name = "DIR")]
        out: Option<PathBuf>,
        /// The small version
        #[arg(long)]
        quick: bool,
        /// Print the study names, one a line, and stop
        #[arg(long, conflicts_with_all = ["name", "quick", "out"])]
        list: bool,
    },
}

/// What the user asked for; `None` in `overrides` leaves the value to the scene file.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Scene: a shipped name or a `.toml` path.
    pub scene: String,
    /// Lattice, material and method values over the scene's.
    pub overrides: Overrides,
    /// Output folder.
    pub out: PathBuf,
    /// JSON summary path (default `OUT/SCENE_summary.json`).
    pub json: Option<PathBuf>,
    /// Time a second assembly into the same nonzero pattern.
    pub reassemble: bool,
    /// Run hlsm layouts with spurious zero-energy modes anyway.
    pub allow_spurious_modes: bool,
    /// Fracture: a checkpoint every this many steps.
    pub checkpoint_every: Option<usize>,
    /// Fracture: the checkpoint folder to continue from.
    pub resume: Option<PathBuf>,
    /// Fracture: the iteration growth that rebuilds a reused preconditioner.
    pub reuse_growth: Option<f64>,
    /// A solver preset (its PETSc options go before the command line's).
    pub solver: Option<crate::presets::Solver>,
    /// How the particles are split over the ranks.
    pub partitioner: crate::partition::Partitioner,
    /// The order inside each rank's part.
    pub ordering: crate::partition::Ordering,
    /// A run to a target error.
    pub target: Option<crate::target::TargetOptions>,
}

/// A parsed command line.
#[derive(Debug)]
pub enum Command {
    /// Solve, passing `petsc_args` (program name first) to PETSc.
    Run {
        /// hlsm-par's options.
        options: Options,
        /// Program name and PETSc options.
        petsc_args: Vec<String>,
    },
    /// Build the lattice only: print its quality, optionally draw it.
    Mesh {
        /// The scene and lattice options.
        options: Options,
        /// PNG to draw.
        png: Option<PathBuf>,
    },
    /// Spectra of the triangle and assembled matrices.
    Inspect {
        /// The scene, methods and lattice options.
        options: Options,
    },
    /// Run a verification study.
    Study {
        /// Which.
        info: &'static StudyInfo,
        /// Output folder (default `results/study/NAME`).
        out: PathBuf,
        /// The small version.
        quick: bool,
        /// Program name and PETSc options.
        petsc_args: Vec<String>,
    },
    /// Print this text (help, version, the study list) and stop.
    Print(String),
}

/// Long flags of every command that take a value (so a value like `-0.2` after them is
/// theirs, not a PETSc option).
fn flags_with_values() -> Vec<String> {
    fn walk(c: &clap::Command, out: &mut Vec<String>) {
        for a in c.get_arguments() {
            if let Some(long) = a.get_long() {
                if a.get_action().takes_values() {
                    out.push(format!("--{long}"));
                }
            }
        }
        c.get_subcommands().for_each(|s| walk(s, out));
    }
    let mut out = Vec::new();
    walk(&Cli::command(), &mut out);
    out
}

/// hlsm-par's own one-letter flags (`-h` help, `-V` version): no PETSc option.
const SHORT_FLAGS: [&str; 2] = ["-h", "-V"];

/// Whether `arg` is a PETSc option: one dash, not a negative number, not one of
/// [`SHORT_FLAGS`].
fn is_petsc_option(arg: &str) -> bool {
    arg.starts_with('-')
        && !arg.starts_with("--")
        && arg.len() > 1
        && !SHORT_FLAGS.contains(&arg)
        && arg.parse::<f64>().is_err()
}

/// Whether `arg` can be the value of the PETSc option before it. A scene or a command name
/// never is: `-ksp_monitor beam` is a flag and the scene.
fn is_petsc_value(arg: &str) -> bool {
    let names_a_scene = arg.ends_with(".toml")
        || crate::scenes::SHIPPED.iter().any(|(n, _)| *n == arg)
        || ["mesh", "inspect", "study"].contains(&arg);
    !names_a_scene && (!arg.starts_with('-') || arg.parse::<f64>().is_ok())
}

/// Splits `args` (program name first) into hlsm-par's (program name first) and PETSc's.
pub fn split_petsc(args: &[String]) -> (Vec<String>, Vec<String>) {
    let with_values = flags_with_values();
    let mut ours = vec![args.first().cloned().unwrap_or_else(|| "hlsm-par".into())];
    let mut petsc = Vec::new();
    let mut rest = args.iter().skip(1).peekable();
    while let Some(a) = rest.next() {
        if a == "--" {
            ours.push(a.clone());
            ours.extend(rest.by_ref().cloned());
        } else if a.starts_with("--") {
            // A PETSc option is no flag's value (`--out -ksp_view`: clap then says the
            // value is missing).
            let value = if with_values.contains(a) {
                rest.next_if(|v| !is_petsc_option(v))
            } else {
                None
            };
            match value {
                // Joined, so that clap takes a number with a dash that is no digit
                // (`--nu -inf`) as the value, not as short flags.
                Some(v) if v.starts_with('-') && v.parse::<f64>().is_ok() => {
                    ours.push(format!("{a}={v}"));
                }
                Some(v) => ours.extend([a.clone(), v.clone()]),
                None => ours.push(a.clone()),
            }
        } else if is_petsc_option(a) {
            petsc.push(a.clone());
            if let Some(v) = rest.next_if(|v| is_petsc_value(v)) {
                petsc.push(v.clone());
            }
        } else {
            ours.push(a.clone());
        }
    }
    (ours, petsc)
}

/// A clap error as one line: its message, its tip, and where to look.
fn one_line(e: &clap::Error, hidden: &[&str]) -> String {
    let mut text = e.render().to_string();
    // A refused value with a control character in it: shown escaped, on the one line.
    use clap::error::{ContextKind, ContextValue};
    if let Some(ContextValue::String(v)) = e.get(ContextKind::InvalidValue) {
        if v.chars().any(char::is_control) {
            text = text.replace(&format!("'{v}'"), &format!("'{}'", v.escape_debug()));
        }
    }
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let mut first = lines
        .next()
        .unwrap_or("bad command line")
        .trim_start_matches("error: ")
        .to_string();
    // A message that lists what it means on the lines below ("the following required
    // arguments were not provided:"): the list, on the one line.
    let listed: Vec<&str> = text
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .map(str::trim)
        .collect();
    if first.ends_with(':') && !listed.is_empty() {
        first = format!("{first} {}", listed.join(", "));
    }
    // An invalid value: what the argument takes, which clap lists below it.
    let possible = text
        .lines()
        .map(str::trim)
        .find(|l| l.starts_with("[possible values:"));
    if let Some(p) = possible {
        first = format!("{first} {p}");
    }
    // No tip points at a flag the subcommand takes only to refuse it.
    let points_at_hidden = |l: &str| {
        hidden
            .iter()
            .any(|h| l.contains(&format!("'--{}'", h.replace('_', "-"))))
    };
    // clap's "to pass '--x' as a value, use '-- --x'" is no way to give hlsm-par a flag.
    let tips: Vec<&str> = lines
        .filter(|l| l.starts_with("tip:") && !points_at_hidden(l) && !l.contains("as a value"))
        .collect();
    if tips.is_empty() {
        format!("{first} (see --help)")
    } else {
        format!("{first} ({}; see --help)", tips.join("; "))
    }
}

impl SceneArgs {
    fn scene(&self) -> Result<String, String> {
        match (&self.scene_pos, &self.scene) {
            (Some(a), Some(b)) if a != b => Err(format!(
                "the scene is given twice: '{a}' and --scene '{b}': give one"
            )),
            (Some(s), _) | (None, Some(s)) => Ok(s.clone()),
            (None, None) => Ok(crate::scenes::DEFAULT.to_string()),
        }
    }

    fn options(&self, m: &MethodArgs) -> Result<Options, String> {
        Ok(Options {
            scene: self.scene()?,
            overrides: Overrides {
                lattice_size: self.lattice_size,
                structure: self.structure,
                seed: self.seed,
                disturbance: self.disturbance,
                nu: self.nu,
                young: self.young,
                plane: self.plane,
                method: m.method,
                layout: m.layout,
                subsprings: m.subsprings,
                max_particles: self.max_particles,
                lattice_angle: self.lattice_angle,
                calibration: self.calibration,
                recovery: self.recovery,
                row_ends: self.row_ends,
                steps: None,
                strategy: None,
            },
            out: PathBuf::from("results"),
            json: None,
            reassemble: false,
            allow_spurious_modes: false,
            checkpoint_every: None,
            resume: None,
            reuse_growth: None,
            solver: m.solver,
            partitioner: Default::default(),
            ordering: Default::default(),
            target: None,
        })
    }
}

/// Flags a subcommand parses only to refuse them with a reason (`--nu: no effect on the
/// mesh`): hidden from its help, which lists what it takes.
const REFUSED: &[(&str, &[&str])] = &[
    ("mesh", &["calibration", "recovery", "plane", "nu", "young"]),
    ("inspect", &["solver"]),
];

/// The command line's grammar, with [`REFUSED`] hidden.
fn command() -> clap::Command {
    REFUSED.iter().fold(Cli::command(), |cmd, &(sub, ids)| {
        cmd.mut_subcommand(sub, |c| {
            ids.iter().fold(c, |c, &id| c.mut_arg(id, |a| a.hide(true)))
        })
    })
}

/// Parses `args` (program name first).
pub fn parse(args: &[String]) -> Result<Command, String> {
    let (ours, petsc) = split_petsc(args);
    let mut petsc_args = vec![ours[0].clone()];
    petsc_args.extend(petsc.iter().cloned());
    let cli = match command()
        .try_get_matches_from(&ours)
        .and_then(|m| Cli::from_arg_matches(&m))
    {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => return Ok(Command::Print(e.render().to_string())),
        Err(e) => {
            let sub = ours.get(1).map(String::as_str);
            let hidden = REFUSED
                .iter()
                .find(|r| Some(r.0) == sub)
                .map_or(&[][..], |r| r.1);
            return Err(one_line(&e, hidden));
        }
    };
    if let Some(sub) = &cli.command {
        let name = match sub {
            Sub::Mesh { .. } => "mesh",
            Sub::Inspect { .. } => "inspect",
            Sub::Study { .. } => "study",
        };
        if ours.get(1).map(String::as_str) != Some(name) {
            return Err(format!(
                "'{name}' must come first, with its options after it (see {name} --help)"
            ));
        }
    }
    let no_petsc = |what: &str| match petsc.first() {
        Some(o) => Err(format!("{what} takes no PETSc options: {o} (see --help)")),
        None => Ok(()),
    };
    match cli.command {
        None => {
            let r = cli.run;
            let auto = r.methods.method == Some(crate::methods::MethodChoice::Auto);
            let target = r.target.options(auto)?;
            let mut options = Options {
                target,
                out: r.out,
                json: r.json,
                reassemble: r.reassemble,
                allow_spurious_modes: r.allow_spurious_modes,
                partitioner: r.partitioner.unwrap_or_default(),
                ordering: r.ordering.unwrap_or_default(),
                checkpoint_every: r.fracture.checkpoint_every,
                resume: r.fracture.resume,
                reuse_growth: r.fracture.reuse_growth,
                ..r.scene.options(&r.methods)?
            };
            options.overrides.steps = r.fracture.steps;
            options.overrides.strategy = r.fracture.strategy;
            Ok(Command::Run {
                options,
                petsc_args,
            })
        }
        Some(Sub::Mesh { scene, png, json }) => {
            no_petsc("mesh")?;
            let options = Options {
                json,
                ..scene.options(&MethodArgs::default())?
            };
            Ok(Command::Mesh { options, png })
        }
        Some(Sub::Inspect {
            scene,
            methods,
            json,
        }) => {
            no_petsc("inspect")?;
            if methods.solver.is_some() {
                return Err(
                    "inspect solves nothing: --solver belongs to a run (see --help)".into(),
                );
            }
            let options = Options {
                json,
                ..scene.options(&methods)?
            };
            Ok(Command::Inspect { options })
        }
        Some(Sub::Study {
            name,
            out,
            quick,
            list,
        }) => {
            if list {
                no_petsc("study --list")?;
                let names: Vec<&str> = STUDIES.iter().map(|s| s.name).collect();
                return Ok(Command::Print(names.join("\n")));
            }
            let name = name.expect("clap requires a name without --list");
            let info = crate::study::find(&name).expect("clap admits only study names");
            Ok(Command::Study {
                info,
                out: out.unwrap_or_else(|| PathBuf::from("results/study").join(info.name)),
                quick,
                petsc_args,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::Kind;

    fn args(s: &str) -> Vec<String> {
        std::iter::once("hlsm-par")
            .chain(s.split_whitespace())
            .map(String::from)
            .collect()
    }

    fn run(s: &str) -> (Options, Vec<String>) {
        match parse(&args(s)).unwrap() {
            Command::Run {
                options,
                petsc_args,
            } => (options, petsc_args),
            c => panic!("{c:?}"),
        }
    }

    #[test]
    fn a_path_with_a_control_character_is_refused_on_one_line() {
        // `--out $'a\nb'` printed "summary: a" and "b/beam_summary.json" on two lines.
        for (flag, value) in [
            ("--out", "a\nb"),
            ("--json", "s\t.json"),
            ("--resume", "c\r"),
            ("--out", "\n"),
        ] {
            let a = ["hlsm-par", flag, value].map(String::from);
            let e = parse(&a).unwrap_err();
            assert!(!e.contains(['\n', '\t', '\r']), "{e:?}");
            assert!(e.contains(&value.escape_debug().to_string()), "{e}");
            assert!(e.contains("a name with a control character"), "{e}");
        }
        let a = ["hlsm-par", "mesh", "--png", "a\u{7}.png"].map(String::from);
        assert!(parse(&a)
            .unwrap_err()
            .contains("control character (\\u{7})"));
        assert_eq!(run("--out sp\u{fc}").0.out, PathBuf::from("sp\u{fc}"));
    }

    #[test]
    fn help_lists_what_a_subcommand_takes_and_it_still_refuses_the_rest_by_name() {
        let help = |a: &str| match parse(&args(a)).unwrap() {
            Command::Print(text) => text,
            _ => panic!("{a}: not help"),
        };
        let (mesh, inspect, run) = (help("mesh --help"), help("inspect --help"), help("--help"));
        for flag in [
            "--nu ",
            "--young ",
            "--plane ",
            "--recovery ",
            "--calibration ",
        ] {
            assert!(!mesh.contains(flag) && run.contains(flag), "{flag}");
        }
        assert!(mesh.contains("--lattice-size ") && mesh.contains("--structure "));
        assert!(!inspect.contains("--solver ") && run.contains("--solver "));
        assert!(inspect.contains("--nu ") && inspect.contains("--method "));
        // Hidden, the refused flags still parse: the command names why they do nothing.
        let Command::Mesh { options, .. } = parse(&args("mesh --nu 0.3")).unwrap() else {
            panic!("mesh");
        };
        assert_eq!(options.overrides.nu, Some(0.3));
        let e = parse(&args("inspect --solver mumps"))
            .map(|_| ())
            .unwrap_err();
        assert!(e.contains("inspect solves nothing"), "{e}");
    }

    #[test]
    fn a_number_too_small_for_a_double_is_not_read_as_zero() {
        assert_eq!(number("1e-300"), Ok(1e-300));
        assert_eq!(number("0e-1000"), Ok(0.0));
        assert_eq!(number("-0.0"), Ok(0.0));
        assert!(number("1e-1000").is_err());
        assert!(number("0.0005e-999").is_err());
        assert!(number("abc").is_err());
        assert!(number("1e400").unwrap_err().contains("too large"));
        // A value that starts with a dash and no digit is still the flag's.
        assert_eq!(run("--nu -inf").0.overrides.nu, Some(f64::NEG_INFINITY));
        assert!(run("--young -nan").0.overrides.young.unwrap().is_nan());
        let e = parse(&args("--out -ksp_view")).unwrap_err();
        assert!(e.contains("a value is required for '--out <DIR>'"), "{e}");
        assert_eq!(number("-inf"), Ok(f64::NEG_INFINITY));
        let e = parse(&args("--lattice-size 1e-1000")).unwrap_err();
        assert!(
            e.contains("'1e-1000'") && e.contains("--lattice-size") && e.contains("too small"),
            "{e}"
        );
    }

    #[test]
    fn separates_own_flags_from_petsc_options() {
        let (o, petsc) =
            run("--method hlsm -ksp_type minres --layout=b -ksp_monitor --nu -0.3 -pc_type lu");
        assert_eq!(o.overrides.method, Some(MethodChoice::One(Kind::Hlsm)));
        assert_eq!(o.overrides.layout, Some(Layout::B));
        assert_eq!(o.overrides.nu, Some(-0.3));
        assert_eq!(petsc, args("-ksp_type minres -ksp_monitor -pc_type lu"));
    }

    #[test]
    fn negative_numbers_are_petsc_values_and_scenes_are_not() {
        let (_, petsc) = run("-mat_shift -1e-3");
        assert_eq!(petsc, args("-mat_shift -1e-3"));
        let (o, petsc) = run("-ksp_monitor cantilever");
        assert_eq!(o.scene, "cantilever");
        assert_eq!(petsc, args("-ksp_monitor"));
    }

    #[test]
    fn rejects_bad_flags_and_values_in_one_line() {
        for (bad, expect) in [
            ("--methd fem", "--methd"),
            ("--method xfem", "xfem"),
            ("--layout e", "'e'"),
            ("--lattice-size abc", "abc"),
            ("--plane cube", "cube"),
            ("--out", "--out"),
            ("beam extra", "extra"),
            ("--structure e", "'e'"),
            ("--seed -1", "-1"),
            ("--png x.png", "--png"),
            ("beam --scene plate_hole", "given twice"),
            (
                "mesh beam -ksp_type cg",
                "takes no PETSc options: -ksp_type",
            ),
            ("study nonsense", "nonsense"),
            ("beam mesh", "'mesh' must come first"),
        ] {
            let e = parse(&args(bad)).expect_err(bad);
            assert!(e.contains(expect), "{bad}: {e}");
            assert!(!e.contains('\n'), "{bad}: one line: {e}");
        }
        assert!(
            parse(&args("--methd fem"))
                .unwrap_err()
                .contains("--method"),
            "did you mean"
        );
        // A subcommand's tip never points at a flag it takes only to refuse it.
        let e = parse(&args("mesh beam --layout b")).unwrap_err();
        assert!(e.contains("'--layout'") && !e.contains("--young"), "{e}");
        let e = parse(&args("mesh beam --method fem")).unwrap_err();
        assert!(
            e.contains("'--method'") && !e.contains("-- --method"),
            "{e}"
        );
        assert!(parse(&args("--yung 5")).unwrap_err().contains("'--young'"));
    }

    #[test]
    fn help_version_and_the_study_list_are_printed() {
        // -V was taken for a PETSc option: the default beam was solved.
        for a in [
            "--help",
            "--version",
            "-h",
            "-V",
            "beam -V",
            "study --list",
            "mesh --help",
        ] {
            assert!(matches!(parse(&args(a)).unwrap(), Command::Print(_)), "{a}");
        }
        // Every one-letter flag clap knows is one of SHORT_FLAGS, and no other.
        fn shorts(c: &clap::Command, out: &mut Vec<String>) {
            let mut c = c.clone();
            c.build();
            for a in c.get_arguments() {
                out.extend(a.get_short().map(|s| format!("-{s}")));
            }
            c.get_subcommands().for_each(|s| shorts(s, out));
        }
        let mut found = Vec::new();
        shorts(&Cli::command(), &mut found);
        found.sort();
        found.dedup();
        let mut ours = SHORT_FLAGS.map(String::from).to_vec();
        ours.sort();
        assert_eq!(found, ours);
        let Command::Print(list) = parse(&args("study --list")).unwrap() else {
            panic!()
        };
        assert_eq!(list.lines().count(), STUDIES.len());
        // --list ran nothing and took the rest without a word.
        for a in [
            "study --list paper",
            "study --list --quick",
            "study --list --out d",
        ] {
            let e = parse(&args(a)).unwrap_err();
            assert!(e.contains("cannot be used with"), "{a}: {e}");
        }
        let e = parse(&args("study --list -ksp_rtol 1e-3")).unwrap_err();
        assert!(
            e.contains("study --list takes no PETSc options: -ksp_rtol"),
            "{e}"
        );
    }

    #[test]
    fn scenes_and_the_mesh_inspect_and_study_commands() {
        let (o, _) = run("meshes/x.toml --lattice-size 2");
        assert_eq!(o.scene, "meshes/x.toml");
        assert_eq!(o.overrides.lattice_size, Some(2.0));
        assert_eq!(run("").0.scene, "beam");
        let Command::Mesh { options, png } =
            parse(&args("mesh plate_hole --png p.png --structure a")).unwrap()
        else {
            panic!()
        };
        assert_eq!(options.scene, "plate_hole");
        assert_eq!(png, Some(PathBuf::from("p.png")));
        assert_eq!(options.overrides.structure, Some(Structure::A));
        let Command::Study {
            info, quick, out, ..
        } = parse(&args("study convergence --quick -ksp_rtol 1e-8")).unwrap()
        else {
            panic!()
        };
        assert_eq!((info.name, quick), ("convergence", true));
        assert_eq!(out, PathBuf::from("results/study/convergence"));
        let Command::Inspect { options } =
            parse(&args("inspect --method hlsm --layout c")).unwrap()
        else {
            panic!()
        };
        assert_eq!(options.overrides.layout, Some(Layout::C));
    }
}
