//! The command line: hlsm-par's own `--flags`, with PETSc's `-options` mixed in.

use crate::methods::hlsm::Layout;
use crate::methods::material::Plane;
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

/// What the user asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Methods, in order.
    pub methods: Vec<MethodChoice>,
    /// hlsm sub-spring layout.
    pub layout: Layout,
    /// hlsm sub springs per piece.
    pub subsprings: usize,
    /// Target bond length.
    pub lattice_size: f64,
    /// Plane stress or strain.
    pub plane: Plane,
    /// Poisson's ratio.
    pub nu: f64,
    /// Young's modulus (Pa).
    pub young: f64,
    /// Output folder.
    pub out: PathBuf,
    /// JSON summary path (default `OUT/SCENE_summary.json`).
    pub json: Option<PathBuf>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            methods: vec![MethodChoice::Fem, MethodChoice::Lsm, MethodChoice::Hlsm],
            layout: Layout::D,
            subsprings: 2,
            lattice_size: 1.0,
            plane: Plane::Stress,
            nu: 0.2,
            young: 1e9,
            out: PathBuf::from("results"),
            json: None,
        }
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
    /// Print the help text.
    Help,
}

/// The `--help` text.
pub const HELP: &str = "\
hlsm-par: 2D elasticity with lattice spring models (linear DLSM, high-order LSM) and CST
finite elements, assembled and solved with PETSc across MPI ranks.

usage: mpirun -n RANKS hlsm-par [OPTIONS] [PETSC OPTIONS]

With no options it solves the built-in scene, the paper's beam (60 x 6 m, E = 1 GPa,
2 kN at the top midpoint), with fem, lsm and hlsm and prints one table.

hlsm-par options (two dashes):
  --method fem|lsm|hlsm|all  method to run (default all)
  --layout a|b|c|d           hlsm sub-spring layout, Table 1 (default d)
  --subsprings N             hlsm sub springs per bond piece, N >= 1 (default 2)
  --lattice-size L           target bond length in m (default 1)
  --plane stress|strain      plane stress or plane strain (default stress)
  --nu V                     Poisson's ratio, -1 < V < 0.5 (default 0.2)
  --young E                  Young's modulus in Pa, E > 0 (default 1e9)
  --out DIR                  folder for the HDF5/XDMF results (default results)
  --json FILE                JSON summary (default DIR/beam_summary.json)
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

/// Parses `args` (program name first).
pub fn parse(args: &[String]) -> Result<Command, String> {
    let mut options = Options::default();
    let mut petsc_args = vec![args.first().cloned().unwrap_or_else(|| "hlsm-par".into())];
    let mut rest = args.iter().skip(1).peekable();
    while let Some(arg) = rest.next() {
        if let Some(long) = arg.strip_prefix("--") {
            let (name, inline) = match long.split_once('=') {
                Some((n, v)) => (n, Some(v)),
                None => (long, None),
            };
            let flag = format!("--{name}");
            match name {
                "help" => return Ok(Command::Help),
                "method" => {
                    options.methods = match value(&flag, inline, &mut rest)? {
                        "fem" => vec![MethodChoice::Fem],
                        "lsm" => vec![MethodChoice::Lsm],
                        "hlsm" => vec![MethodChoice::Hlsm],
                        "all" => Options::default().methods,
                        v => return Err(format!("--method {v}: expected fem, lsm, hlsm or all")),
                    }
                }
                "layout" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.layout = Layout::parse(v)
                        .ok_or_else(|| format!("--layout {v}: expected a, b, c or d"))?;
                }
                "subsprings" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.subsprings = v
                        .parse::<usize>()
                        .ok()
                        .filter(|&n| (1..=64).contains(&n))
                        .ok_or_else(|| {
                            format!("--subsprings {v}: expected a whole number from 1 to 64")
                        })?;
                }
                "lattice-size" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.lattice_size = number(&flag, v)?;
                    if options.lattice_size <= 0.0 {
                        return Err(format!("--lattice-size {v}: must be > 0"));
                    }
                }
                "plane" => {
                    options.plane = match value(&flag, inline, &mut rest)? {
                        "stress" => Plane::Stress,
                        "strain" => Plane::Strain,
                        v => return Err(format!("--plane {v}: expected stress or strain")),
                    }
                }
                "nu" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.nu = number(&flag, v)?;
                    if !(options.nu > -1.0 && options.nu < 0.5) {
                        return Err(format!("--nu {v}: Poisson's ratio must lie in (-1, 0.5)"));
                    }
                }
                "young" => {
                    let v = value(&flag, inline, &mut rest)?;
                    options.young = number(&flag, v)?;
                    if options.young <= 0.0 {
                        return Err(format!("--young {v}: Young's modulus must be > 0"));
                    }
                }
                "out" => options.out = PathBuf::from(value(&flag, inline, &mut rest)?),
                "json" => options.json = Some(PathBuf::from(value(&flag, inline, &mut rest)?)),
                _ => return Err(format!("unknown option {flag} (see --help)")),
            }
        } else if arg.starts_with('-') && arg.len() > 1 {
            petsc_args.push(arg.clone());
            if let Some(v) = rest.next_if(|v| looks_like_value(v)) {
                petsc_args.push(v.clone());
            }
        } else {
            return Err(format!("unexpected argument {arg} (see --help)"));
        }
    }
    Ok(Command::Run {
        options,
        petsc_args,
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
        assert_eq!(options.methods, vec![MethodChoice::Hlsm]);
        assert_eq!(options.layout, Layout::B);
        assert_eq!(options.nu, 0.3);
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
            "stray",
        ] {
            assert!(parse(&args(bad)).is_err(), "{bad}");
        }
        assert_eq!(parse(&args("--help")).unwrap(), Command::Help);
    }
}
