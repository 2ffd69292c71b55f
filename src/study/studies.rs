//! The five studies.

use super::{Study, METHODS};
use crate::error::Error;
use crate::io::chart::{loglog_slope, pareto_front, Cell, Chart, Grid, Series};
use crate::io::summary::RunSummary;
use crate::lattice::generate::Structure;
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::Method;
use crate::names::Named;
use crate::probes::ProbeResult;
use crate::scenes::file::Overrides;

/// The scene with lattice size `size`.
pub(super) fn sized(size: f64) -> Overrides {
    Overrides {
        lattice_size: Some(size),
        ..Default::default()
    }
}

fn rel(value: f64, reference: f64) -> f64 {
    (value - reference).abs() / reference.abs()
}

fn headline(r: &RunSummary) -> f64 {
    r.headline.as_ref().map(|h| h.value).unwrap_or(f64::NAN)
}

fn probe<'r>(r: &'r RunSummary, name: &str) -> Option<&'r ProbeResult> {
    r.probes.iter().find(|p| p.name == name)
}

fn wall(r: &RunSummary) -> f64 {
    r.timings_s.assemble + r.timings_s.solve
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.3} %", 100.0 * x)
    } else {
        "-".into()
    }
}

/// Relative L2 difference of two probes sampled at the same points.
fn probe_difference(a: &ProbeResult, b: &ProbeResult) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (i, (x, y)) in b.x.iter().zip(&b.y).enumerate() {
        if let Some(j) = (0..a.x.len()).find(|&j| a.x[j] == *x && a.y[j] == *y) {
            num += (a.value[j] - b.value[i]).powi(2);
            den += b.value[i].powi(2);
        }
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        f64::NAN
    }
}

/// Distance along a probe line from its first sample.
fn along(p: &ProbeResult) -> Vec<f64> {
    p.x.iter()
        .zip(&p.y)
        .map(|(x, y)| ((x - p.x[0]).powi(2) + (y - p.y[0]).powi(2)).sqrt())
        .collect()
}

/// The paper's Figs. 5, 7, 9, 10, 12: probe lines of fem, lsm, hlsm on the same lattice
/// against the closed forms and a fem reference on a 10x finer lattice.
pub fn paper(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let refine = if s.quick { 2.0 } else { 10.0 };
    let cases = [
        ("beam", 1.0, vec![("uy_axis", "Fig. 5", "uy (m)")]),
        ("plate_hole", 2.0, vec![("sxx_x0", "Fig. 7", "sxx (Pa)")]),
        (
            "brazilian_disc",
            2.0,
            vec![
                ("sxx_x0", "Fig. 9", "sxx (Pa)"),
                ("ux_y0", "Fig. 10", "ux (m)"),
            ],
        ),
        ("crack_plate", 2.0, vec![("opening", "Fig. 12", "uy (m)")]),
    ];
    let mut table = vec![
        "| scene | headline | method | value | error vs closed form | error vs fine fem |"
            .to_string(),
        "|---|---|---|---|---|---|".to_string(),
    ];
    let mut rows = Vec::new();
    let lattices = if s.quick {
        "at twice their default lattice size (the quick version)"
    } else {
        "at their default lattices"
    };
    s.say(&format!(
        "The paper's problems {lattices} (structure c), each method on the same lattice, with fem on a \
         lattice {refine}x finer as the high-resolution reference.\n"
    ));
    for (scene, size, probes) in cases {
        let size = if s.quick { size * 2.0 } else { size };
        let runs = s.solve_all(scene, &sized(size), &METHODS)?;
        let fine = s.solve_all(scene, &sized(size / refine), &[Method::Fem])?;
        if !s.root() {
            continue;
        }
        let fine = &fine[0];
        for &(name, fig, unit) in &probes {
            probe_figure(s, scene, (name, fig, unit), &runs, fine, refine)?;
        }
        headline_rows(scene, &runs, fine, refine, &mut table, &mut rows);
    }
    s.say("## Headline values\n");
    s.say(&table.join("\n"));
    s.csv(
        "headlines",
        "scene,headline,method,value,error_vs_closed_form,error_vs_fine_fem",
        &rows,
    )?;
    Ok(())
}

