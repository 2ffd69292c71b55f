//! Where methods and solvers stop working: Poisson's ratio up to 0.49 with four solvers,
//! disturbed lattices, and the sub-spring layouts.

use super::{Study, METHODS};
use crate::error::Error;
use crate::io::chart::{Cell, Chart, Grid, Series};
use crate::io::summary::RunSummary;
use crate::lattice::generate::Structure;
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::material::Plane;
use crate::methods::Method;
use crate::names::Named;
use crate::scenes::file::Overrides;

/// PETSc options, `(name, value)`.
type Options = &'static [(&'static str, &'static str)];

/// The solvers compared, as PETSc options.
const SOLVERS: [(&str, Options); 4] = [
    ("CG+GAMG", &[("-ksp_type", "cg")]),
    ("MINRES+GAMG", &[("-ksp_type", "minres")]),
    (
        "GMRES+GAMG",
        &[("-ksp_type", "gmres"), ("-ksp_gmres_restart", "200")],
    ),
    (
        "MUMPS",
        &[
            ("-ksp_type", "preonly"),
            ("-pc_type", "lu"),
            ("-pc_factor_mat_solver_type", "mumps"),
        ],
    ),
];

/// A solve that may fail, under `options`: the summary, or none with the reason.
fn attempt(
    s: &mut Study<'_, '_>,
    prep: &crate::session::Prepared,
    method: Method,
    options: &[(&str, &str)],
) -> Result<(Option<RunSummary>, String), Error> {
    let scoped: Vec<(&str, Option<&str>)> = options.iter().map(|&(o, v)| (o, Some(v))).collect();
    Ok(match s.attempt(prep, method, &scoped)? {
        Ok(r) => (r, String::new()),
        Err(why) => (None, why),
    })
}

fn error_of(scene: &str, r: &RunSummary) -> f64 {
    if scene == "cantilever" {
        r.body_l2_error.unwrap_or(f64::NAN)
    } else {
        r.probes
            .iter()
            .find(|p| p.name == "sxx_x0")
            .and_then(|p| p.rel_l2_error)
            .unwrap_or(f64::NAN)
    }
}

/// How one run of the Poisson's ratio sweep ended.
enum Outcome {
    /// Converged: the error against the exact solution and the iterations.
    Converged { error: f64, iterations: usize },
    /// Did not converge, with PETSc's reason.
    Failed(String),
}

/// The methods x solvers, in the grid's row order.
fn runs() -> Vec<(Method, &'static str, Options)> {
    METHODS
        .iter()
        .flat_map(|&m| SOLVERS.iter().map(move |&(name, opts)| (m, name, opts)))
        .collect()
}

/// PETSc's reason, short: `DIVERGED_INDEFINITE_MAT` -> `indefinite mat`.
fn short_reason(message: &str) -> String {
    let reason = message.split(": ").last().unwrap_or("");
    reason
        .trim_start_matches("DIVERGED_")
        .split(' ')
        .next()
        .unwrap_or("")
        .to_lowercase()
        .replace('_', " ")
        .replace("its", "iteration limit")
}

/// Every method with every solver at every nu: `[run][nu]`.
fn nu_sweep(
    s: &mut Study<'_, '_>,
    scene: &str,
    size: f64,
    plane: Plane,
    nus: &[f64],
) -> Result<Vec<Vec<Outcome>>, Error> {
    let runs = runs();
    let mut out: Vec<Vec<Outcome>> = runs.iter().map(|_| Vec::new()).collect();
    for &nu in nus {
        let o = Overrides {
            lattice_size: Some(size),
            nu: Some(nu),
            plane: Some(plane),
            ..Default::default()
        };
        let prep = s.prepare(scene, &o)?;
        for (k, (method, _, opts)) in runs.iter().enumerate() {
            let (r, why) = attempt(s, &prep, *method, opts)?;
            out[k].push(match r {
                Some(r) => Outcome::Converged {
                    error: error_of(scene, &r),
                    iterations: r.ksp.iterations,
                },
                None => Outcome::Failed(short_reason(&why)),
            });
        }
    }
    Ok(out)
}

/// The sweep's CSV rows: `scene,plane,nu,run,converged,iterations,error,reason`.
fn sweep_rows(scene: &str, plane: Plane, nus: &[f64], sweep: &[Vec<Outcome>]) -> Vec<String> {
    let mut rows = Vec::new();
    for ((method, name, _), outcomes) in runs().iter().zip(sweep) {
        for (nu, o) in nus.iter().zip(outcomes) {
            let run = format!("{} {name}", method.name());
            rows.push(match o {
                Outcome::Converged { error, iterations } => {
                    format!("{scene},{plane},{nu},{run},1,{iterations},{error:e},")
                }
                Outcome::Failed(why) => format!("{scene},{plane},{nu},{run},0,,,{why}"),
            });
        }
    }
    rows
}

