//! The command line: hlsm-par's own `--flags`, with PETSc's `-options` mixed in.

use crate::lattice::generate::Structure;
use crate::methods::hlsm::Layout;
use crate::methods::material::Plane;
use crate::scenes::file::Overrides;
use std::path::PathBuf;

/// Which methods to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodChoice {
    /// CST finite elements.
    Fem,
    /// Linear DLSM.
    Lsm,
    /// High-order LSM.
    Hlsm,
}

/// What the user asked for; `None` leaves the choice to the scene file's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Scene: a shipped name or a `.toml` path.
    pub scene: String,
    /// Methods, in order.
    pub methods: Option<Vec<MethodChoice>>,
    /// hlsm sub-spring layout.
    pub layout: Option<Layout>,
    /// hlsm sub springs per piece.
    pub subsprings: Option<usize>,
    /// Lattice and material values over the scene's.
    pub overrides: Overrides,
    /// Output folder.
    pub out: PathBuf,
    /// JSON summary path (default `OUT/SCENE_summary.json`).
    pub json: Option<PathBuf>,
    /// Time a second assembly into the same nonzero pattern.
    pub reassemble: bool,
    /// Run hlsm layouts with spurious zero-energy modes anyway.
    pub allow_spurious_modes: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            scene: crate::scenes::DEFAULT.to_string(),
            methods: None,
            layout: None,
            subsprings: None,
            overrides: Overrides::default(),
            out: PathBuf::from("results"),
            json: None,
            reassemble: false,
            allow_spurious_modes: false,
        }
    }
}

/// All three methods.
pub const ALL_METHODS: [MethodChoice; 3] =
    [MethodChoice::Fem, MethodChoice::Lsm, MethodChoice::Hlsm];

/// Parses `fem`, `lsm`, `hlsm` or `all`.
pub fn parse_methods(v: &str) -> Option<Vec<MethodChoice>> {
    match v {
        "fem" => Some(vec![MethodChoice::Fem]),
        "lsm" => Some(vec![MethodChoice::Lsm]),
        "hlsm" => Some(vec![MethodChoice::Hlsm]),
        "all" => Some(ALL_METHODS.to_vec()),
        _ => None,
    }
}

/// A parsed command line.
#[derive(Clone, Debug, PartialEq)]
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
        /// Study name.
        name: String,
        /// Output folder (default `results/study/NAME`).
        out: PathBuf,
        /// The small version.
        quick: bool,
        /// Program name and PETSc options.
        petsc_args: Vec<String>,
    },
    /// Print the help text.
    Help,
}

/// The `--help` text.
pub const HELP: &str = "\
hlsm-par: 2D elasticity with lattice spring models (linear DLSM, high-order LSM) and CST
finite elements, assembled and solved with PETSc across MPI ranks.

usage: mpirun -n RANKS hlsm-par [SCENE] [OPTIONS] [PETSC OPTIONS]
       mpirun -n RANKS hlsm-par mesh [SCENE] [--png FILE] [--json FILE] [LATTICE OPTIONS]
       mpirun -n RANKS hlsm-par study NAME [--out DIR] [--quick] [PETSC OPTIONS]
       hlsm-par inspect [SCENE] [--method M] [--layout L] [--json FILE] [LATTICE OPTIONS]

SCENE is a shipped scene (beam, plate_hole, brazilian_disc, crack_plate, fracture_3pb,
cantilever) or a scene file (.toml); default beam, the paper's beam (60 x 6 m, E = 1 GPa,
2 kN at the top midpoint), solved with fem, lsm and hlsm into one table. 'mesh' builds
the lattice only, prints its quality and draws it. 'study' runs a verification study
(paper, convergence, lattices, layouts, speed-accuracy, stability) into DIR (default
results/study/NAME): report.md, CSV data and PNG/SVG charts; --quick is the small version.
'inspect' reports the spectra of the triangle matrices per shape and of the assembled,
constrained system: spurious zero-energy modes, negative eigenvalues, condition.