/// One paper figure: a probe line of every method, the fine fem and the closed form,
/// charted, with its errors in the report.
fn probe_figure(
    s: &mut Study<'_, '_>,
    scene: &str,
    (name, fig, unit): (&str, &str, &str),
    runs: &[RunSummary],
    fine: &RunSummary,
    refine: f64,
) -> Result<(), Error> {
    let line = |r: &RunSummary| {
        probe(r, name).map(|p| along(p).into_iter().zip(p.value.iter().copied()).collect())
    };
    let mut series: Vec<Series> = runs
        .iter()
        .map(|r| Series::line(&r.method, line(r).unwrap_or_default()))
        .collect();
    series.push(Series::line(
        &format!("fem, {refine}x finer"),
        line(fine).unwrap_or_default(),
    ));
    if let Some(p) = probe(&runs[0], name) {
        let exact: Vec<(f64, f64)> = along(p)
            .into_iter()
            .zip(&p.reference)
            .filter_map(|(d, r)| r.map(|r| (d, r)))
            .collect();
        if !exact.is_empty() {
            series.push(Series::line("closed form", exact));
        }
        let errors: Vec<String> = runs
            .iter()
            .map(|r| {
                let p = probe(r, name).expect("same probes");
                format!(
                    "{} {} vs fine fem {}",
                    r.method,
                    pct(p.rel_l2_error.unwrap_or(f64::NAN)),
                    pct(probe_difference(p, probe(fine, name).expect("same probes")))
                )
            })
            .collect();
        s.say(&format!("**{scene} {name}** ({fig}), relative L2 error along the line vs the closed form / vs fine fem: {}.\n", errors.join("; ")));
    }
    let chart = Chart {
        title: format!("{scene}: {name} ({fig})"),
        x_label: "distance along the probe line (m)".into(),
        y_label: unit.to_string(),
        log_x: false,
        log_y: false,
        series,
    };
    s.chart(&format!("{scene}_{name}"), &chart)
}

/// The headline rows of one scene: the report table's and the CSV's.
fn headline_rows(
    scene: &str,
    runs: &[RunSummary],
    fine: &RunSummary,
    refine: f64,
    table: &mut Vec<String>,
    rows: &mut Vec<String>,
) {
    for r in runs {
        let Some(h) = &r.headline else { continue };
        let vs_fine = rel(h.value, headline(fine));
        table.push(format!(
            "| {scene} | {} | {} | {:.5e} | {} | {} |",
            h.name,
            r.method,
            h.value,
            pct(h.rel_error.abs()),
            pct(vs_fine)
        ));
        rows.push(format!(
            "{scene},\"{}\",{},{:e},{:e},{:e}",
            h.name,
            r.method,
            h.value,
            h.rel_error.abs(),
            vs_fine
        ));
    }
    if let Some(h) = &fine.headline {
        table.push(format!(
            "| {scene} | {} | fem {refine}x finer | {:.5e} | {} | - |",
            h.name,
            h.value,
            pct(h.rel_error.abs())
        ));
    }
}

/// Fig. 13 and more: beam and cantilever at a sequence of lattice sizes for every method.
pub fn convergence(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let sizes: Vec<f64> = if s.quick {
        vec![1.0, 0.5, 0.25]
    } else {
        vec![1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125, 0.02]
    };
    s.say(&format!(
        "Lattice sizes {sizes:?}. Cantilever: relative L2 displacement error over the body against the exact \
         solution. Beam: relative error of uy(30,0) against fem on the finest lattice (which is then left out).\n"
    ));
    let mut rows = Vec::new();
    for scene in ["cantilever", "beam"] {
        let runs = sweep(s, scene, &sizes)?;
        if s.root() {
            rows.extend(convergence_report(s, scene, runs)?);
        }
    }
    s.csv(
        "convergence",
        "scene,method,mean_bond_length,particles,dofs,error,wall_s",
        &rows,
    )?;
    Ok(())
}

/// Every method at every lattice size: `runs[method][size]` (on rank 0).
fn sweep(s: &mut Study<'_, '_>, scene: &str, sizes: &[f64]) -> Result<Vec<Vec<RunSummary>>, Error> {
    let mut runs: Vec<Vec<RunSummary>> = vec![Vec::new(); METHODS.len()];
    for &h in sizes {
        for (k, r) in s
            .solve_all(scene, &sized(h), &METHODS)?
            .into_iter()
            .enumerate()
        {
            runs[k].push(r);
        }
    }
    Ok(runs)
}