/// The sweep's charts: the map (a grid of method x solver against nu, coloured by the
/// error where the solve converged), the error with MUMPS and the iterations.
fn sweep_charts(
    s: &mut Study<'_, '_>,
    scene: &str,
    plane: Plane,
    nus: &[f64],
    sweep: &[Vec<Outcome>],
) -> Result<(), Error> {
    let tag = format!("{scene}_{plane}");
    s.grid(&format!("{tag}_map"), &sweep_map(scene, plane, nus, sweep))?;
    // Colour: the method; shape: the solver.
    let series = |solver: usize, value: fn(&Outcome) -> Option<f64>| -> Vec<Series> {
        (0..METHODS.len())
            .map(|m| {
                let k = m * SOLVERS.len() + solver;
                let pts = nus
                    .iter()
                    .zip(&sweep[k])
                    .filter_map(|(&nu, o)| value(o).map(|v| (nu, v)))
                    .collect();
                Series::line(&format!("{} {}", METHODS[m].name(), SOLVERS[solver].0), pts)
                    .colored(m)
                    .shaped(solver)
            })
            .collect()
    };
    let error = |o: &Outcome| match o {
        Outcome::Converged { error, .. } => Some(*error),
        Outcome::Failed(_) => None,
    };
    let iterations = |o: &Outcome| match o {
        Outcome::Converged { iterations, .. } => Some(*iterations as f64),
        Outcome::Failed(_) => None,
    };
    let err = Chart {
        title: format!("{scene}, plane {plane}: error (MUMPS)"),
        x_label: "Poisson's ratio nu".into(),
        y_label: "relative error".into(),
        log_x: false,
        log_y: true,
        series: series(3, error),
    };
    s.chart(&format!("{tag}_error"), &err)?;
    let its = Chart {
        title: format!("{scene}, plane {plane}: iterations (CG+GAMG and GMRES+GAMG)"),
        x_label: "Poisson's ratio nu".into(),
        y_label: "Krylov iterations".into(),
        log_x: false,
        log_y: true,
        series: series(0, iterations)
            .into_iter()
            .chain(series(2, iterations))
            .collect(),
    };
    s.chart(&format!("{tag}_iterations"), &its)
}

/// The sweep as a grid: method x solver against nu, coloured by the error where the
/// solve converged, PETSc's reason where it did not.
fn sweep_map(scene: &str, plane: Plane, nus: &[f64], sweep: &[Vec<Outcome>]) -> Grid {
    let what = if scene == "cantilever" {
        "relative L2 displacement error"
    } else {
        "relative L2 error of sxx on x = 0"
    };
    Grid {
        title: format!("{scene}, plane {plane}: {what} where the solve converged"),
        rows: runs()
            .iter()
            .map(|(m, name, _)| format!("{} {name}", m.name()))
            .collect(),
        columns: nus.iter().map(|nu| format!("{nu}")).collect(),
        column_label: "Poisson's ratio nu".into(),
        value_label: what.into(),
        cells: sweep
            .iter()
            .map(|row| {
                row.iter()
                    .map(|o| match o {
                        Outcome::Converged { error, .. } => Cell::Value(*error),
                        Outcome::Failed(why) => Cell::Failed(why.clone()),
                    })
                    .collect()
            })
            .collect(),
        format: |v| format!("{:.2}%", 100.0 * v),
    }
}

/// The stability study.
pub fn stability(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let nus: Vec<f64> = if s.quick {
        vec![0.2, 0.45]
    } else {
        vec![0.0, 0.1, 0.2, 0.25, 0.3, 0.33, 0.35, 0.4, 0.45, 0.49]
    };
    let scenes: [(&str, f64); 2] = if s.quick {
        [("cantilever", 2.0), ("plate_hole", 8.0)]
    } else {
        [("cantilever", 1.0), ("plate_hole", 4.0)]
    };
    let max_it = s
        .session_petsc()
        .scoped_options(&[("-ksp_max_it", Some("2000"))])?;
    s.options.solver_guard = false;
    s.say(&format!(
        "## Poisson's ratio and solvers\n\nnu in {nus:?}, plane stress and plane strain, each method with {} (at most 2000 \
         iterations, the solver guards off to see the raw behaviour). Error: cantilever, relative L2 displacement \
         error over the body against the exact solution; plate_hole, relative L2 error of sxx on x = 0 against Kirsch. \
         ks < 0 above nu = 1/3 (stress) and 1/4 (strain).\n",
        SOLVERS.map(|s| s.0).join(", ")
    ));
    let mut rows = Vec::new();
    for (scene, size) in scenes {
        for plane in [Plane::Stress, Plane::Strain] {
            let sweep = nu_sweep(s, scene, size, plane, &nus)?;
            rows.extend(sweep_rows(scene, plane, &nus, &sweep));
            sweep_charts(s, scene, plane, &nus, &sweep)?;
        }
    }
    drop(max_it);
    s.options.solver_guard = true;
    s.csv(
        "nu_solvers",
        "scene,plane,nu,run,converged,iterations,error,reason",
        &rows,
    )?;
    disturbance(s)?;
    layouts(s)
}

