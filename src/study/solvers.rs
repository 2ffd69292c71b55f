//! `study solvers`: what each solver preset costs per method as the lattice grows (the
//! cantilever, about 1e3 to 1e6 particles), whether hlsm's CG + GAMG iterations stay flat
//! on four scenes, and hlsm's GAMG choices at about 1e5 particles: the DOF scaling, the
//! strength threshold, the smoother, the prolongator smoothing, graph squaring and the
//! near-null space.

use super::studies::sized;
use super::{Study, HLSM, METHODS};
use crate::error::Error;
use crate::io::chart::{Chart, Series};
use crate::io::summary::RunSummary;
use crate::names::Named;
use crate::presets::Solver;

/// Lattice sizes per scene for about 1e3, 1e4, 1e5 and 1e6 particles.
const SIZES: &[(&str, [f64; 4])] = &[
    ("cantilever", [0.83, 0.26, 0.083, 0.026]),
    ("beam", [0.66, 0.21, 0.066, 0.021]),
    ("plate_hole", [3.4, 1.08, 0.34, 0.108]),
    ("crack_plate", [3.46, 1.1, 0.35, 0.11]),
];

/// The presets compared, each up to the most DOFs it runs at: Jacobi's iterations,
/// MUMPS' memory and BoomerAMG's time (962 s for hlsm's 3.9e6 DOFs, 364 iterations)
/// grow too fast for the largest lattices here.
const PRESETS: &[(Solver, usize)] = &[
    (Solver::Gamg, usize::MAX),
    (Solver::Hypre, 2_500_000),
    (Solver::Ml, usize::MAX),
    (Solver::Mumps, 500_000),
    (Solver::Jacobi, 50_000),
];

/// PETSc options, each with its value if it takes one.
type Options = &'static [(&'static str, Option<&'static str>)];

/// hlsm's GAMG variants: a name and the PETSc options over the default.
const VARIANTS: &[(&str, Options)] = &[
    ("default", &[]),
    (
        "no DOF scaling",
        &[(crate::solve::scaling::NO_DOF_SCALING, None)],
    ),
    ("threshold 0", &[("-pc_gamg_threshold", Some("0"))]),
    ("threshold 0.05", &[("-pc_gamg_threshold", Some("0.05"))]),
    (
        "Chebyshev degree 3",
        &[("-mg_levels_ksp_max_it", Some("3"))],
    ),
    (
        "SOR smoother",
        &[
            ("-mg_levels_ksp_type", Some("richardson")),
            ("-mg_levels_pc_type", Some("sor")),
        ],
    ),
    (
        "unsmoothed aggregation",
        &[("-pc_gamg_agg_nsmooths", Some("0"))],
    ),
    ("no graph squaring", &[("-pc_gamg_square_graph", Some("0"))]),
    (
        "graph squaring on 2 levels",
        &[("-pc_gamg_square_graph", Some("2"))],
    ),
    (
        "rigid modes only",
        &[(crate::solve::nearnull::RIGID_ONLY, None)],
    ),
];

/// A preset's options as scoped options.
fn preset(solver: Solver) -> Vec<(&'static str, Option<&'static str>)> {
    solver
        .options()
        .chunks(2)
        .map(|p| (p[0], Some(p[1])))
        .collect()
}

fn sizes(scene: &str, quick: bool) -> Vec<f64> {
    let all = SIZES
        .iter()
        .find(|(n, _)| *n == scene)
        .map(|(_, s)| s.to_vec())
        .expect("a scene of the table");
    if quick {
        all[..2].to_vec()
    } else {
        all
    }
}

/// Runs the study.
pub fn solvers(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let span = if s.quick { "1e3 to 1e4" } else { "1e3 to 1e6" };
    s.say(&format!(
        "Wall time is the solve stage (constraints, preconditioner set-up and the Krylov \
         solve) on the slowest rank. Lattices of about {span} particles.\n"
    ));
    presets(s)?;
    flat(s)?;
    variants(s)
}