/// One scene's convergence: the error charts, the fitted rates in the report, the CSV
/// rows. The beam's error is against fem on the finest lattice, which is then left out.
fn convergence_report(
    s: &mut Study<'_, '_>,
    scene: &str,
    mut runs: Vec<Vec<RunSummary>>,
) -> Result<Vec<String>, Error> {
    let reference = runs[0].last().map(headline).unwrap_or(f64::NAN);
    let error = |r: &RunSummary| {
        if scene == "cantilever" {
            r.body_l2_error.unwrap_or(f64::NAN)
        } else {
            rel(headline(r), reference)
        }
    };
    if scene == "beam" {
        runs.iter_mut().for_each(|rs| drop(rs.pop()));
    }
    let size_of = |r: &RunSummary| r.mean_bond_length;
    let dofs_of = |r: &RunSummary| r.dofs as f64;
    let rate_h = error_chart(
        s,
        scene,
        &runs,
        &error,
        (&size_of, "mean bond length (m)", "vs_size"),
    )?;
    let rate_d = error_chart(s, scene, &runs, &error, (&dofs_of, "DOFs", "vs_dofs"))?;
    error_chart(
        s,
        scene,
        &runs,
        &error,
        (&wall, "wall time, assembly + solve (s)", "vs_time"),
    )?;
    let mut lines = vec![
        "| method | rate in bond length | rate in DOFs |".to_string(),
        "|---|---|---|".to_string(),
    ];
    let mut rows = Vec::new();
    let f = |r: Option<f64>| r.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into());
    for (k, rs) in runs.iter().enumerate() {
        lines.push(format!(
            "| {} | {} | {} |",
            rs[0].method,
            f(rate_h[k]),
            f(rate_d[k])
        ));
        for r in rs {
            rows.push(format!(
                "{scene},{},{:e},{},{},{:e},{}",
                r.method,
                r.mean_bond_length,
                r.particles,
                r.dofs,
                error(r),
                wall(r)
            ));
        }
    }
    s.say(&format!(
        "## {scene}: fitted rates (least squares, log-log)\n\n{}\n",
        lines.join("\n")
    ));
    Ok(rows)
}

/// What a convergence chart puts on its x axis: the value, its label, the file suffix.
type Axis<'a> = (&'a dyn Fn(&RunSummary) -> f64, &'a str, &'a str);

/// One convergence chart: each method's error against `axis`; returns the fitted
/// log-log rates per method.
fn error_chart(
    s: &mut Study<'_, '_>,
    scene: &str,
    runs: &[Vec<RunSummary>],
    error: &dyn Fn(&RunSummary) -> f64,
    (x, label, file): Axis<'_>,
) -> Result<Vec<Option<f64>>, Error> {
    let mut series = Vec::new();
    let mut rates = Vec::new();
    for rs in runs {
        let pts: Vec<(f64, f64)> = rs.iter().map(|r| (x(r), error(r))).collect();
        rates.push(loglog_slope(&pts));
        series.push(Series::line(&rs[0].method, pts));
    }
    let chart = Chart {
        title: format!("{scene}: error against {label}"),
        x_label: label.to_string(),
        y_label: "relative error".into(),
        log_x: true,
        log_y: true,
        series,
    };
    s.chart(&format!("{scene}_{file}"), &chart)?;
    Ok(rates)
}

/// Fig. 15: lattice structures a-d on crack_plate, several seeds each.
pub fn lattices(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let seeds: Vec<u64> = if s.quick {
        vec![1, 2]
    } else {
        vec![1, 2, 3, 4, 5, 6]
    };
    let size = if s.quick { 4.0 } else { 2.0 };
    s.say(&format!(
        "crack_plate at lattice size {size}, disturbance 0.2 of the size for b and d, seeds {seeds:?} (a and c are \
         deterministic: one run). Error: relative L2 error of the crack opening against Griffith.\n"
    ));
    let (errors, rows) = structure_errors(s, size, &seeds)?;
    if s.root() {
        structure_report(s, &errors)?;
    }
    s.csv("lattices", "structure,method,seed,opening_error", &rows)
}

/// The lattice structures of Fig. 14 with their names in charts.
const STRUCTURES: [(Structure, &str); 4] = [
    (Structure::A, "a: Delaunay"),
    (Structure::B, "b: a disturbed"),
    (Structure::C, "c: regular"),
    (Structure::D, "d: c disturbed"),
];

/// Errors per method, per structure, per seed.
type Errors = Vec<Vec<Vec<f64>>>;