fn disturbance(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let amps: Vec<f64> = if s.quick {
        vec![0.0, 0.3]
    } else {
        vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.45]
    };
    let size = if s.quick { 2.0 } else { 1.0 };
    s.say(&format!(
        "## Disturbed lattices\n\ncantilever at lattice size {size}, structures b and d with particles moved by up to \
         {amps:?} of the size (seed 1), default solver. Error: relative L2 displacement error over the body.\n"
    ));
    let mut err: Vec<Series> = Vec::new();
    let mut its: Vec<Series> = Vec::new();
    let mut rows = Vec::new();
    for st in [Structure::B, Structure::D] {
        let mut e = vec![Vec::new(); 3];
        let mut k = vec![Vec::new(); 3];
        for &a in &amps {
            let o = Overrides {
                lattice_size: Some(size),
                structure: Some(st),
                disturbance: Some(a),
                seed: Some(1),
                ..Default::default()
            };
            for (m, r) in s
                .solve_all("cantilever", &o, &METHODS)?
                .into_iter()
                .enumerate()
            {
                let x = r.body_l2_error.unwrap_or(f64::NAN);
                e[m].push((a, x));
                k[m].push((a, r.ksp.iterations as f64));
                rows.push(format!(
                    "{},{a},{},{},{x:e},{}",
                    if st == Structure::B { "b" } else { "d" },
                    r.method,
                    r.ksp.iterations,
                    r.mesh.min_angle_deg
                ));
            }
        }
        let sname = if st == Structure::B { "b" } else { "d" };
        for m in 0..3 {
            let name = format!("{} on {sname}", METHODS[m].name());
            err.push(Series::line(&name, e[m].clone()));
            its.push(Series::line(&name, k[m].clone()));
        }
    }
    let chart = |title: &str, y: &str, log_y: bool, series: Vec<Series>| Chart {
        title: title.into(),
        x_label: "largest move / lattice size".into(),
        y_label: y.into(),
        log_x: false,
        log_y,
        series,
    };
    s.chart(
        "disturbance_error",
        &chart(
            "cantilever: error against disturbance",
            "relative L2 error",
            true,
            err,
        ),
    )?;
    s.chart(
        "disturbance_iterations",
        &chart(
            "cantilever: iterations against disturbance",
            "CG+GAMG iterations",
            false,
            its,
        ),
    )?;
    s.csv(
        "disturbance",
        "structure,disturbance,method,iterations,error,min_angle_deg",
        &rows,
    )
}

fn layouts(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let cases: [(&str, f64); 2] = if s.quick {
        [("crack_plate", 8.0), ("beam", 2.0)]
    } else {
        [("crack_plate", 5.0), ("beam", 1.0)]
    };
    s.options.allow_spurious_modes = true;
    let mut table = vec![
        "| scene | layout | spurious per triangle (worst shape) | spurious assembled | CG+GAMG | iterations | error |".to_string(),
        "|---|---|---|---|---|---|---|".to_string(),
    ];
    let mut rows = Vec::new();
    for (scene, size) in cases {
        let prep = s.prepare_whole(
            scene,
            &Overrides {
                lattice_size: Some(size),
                ..Default::default()
            },
        )?;
        for layout in [Layout::A, Layout::B, Layout::C, Layout::D] {
            let method = Method::Hlsm(SubSprings { layout, count: 2 });
            let inspection = crate::inspect::inspect(&prep.scene, method);
            let (r, why) = attempt(s, &prep, method, &[])?;
            let assembled = inspection
                .spurious_modes
                .assembled
                .map(|v| v.to_string())
                .unwrap_or_else(|| "-".into());
            let (status, its, e) = match &r {
                Some(r) => {
                    let e = r
                        .headline
                        .as_ref()
                        .map(|h| h.rel_error.abs())
                        .unwrap_or(f64::NAN);
                    (
                        "converged".to_string(),
                        r.ksp.iterations.to_string(),
                        format!("{:.3} %", 100.0 * e),
                    )
                }
                None => (
                    format!("failed: {}", why.split(": ").last().unwrap_or("")),
                    "-".into(),
                    "-".into(),
                ),
            };
            table.push(format!(
                "| {scene} | {} | {} | {assembled} | {status} | {its} | {e} |",
                layout.name(),
                inspection.spurious_modes.per_triangle
            ));
            rows.push(format!(
                "{scene},{},{},{assembled},{}",
                layout.name(),
                inspection.spurious_modes.per_triangle,
                status.replace(',', ";")
            ));
        }
    }
    s.options.allow_spurious_modes = false;
    s.say(&format!(
        "## Sub-spring layouts\n\nhlsm with 2 sub springs; spurious modes beyond rigid motion and the 2 dependence \
         vectors, per triangle (the worst of the lattice's triangle shapes: with layouts a and c the half \
         cells of a regular lattice's cut rows have one more than the generic triangle the `layouts` study counts on) and in the \
         assembled system with supports and pins eliminated (dense spectrum); \
         headline error (crack_plate: opening at the centre against Griffith; beam: uy(30,0) against \
         Euler-Bernoulli; the `layouts` study compares the beam with fine fem).\n\n{}\n",
        table.join("\n")
    ));
    s.csv(
        "layouts",
        "scene,layout,spurious_per_triangle,spurious_assembled,status",
        &rows,
    )
}