hlsm-par options (two dashes; the scene file's values are the defaults):
  --scene NAME|FILE          the scene (same as the positional SCENE)
  --method fem|lsm|hlsm|all  method to run (default all)
  --layout a|b|c|d           hlsm sub-spring layout, Table 1 (default d)
  --subsprings N             hlsm sub springs per bond piece, 1 to 64 (default 2)
  --lattice-size L           target bond length
  --structure a|b|c|d        lattice structure: a Delaunay, b a disturbed, c regular,
                             d c disturbed (paper Fig. 14)
  --disturbance F            largest random move of b, d as a fraction of the size, [0, 0.5)
  --seed N                   seed of the random moves
  --plane stress|strain      plane stress or plane strain
  --nu V                     Poisson's ratio, -1 < V < 0.5
  --young E                  Young's modulus, E > 0
  --out DIR                  folder for the results (default results)
  --json FILE                JSON summary (default DIR/SCENE_summary.json)
  --allow-spurious-modes     run hlsm layouts a, c (or 1 sub spring) despite their spurious
                             zero-energy modes (refused otherwise)
  --reassemble               time a second assembly into the same nonzero pattern
                             (what fracture does), reported as timings_s.reassemble
  --png FILE                 with 'mesh': draw particles, bonds, supports and loads
  --help                     this text

PETSc options (one dash) go to PETSc's options database, as do PETSC_OPTIONS and
-options_file FILE. The default solver is -ksp_type cg -pc_type gamg -ksp_rtol 1e-10;
for example:
  -ksp_type minres -pc_type jacobi       another Krylov method and preconditioner
  -pc_type lu -pc_factor_mat_solver_type mumps   a direct solve
  -ksp_monitor -ksp_view                 watch and describe the solver
  -log_view                              time per stage: mesh, partition, assemble, solve, output
Options PETSc did not use are reported as warnings at the end of the run.

Exit codes: 0 success, 1 solve or runtime failure, 2 bad input.";

fn value<'a>(
    flag: &str,
    inline: Option<&'a str>,
    rest: &mut impl Iterator<Item = &'a String>,
) -> Result<&'a str, String> {
    match inline {
        Some(v) => Ok(v),
        None => rest
            .next()
            .map(|s| s.as_str())
            .ok_or_else(|| format!("{flag} needs a value (see --help)")),
    }
}

fn number(flag: &str, v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("{flag} {v}: not a number"))
}

fn looks_like_value(s: &str) -> bool {
    !s.starts_with('-') || s.parse::<f64>().is_ok()
}

fn parse_study<'a>(
    rest: &mut std::iter::Peekable<impl Iterator<Item = &'a String>>,
    mut petsc_args: Vec<String>,
) -> Result<Command, String> {
    let name = rest
        .next_if(|a| !a.starts_with('-'))
        .cloned()
        .ok_or_else(|| format!("study needs a name: {}", crate::study::NAMES.join(", ")))?;
    if !crate::study::NAMES.contains(&name.as_str()) {
        return Err(format!(
            "study {name}: expected one of {}",
            crate::study::NAMES.join(", ")
        ));
    }
    let mut out = PathBuf::from("results/study").join(&name);
    let mut quick = false;
    while let Some(arg) = rest.next() {
        match arg.as_str() {
            "--help" => return Ok(Command::Help),
            "--quick" => quick = true,
            "--out" => out = PathBuf::from(value("--out", None, rest)?),
            a if a.starts_with("--out=") => out = PathBuf::from(&a[6..]),
            a if a.starts_with("--") => {
                return Err(format!("unknown option {a} for study (see --help)"))
            }
            a if a.starts_with('-') && a.len() > 1 => {
                petsc_args.push(a.to_string());
                if let Some(v) = rest.next_if(|v| looks_like_value(v)) {
                    petsc_args.push(v.clone());
                }
            }
            a => return Err(format!("unexpected argument {a} (see --help)")),
        }
    }
    Ok(Command::Study {
        name,
        out,
        quick,
        petsc_args,
    })
}