/// The crack-opening error of every method on every structure and seed:
/// `errors[method][structure]`, and the CSV rows.
fn structure_errors(
    s: &mut Study<'_, '_>,
    size: f64,
    seeds: &[u64],
) -> Result<(Errors, Vec<String>), Error> {
    let mut errors = vec![vec![Vec::new(); STRUCTURES.len()]; METHODS.len()];
    let mut rows = Vec::new();
    for (k, &(st, _)) in STRUCTURES.iter().enumerate() {
        let n = if st.disturbed() { seeds.len() } else { 1 };
        for &seed in &seeds[..n] {
            let o = Overrides {
                lattice_size: Some(size),
                structure: Some(st),
                seed: st.disturbed().then_some(seed),
                ..Default::default()
            };
            for (m, r) in s
                .solve_all("crack_plate", &o, &METHODS)?
                .into_iter()
                .enumerate()
            {
                let e = probe(&r, "opening")
                    .and_then(|p| p.rel_l2_error)
                    .unwrap_or(f64::NAN);
                rows.push(format!("{st},{},{seed},{e:e}", r.method));
                errors[m][k].push(e);
            }
        }
    }
    Ok((errors, rows))
}

/// Mean and spread (standard deviation) of a sample.
fn mean_and_spread(v: &[f64]) -> (f64, f64) {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    (mean, sd)
}

/// The mean errors as a grid (methods against structures) and the table with spreads.
fn structure_report(s: &mut Study<'_, '_>, errors: &[Vec<Vec<f64>>]) -> Result<(), Error> {
    let grid = Grid {
        title: "crack_plate: mean opening error per lattice structure".into(),
        rows: METHODS.iter().map(|m| m.name().to_string()).collect(),
        columns: STRUCTURES.iter().map(|(_, n)| n.to_string()).collect(),
        column_label: "lattice structure (paper Fig. 14)".into(),
        value_label: "relative L2 error of the opening, mean over seeds".into(),
        cells: errors
            .iter()
            .map(|per| {
                per.iter()
                    .map(|v| Cell::Value(mean_and_spread(v).0))
                    .collect()
            })
            .collect(),
        format: |v| format!("{:.2}%", 100.0 * v),
    };
    s.grid("structures", &grid)?;
    let mut table = vec![
        "| structure | fem mean (spread) | lsm mean (spread) | hlsm mean (spread) |".to_string(),
        "|---|---|---|---|".to_string(),
    ];
    for (k, (st, _)) in STRUCTURES.iter().enumerate() {
        let cells: Vec<String> = errors
            .iter()
            .map(|per| {
                let (mean, sd) = mean_and_spread(&per[k]);
                format!("{} ({})", pct(mean), pct(sd))
            })
            .collect();
        table.push(format!("| {st} | {} |", cells.join(" | ")));
    }
    s.say(&format!(
        "Mean and spread (standard deviation over seeds) of the opening error:\n\n{}\n",
        table.join("\n")
    ));
    Ok(())
}