/// Every method with every preset on the cantilever.
fn presets(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let scene = "cantilever";
    let sizes = sizes(scene, s.quick);
    // runs[method][preset]: the summaries, smallest lattice first
    let mut runs = vec![vec![Vec::new(); PRESETS.len()]; METHODS.len()];
    let mut failed = Vec::new();
    for &h in &sizes {
        let prep = s.prepare(scene, &sized(h))?;
        let particles = prep.figures.particles;
        for (m, &method) in METHODS.iter().enumerate() {
            for (p, &(solver, most)) in PRESETS.iter().enumerate() {
                if particles * method.dofs_per_particle() > most {
                    continue;
                }
                match s.attempt(&prep, method, &preset(solver))? {
                    Ok(Some(r)) => runs[m][p].push(r),
                    Ok(None) => {}
                    Err(why) => failed.push(format!(
                        "- {} with {} at {} particles: {why}",
                        method.name(),
                        solver.name(),
                        particles
                    )),
                }
            }
        }
    }
    s.say("## Presets on the cantilever\n");
    let mut rows = Vec::new();
    let mut table = vec![
        "| method | preset | particles | DOFs | iterations | solve s | us per DOF |".to_string(),
        "|---|---|---|---|---|---|---|".to_string(),
    ];
    for (m, &method) in METHODS.iter().enumerate() {
        for axis in &AXES {
            let series = PRESETS
                .iter()
                .enumerate()
                .map(|(p, (solver, _))| {
                    Series::line(
                        solver.name(),
                        runs[m][p]
                            .iter()
                            .map(|r| (r.dofs as f64, (axis.of)(r)))
                            .collect(),
                    )
                })
                .collect();
            let chart = Chart {
                title: format!("{scene}, {}: {} against DOFs", method.name(), axis.label),
                x_label: "DOFs".into(),
                y_label: axis.label.into(),
                log_x: true,
                log_y: true,
                series,
            };
            s.chart(&format!("{scene}_{}_{}", method.name(), axis.file), &chart)?;
        }
        for (p, (solver, _)) in PRESETS.iter().enumerate() {
            for r in &runs[m][p] {
                table.push(format!(
                    "| {} | {} | {} | {} | {} | {:.3} | {:.2} |",
                    method.name(),
                    solver.name(),
                    r.particles,
                    r.dofs,
                    r.ksp.iterations,
                    r.timings_s.solve,
                    per_dof(r)
                ));
                rows.push(format!(
                    "{},{},{},{},{},{}",
                    method.name(),
                    solver.name(),
                    r.particles,
                    r.dofs,
                    r.ksp.iterations,
                    r.timings_s.solve
                ));
            }
        }
    }
    s.say(&table.join("\n"));
    s.say("");
    if !failed.is_empty() {
        s.say("Solves that failed (an error, not a result):\n");
        s.say(&failed.join("\n"));
        s.say("");
    }
    s.csv(
        "presets",
        "method,preset,particles,dofs,iterations,solve_s",
        &rows,
    )
}

/// hlsm's CG + GAMG iterations on four scenes from 1e3 to 1e6 particles, with and
/// without the DOF scaling.
fn flat(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let arms: [(&str, Options); 2] = [VARIANTS[0], VARIANTS[1]];
    let mut series = Vec::new();
    let mut rows = Vec::new();
    let mut table = vec![
        "| scene | variant | particles: iterations | largest / smallest | us per DOF at the largest |".to_string(),
        "|---|---|---|---|---|".to_string(),
    ];
    for (k, &(scene, _)) in SIZES.iter().enumerate() {
        let mut runs: Vec<Vec<RunSummary>> = vec![Vec::new(); arms.len()];
        for &h in &sizes(scene, s.quick) {
            let prep = s.prepare(scene, &sized(h))?;
            for (a, (_, options)) in arms.iter().enumerate() {
                match s.attempt(&prep, HLSM, options)? {
                    Ok(r) => runs[a].extend(r),
                    Err(why) => return Err(Error::Solve(why)),
                }
            }
        }
        for (a, (name, _)) in arms.iter().enumerate() {
            let rs = &runs[a];
            series.push(
                Series::line(
                    &format!("{scene}, {name}"),
                    rs.iter()
                        .map(|r| (r.particles as f64, r.ksp.iterations as f64))
                        .collect(),
                )
                .colored(k)
                .shaped(a),
            );
            let its: Vec<usize> = rs.iter().map(|r| r.ksp.iterations).collect();
            let (lo, hi) = (its.iter().min(), its.iter().max());
            let ratio = match (lo, hi) {
                (Some(&lo), Some(&hi)) if lo > 0 => format!("{:.2}", hi as f64 / lo as f64),
                _ => "-".into(),
            };
            table.push(format!(
                "| {scene} | {name} | {} | {ratio} | {} |",
                rs.iter()
                    .map(|r| format!("{}: {}", r.particles, r.ksp.iterations))
                    .collect::<Vec<_>>()
                    .join(", "),
                rs.last()
                    .map_or("-".into(), |r| format!("{:.2}", per_dof(r)))
            ));
            for r in rs {
                rows.push(format!(
                    "{scene},{name},{},{},{},{}",
                    r.particles, r.dofs, r.ksp.iterations, r.timings_s.solve
                ));
            }
        }
    }
    s.say("## hlsm: CG + GAMG iterations as the lattice grows\n");
    let chart = Chart {
        title: "hlsm, CG + GAMG: iterations against particles".into(),
        x_label: "particles".into(),
        y_label: "CG iterations".into(),
        log_x: true,
        log_y: true,
        series,
    };
    s.chart("hlsm_gamg_iterations", &chart)?;
    s.say(&table.join("\n"));
    s.say("");
    s.csv(
        "hlsm_gamg",
        "scene,variant,particles,dofs,iterations,solve_s",
        &rows,
    )
}