/// Parses `args` (program name first).
pub fn parse(args: &[String]) -> Result<Command, String> {
    let mut options = Options::default();
    let mut petsc_args = vec![args.first().cloned().unwrap_or_else(|| "hlsm-par".into())];
    let mut rest = args.iter().skip(1).peekable();
    if rest.peek().is_some_and(|a| a.as_str() == "study") {
        rest.next();
        return parse_study(&mut rest, petsc_args);
    }
    let inspect = rest.next_if(|a| a.as_str() == "inspect").is_some();
    let mesh = !inspect && rest.next_if(|a| a.as_str() == "mesh").is_some();
    let no_petsc = mesh || inspect;
    let mut png = None;
    let mut scene_given = false;
    while let Some(arg) = rest.next() {
        if let Some(long) = arg.strip_prefix("--") {
            let (name, inline) = match long.split_once('=') {
                Some((n, v)) => (n, Some(v)),
                None => (long, None),
            };
            let flag = format!("--{name}");
            let o = &mut options.overrides;
            match name {
                "help" => return Ok(Command::Help),
                "scene" => {
                    options.scene = value(&flag, inline, &mut rest)?.to_string();
                    scene_given = true;
                }
                "method" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.methods =
                        Some(parse_methods(v).ok_or_else(|| {
                            format!("--method {v}: expected fem, lsm, hlsm or all")
                        })?);
                }
                "layout" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.layout = Some(
                        Layout::parse(v)
                            .ok_or_else(|| format!("--layout {v}: expected a, b, c or d"))?,
                    );
                }
                "structure" => {
                    let v = value(&flag, inline, &mut rest)?;
                    o.structure = Some(
                        Structure::parse(v)
                            .ok_or_else(|| format!("--structure {v}: expected a, b, c or d"))?,
                    );
                }
                "subsprings" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.subsprings = Some(
                        v.parse::<usize>()
                            .ok()
                            .filter(|&n| (1..=64).contains(&n))
                            .ok_or_else(|| {
                                format!("--subsprings {v}: expected a whole number from 1 to 64")
                            })?,
                    );
                }
                "seed" => {
                    let v = value(&flag, inline, &mut rest)?;
                    o.seed = Some(
                        v.parse()
                            .map_err(|_| format!("--seed {v}: expected a whole number >= 0"))?,
                    );
                }
                "lattice-size" => {
                    let v = value(&flag, inline, &mut rest)?;
                    let x = number(&flag, v)?;
                    if x <= 0.0 {
                        return Err(format!("--lattice-size {v}: must be > 0"));
                    }
                    o.lattice_size = Some(x);
                }
                "disturbance" => {
                    let v = value(&flag, inline, &mut rest)?;
                    let x = number(&flag, v)?;
                    if !(0.0..0.5).contains(&x) {
                        return Err(format!("--disturbance {v}: must lie in [0, 0.5)"));
                    }
                    o.disturbance = Some(x);
                }
                "plane" => {
                    o.plane = Some(match value(&flag, inline, &mut rest)? {
                        "stress" => Plane::Stress,
                        "strain" => Plane::Strain,
                        v => return Err(format!("--plane {v}: expected stress or strain")),
                    })
                }
                "nu" => {
                    let v = value(&flag, inline, &mut rest)?;
                    let x = number(&flag, v)?;
                    if !(x > -1.0 && x < 0.5) {
                        return Err(format!("--nu {v}: Poisson's ratio must lie in (-1, 0.5)"));
                    }
                    o.nu = Some(x);
                }
                "young" => {
                    let v = value(&flag, inline, &mut rest)?;
                    let x = number(&flag, v)?;
                    if x <= 0.0 {
                        return Err(format!("--young {v}: Young's modulus must be > 0"));
                    }
                    o.young = Some(x);
                }
                "out" => options.out = PathBuf::from(value(&flag, inline, &mut rest)?),
                "json" => options.json = Some(PathBuf::from(value(&flag, inline, &mut rest)?)),
                "reassemble" => options.reassemble = true,
                "allow-spurious-modes" => options.allow_spurious_modes = true,
                "png" if mesh => png = Some(PathBuf::from(value(&flag, inline, &mut rest)?)),
                _ => return Err(format!("unknown option {flag} (see --help)")),
            }
        } else if arg.starts_with('-') && arg.len() > 1 && !no_petsc {
            petsc_args.push(arg.clone());
            if let Some(v) = rest.next_if(|v| looks_like_value(v)) {
                petsc_args.push(v.clone());
            }
        } else if !scene_given && !arg.starts_with('-') {
            options.scene = arg.clone();
            scene_given = true;
        } else {
            return Err(format!("unexpected argument {arg} (see --help)"));
        }
    }
    Ok(if inspect {
        Command::Inspect { options }
    } else if mesh {
        Command::Mesh { options, png }
    } else {
        Command::Run {
            options,
            petsc_args,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        std::iter::once("hlsm-par")
            .chain(s.split_whitespace())
            .map(String::from)
            .collect()
    }

    #[test]
    fn separates_own_flags_from_petsc_options() {
        let c = parse(&args(
            "--method hlsm -ksp_type minres --layout=b -ksp_monitor --nu 0.3 -pc_type lu",
        ))
        .unwrap();
        let Command::Run {
            options,
            petsc_args,
        } = c
        else {
            panic!()
        };
        assert_eq!(options.methods, Some(vec![MethodChoice::Hlsm]));
        assert_eq!(options.layout, Some(Layout::B));
        assert_eq!(options.overrides.nu, Some(0.3));
        assert_eq!(options.scene, "beam");
        assert_eq!(
            petsc_args,
            args("-ksp_type minres -ksp_monitor -pc_type lu")
        );
    }

    #[test]
    fn negative_numbers_are_petsc_values() {
        let Command::Run { petsc_args, .. } = parse(&args("-mat_shift -1e-3")).unwrap() else {
            panic!()
        };
        assert_eq!(petsc_args, args("-mat_shift -1e-3"));
    }

    #[test]
    fn rejects_bad_flags_and_values() {
        for bad in [
            "--methd fem",
            "--method xfem",
            "--layout e",
            "--subsprings 0",
            "--lattice-size -1",
            "--lattice-size abc",
            "--nu 0.5",
            "--nu -1",
            "--young 0",
            "--young -5",
            "--plane cube",
            "--out",
            "beam extra",
            "--structure e",
            "--disturbance 0.5",
            "--seed -1",
            "--png x.png",
        ] {
            assert!(parse(&args(bad)).is_err(), "{bad}");
        }
        assert_eq!(parse(&args("--help")).unwrap(), Command::Help);
    }

    #[test]
    fn scenes_and_the_mesh_command() {
        let Command::Run { options, .. } = parse(&args("meshes/x.toml --lattice-size 2")).unwrap()
        else {
            panic!()
        };
        assert_eq!(options.scene, "meshes/x.toml");
        assert_eq!(options.overrides.lattice_size, Some(2.0));
        let Command::Mesh { options, png } =
            parse(&args("mesh plate_hole --png p.png --structure a")).unwrap()
        else {
            panic!()
        };
        assert_eq!(options.scene, "plate_hole");
        assert_eq!(png, Some(PathBuf::from("p.png")));
        assert_eq!(options.overrides.structure, Some(Structure::A));
        assert!(parse(&args("mesh beam -ksp_type cg")).is_err());
        let Command::Study { name, quick, .. } = parse(&args("study convergence --quick")).unwrap()
        else {
            panic!()
        };
        assert_eq!((name.as_str(), quick), ("convergence", true));
        assert!(parse(&args("study nonsense")).is_err());
        let Command::Inspect { options } =
            parse(&args("inspect --method hlsm --layout c")).unwrap()
        else {
            panic!()
        };
        assert_eq!(options.layout, Some(Layout::C));
    }
}