/// Fig. 17: sub-spring layouts a-d on beam and crack_plate, with the spurious modes.
pub fn layouts(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let layouts = [Layout::A, Layout::B, Layout::C, Layout::D];
    let (beam_size, crack_size) = if s.quick { (2.0, 4.0) } else { (1.0, 2.0) };
    let tri = crate::geom::Triangle::new([[0.1, 0.0], [1.3, 0.2], [0.4, 0.9]]);
    let mat = crate::methods::material::Material {
        e: 1.0,
        nu: 0.2,
        plane: crate::methods::material::Plane::Stress,
    };
    let mut table = vec![
        "| layout | zero modes of one triangle | spurious (beyond 3 rigid + 2 dependence) | beam uy(30,0) error | crack opening L2 error | beam iterations | crack iterations |".to_string(),
        "|---|---|---|---|---|---|---|".to_string(),
    ];
    let mut beam_pts = Vec::new();
    let mut crack_pts = Vec::new();
    let mut rows = Vec::new();
    let refine = if s.quick { 2.0 } else { 10.0 };
    let beam_reference = s
        .solve_all("beam", &sized(beam_size / refine), &[Method::Fem])?
        .first()
        .map(headline)
        .unwrap_or(f64::NAN);
    s.options.allow_spurious_modes = true;
    for (k, &layout) in layouts.iter().enumerate() {
        let method = Method::Hlsm(SubSprings { layout, count: 2 });
        let k_tri = crate::methods::Model::new(method, mat, 3.0).triangle_matrix(&tri, [true; 3]);
        let zeros = crate::solve::dense::zero_eigenvalues(&k_tri);
        let beam = s.solve_all("beam", &sized(beam_size), &[method])?;
        let crack = s.solve_all("crack_plate", &sized(crack_size), &[method])?;
        if let (Some(b), Some(c)) = (beam.first(), crack.first()) {
            let be = rel(headline(b), beam_reference);
            let ce = probe(c, "opening")
                .and_then(|p| p.rel_l2_error)
                .unwrap_or(f64::NAN);
            beam_pts.push((k as f64, be));
            crack_pts.push((k as f64, ce));
            table.push(format!(
                "| {} | {zeros} | {} | {} | {} | {} | {} |",
                layout.name(),
                zeros.saturating_sub(5),
                pct(be),
                pct(ce),
                b.ksp.iterations,
                c.ksp.iterations
            ));
            rows.push(format!(
                "{},{zeros},{be:e},{ce:e},{},{}",
                layout.name(),
                b.ksp.iterations,
                c.ksp.iterations
            ));
        }
    }
    s.say(&format!(
        "hlsm with 2 sub springs per piece, layouts of Table 1; beam at lattice size {beam_size} (error of \
         uy(30,0) against fem on a lattice {refine}x finer), crack_plate at {crack_size} (opening against Griffith). \
         Zero modes counted on one irregular triangle's 12 x 12 matrix.\n\n{}\n",
        table.join("\n")
    ));
    let chart = Chart {
        title: "hlsm: error per sub-spring layout".into(),
        x_label: "layout (0 a, 1 b, 2 c, 3 d)".into(),
        y_label: "relative error".into(),
        log_x: false,
        log_y: true,
        series: vec![
            Series::line("beam uy(30,0)", beam_pts),
            Series::line("crack_plate opening (L2)", crack_pts),
        ],
    };
    // Its own data beside the table (both were layouts.csv, the table over the chart's).
    s.chart("layout_errors", &chart)?;
    s.csv(
        "layouts",
        "layout,zero_modes,beam_error,crack_error,beam_iterations,crack_iterations",
        &rows,
    )
}

/// The headline chart: error against wall time for every elastic scene, with Pareto fronts.
pub fn speed_accuracy(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let scenes: [(&str, Vec<f64>); 5] = if s.quick {
        [
            ("beam", vec![2.0, 1.0]),
            ("plate_hole", vec![8.0, 4.0]),
            ("brazilian_disc", vec![8.0, 4.0]),
            ("crack_plate", vec![8.0, 4.0]),
            ("cantilever", vec![2.0, 1.0]),
        ]
    } else {
        [
            ("beam", vec![2.0, 1.25, 1.0, 0.5, 0.25, 0.125, 0.0625]),
            ("plate_hole", vec![8.0, 4.0, 2.0, 1.0, 0.5]),
            ("brazilian_disc", vec![8.0, 4.0, 2.0, 1.0, 0.5]),
            ("crack_plate", vec![8.0, 4.0, 2.0, 1.0, 0.5]),
            ("cantilever", vec![2.0, 1.0, 0.5, 0.25, 0.125, 0.0625]),
        ]
    };
    s.say(
        "Error: cantilever, relative L2 displacement error over the body against the exact solution; the others, \
         relative error of the headline value against fem on a lattice half the finest size of the sweep. Wall \
         time: assembly + solve from the run's stage timings (slowest rank).\n",
    );
    let mut rows = Vec::new();
    let mut beam_runs: Vec<RunSummary> = Vec::new();
    let mut beam_reference = f64::NAN;
    for (scene, sizes) in &scenes {
        let reference = if *scene == "cantilever" {
            f64::NAN
        } else {
            s.solve_all(scene, &sized(sizes[sizes.len() - 1] / 2.0), &[Method::Fem])?
                .first()
                .map(headline)
                .unwrap_or(f64::NAN)
        };
        let mut by_method: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 3];
        for &h in sizes {
            for (m, r) in s
                .solve_all(scene, &sized(h), &METHODS)?
                .into_iter()
                .enumerate()
            {
                let e = if *scene == "cantilever" {
                    r.body_l2_error.unwrap_or(f64::NAN)
                } else {
                    rel(headline(&r), reference)
                };
                rows.push(format!(
                    "{scene},{},{h},{},{},{e:e},{:e}",
                    r.method,
                    r.particles,
                    r.dofs,
                    wall(&r)
                ));
                by_method[m].push((wall(&r), e));
                if *scene == "beam" {
                    beam_runs.push(r);
                }
            }
        }
        if *scene == "beam" {
            beam_reference = reference;
        }
        if !s.root() {
            continue;
        }
        speed_accuracy_chart(s, scene, &by_method)?;
    }
    if s.root() {
        paper_claim(s, &beam_runs, &scenes[0].1, beam_reference);
    }
    s.csv(
        "speed_accuracy",
        "scene,method,lattice_size,particles,dofs,error,wall_s",
        &rows,
    )
}