/// hlsm's GAMG variants at about 1e5 particles (1e4 in the quick version) on every scene.
fn variants(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let level = if s.quick { 1 } else { 2 };
    let scenes: Vec<&str> = SIZES.iter().map(|(n, _)| *n).collect();
    let mut cells = vec![vec![String::from("-"); scenes.len()]; VARIANTS.len()];
    let mut rows = Vec::new();
    let mut particles = Vec::new();
    for (c, &scene) in scenes.iter().enumerate() {
        let prep = s.prepare(scene, &sized(sizes(scene, false)[level]))?;
        particles.push(prep.figures.particles);
        for (v, (name, options)) in VARIANTS.iter().enumerate() {
            cells[v][c] = match s.attempt(&prep, HLSM, options)? {
                Ok(Some(r)) => {
                    rows.push(format!(
                        "{scene},{name},{},{},{}",
                        r.particles, r.ksp.iterations, r.timings_s.solve
                    ));
                    format!("{} / {:.2} s", r.ksp.iterations, r.timings_s.solve)
                }
                Ok(None) => "-".into(),
                Err(why) => format!("failed ({})", reason(&why)),
            };
        }
    }
    s.say("## hlsm: GAMG variants (iterations / solve s)\n");
    let head: Vec<String> = scenes
        .iter()
        .zip(&particles)
        .map(|(n, p)| format!("{n} ({p})"))
        .collect();
    let mut table = vec![
        format!("| variant | {} |", head.join(" | ")),
        format!("|---|{}", "---|".repeat(scenes.len())),
    ];
    for (v, (name, options)) in VARIANTS.iter().enumerate() {
        let opts: Vec<String> = options
            .iter()
            .map(|(o, val)| format!("`{o}{}`", val.map(|x| format!(" {x}")).unwrap_or_default()))
            .collect();
        let label = if opts.is_empty() {
            name.to_string()
        } else {
            format!("{name} ({})", opts.join(" "))
        };
        table.push(format!("| {label} | {} |", cells[v].join(" | ")));
    }
    s.say(&table.join("\n"));
    s.say("");
    s.csv(
        "hlsm_gamg_variants",
        "scene,variant,particles,iterations,solve_s",
        &rows,
    )
}

/// What a preset chart puts on its y axis: a label, a file suffix, the value.
struct Axis {
    label: &'static str,
    file: &'static str,
    of: fn(&RunSummary) -> f64,
}

const AXES: [Axis; 2] = [
    Axis {
        label: "iterations",
        file: "iterations",
        of: |r| r.ksp.iterations.max(1) as f64,
    },
    Axis {
        label: "solve wall time (s)",
        file: "time",
        of: |r| r.timings_s.solve,
    },
];

/// The PETSc reason in a diverged solve's message (`DIVERGED_PC_FAILED`), else the message.
fn reason(why: &str) -> &str {
    why.split([' ', ':'])
        .find(|w| w.starts_with("DIVERGED_"))
        .unwrap_or(why)
}

/// Solve-stage microseconds per DOF.
fn per_dof(r: &RunSummary) -> f64 {
    1e6 * r.timings_s.solve / r.dofs as f64
}