/// One scene's error against wall time per method, with each method's Pareto front, and
/// the cheapest method at 10 %, 1 % and 0.1 % in the report.
fn speed_accuracy_chart(
    s: &mut Study<'_, '_>,
    scene: &str,
    by_method: &[Vec<(f64, f64)>],
) -> Result<(), Error> {
    let mut series = Vec::new();
    for (m, method) in METHODS.iter().enumerate() {
        let method = method.name();
        series.push(
            Series::markers(
                &format!("{method} (line: Pareto front)"),
                by_method[m].clone(),
            )
            .colored(m),
        );
        series.push(
            Series::line(method, pareto_front(&by_method[m]))
                .colored(m)
                .unlabelled(),
        );
    }
    let chart = Chart {
        title: format!("{scene}: error against wall time"),
        x_label: "wall time, assembly + solve (s)".into(),
        y_label: "relative error".into(),
        log_x: true,
        log_y: true,
        series,
    };
    s.chart(&format!("{scene}_speed_accuracy"), &chart)?;
    let cheapest = |target: f64| {
        let best = (0..by_method.len())
            .filter_map(|m| {
                by_method[m]
                    .iter()
                    .filter(|(_, e)| *e <= target)
                    .map(|(t, _)| *t)
                    .min_by(f64::total_cmp)
                    .map(|t| (m, t))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((m, t)) => format!("{} ({t:.3} s)", METHODS[m].name()),
            None => "none reached it".into(),
        }
    };
    s.say(&format!(
        "**{scene}**: cheapest at 10 % error: {}; at 1 %: {}; at 0.1 %: {}.\n",
        cheapest(0.1),
        cheapest(0.01),
        cheapest(0.001)
    ));
    Ok(())
}

/// The paper's claim 6.1: hlsm at lattice size 2 against lsm at 1.25 and 1.0 on the beam.
fn paper_claim(s: &mut Study<'_, '_>, beam_runs: &[RunSummary], sizes: &[f64], reference: f64) {
    let find = |method: &str, size: f64| {
        let i = sizes.iter().position(|&h| h == size)?;
        beam_runs.iter().filter(|r| r.method == method).nth(i)
    };
    let mut claim = String::from("## The paper's claim (6.1)\n\n");
    let hlsm = find("hlsm", 2.0);
    let lsm: Vec<(f64, &RunSummary)> = [1.25, 1.0]
        .into_iter()
        .filter_map(|size| Some((size, find("lsm", size)?)))
        .collect();
    let mut verdict = Vec::new();
    if let (Some(h), false) = (hlsm, lsm.is_empty()) {
        let sizes: Vec<String> = lsm.iter().map(|(size, _)| format!("{size} m")).collect();
        claim += &format!(
            "hlsm at lattice size 2 m against lsm at {} on the beam (error of uy(30,0) against fine fem):\n\n| run | DOFs | error |\n|---|---|---|\n",
            sizes.join(" and ")
        );
        let eh = rel(headline(h), reference);
        claim += &format!("| hlsm, size 2 | {} | {} |\n", h.dofs, pct(eh));
        for (size, l) in lsm {
            let el = rel(headline(l), reference);
            claim += &format!("| lsm, size {size} | {} | {} |\n", l.dofs, pct(el));
            verdict.push(format!(
                "against lsm at {size}: hlsm is {} accurate ({} vs {}) with {} DOFs ({} vs {})",
                if eh <= el { "as or more" } else { "less" },
                pct(eh),
                pct(el),
                if h.dofs < l.dofs { "fewer" } else { "more" },
                h.dofs,
                l.dofs
            ));
        }
    }
    if verdict.is_empty() {
        claim += "hlsm at lattice size 2 m against lsm at 1.25 m and 1 m on the beam: this version of the study does not run these sizes.\n";
    } else {
        claim += &format!("\nVerdict: {}.\n", verdict.join("; "));
    }
    s.say(&claim);
}
