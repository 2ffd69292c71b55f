//! `study target-error`: how well `--target-error` estimates and chooses. One sequence
//! per scene and method, run past every diagnosis to the smallest target or the
//! particle limit, is replayed for each target E with the run's own stop rule
//! ([`crate::target::decide`]): the level it would stop at, its cost, and its true error.

use super::{Study, METHODS};
use crate::error::Error;
use crate::io::chart::{Chart, Series};
use crate::methods::Method;
use crate::scenes::{self, file::Overrides};
use crate::target::summary::{LevelSummary, Sequence, TargetSummary};
use crate::target::{self, Decision, TargetOptions};

/// The targets replayed.
const TARGETS: [f64; 3] = [0.1, 0.01, 0.001];

/// Runs `methods` on `scene` from `size` to the smallest target or `limit` particles;
/// the summary on rank 0.
fn sequence(
    s: &mut Study<'_, '_>,
    scene: &str,
    methods: &[Method],
    size: f64,
    limit: usize,
) -> Result<Option<TargetSummary>, Error> {
    let source = scenes::open(scene).map_err(Error::Input)?;
    let overrides = Overrides {
        lattice_size: Some(size),
        max_particles: Some(limit),
        ..Default::default()
    };
    let options = TargetOptions {
        error: TARGETS[2],
        probe: None,
        anyway: true,
        ratio: target::DEFAULT_RATIO,
        auto: false,
    };
    let session = s.session();
    let plan = target::plan(session, &source, &overrides, methods.to_vec(), &options)?;
    let summary = target::solve(session, plan, &source, None, &s.options)?;
    if let Some(t) = &summary {
        for q in &t.sequences {
            s.count(format!(
                "study target-error: {scene} {}, {} levels to {} particles",
                q.method,
                q.levels.len(),
                q.levels.last().map_or(0, |l| l.particles)
            ));
        }
    }
    Ok(summary)
}

/// Where a sequence stops for target `e`: the level and whether it reached `e`
/// (`None`: it ran out of levels).
fn stop_for(levels: &[LevelSummary], e: f64) -> Option<(usize, Decision)> {
    levels
        .iter()
        .enumerate()
        .map(|(k, l)| (k, target::decide(l, e)))
        .find(|(_, d)| *d != Decision::GoOn)
}

/// The study.
pub fn target_error(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let (limit, fine) = if s.quick {
        (12_000, 0.7)
    } else {
        (400_000, 0.125)
    };
    s.say(&format!(
        "`--target-error` replayed for E = 10 %, 1 %, 0.1 %: one sequence per scene and method, lattice size \
         divided by sqrt(2) per level up to {limit} particles, with the run's stop rule applied per E. The \
         cantilever's true error is against its exact solution; crack_plate's against fem at lattice size \
         {fine} (finer than every level; its own error, judging by the fem sequence, is a few 0.1 %, so true \
         errors below that are not resolved); the beam is the quantity that does not converge.\n"
    ));
    let mut rows = Vec::new();
    if let Some(t) = sequence(s, "cantilever", &METHODS, 2.0, limit)? {
        rows.extend(scene_report(s, &t, Truth::ClosedForm)?);
    }
    let prep = s.prepare(
        "crack_plate",
        &Overrides {
            lattice_size: Some(fine),
            ..Default::default()
        },
    )?;
    let reference = s
        .solve(&prep, Method::Fem)?
        .and_then(|r| r.headline.map(|h| h.value));
    drop(prep);
    if let Some(r) = reference {
        s.say(&format!(
            "crack_plate reference: fem at lattice size {fine}, opening_centre = {r:.6e}.\n"
        ));
    }
    if let Some(t) = sequence(s, "crack_plate", &METHODS, 2.0, limit)? {
        let truth = reference.map_or(Truth::Unknown, Truth::Fine);
        rows.extend(scene_report(s, &t, truth)?);
    }
    if let Some(t) = sequence(s, "beam", &[Method::Fem], 1.0, limit / 4)? {
        rows.extend(scene_report(s, &t, Truth::Unknown)?);
        beam_report(s, &t)?;
    }
    s.csv(
        "target_error",
        "scene,method,level,mean_bond_length,particles,value,observed_order,estimated_error,untrusted_estimate,true_error,wall_s",
        &rows,
    )
}

/// What a scene's true error is measured against.
#[derive(Clone, Copy)]
enum Truth {
    /// The probe's closed form.
    ClosedForm,
    /// A fine fem value.
    Fine(f64),
    /// Nothing (the beam's closed form is Euler-Bernoulli, not the 2D answer).
    Unknown,
}

/// A level's true error.
fn true_error(l: &LevelSummary, truth: Truth) -> Option<f64> {
    match truth {
        Truth::ClosedForm => l.true_error,
        Truth::Fine(r) => Some((l.value - r).abs() / r.abs()),
        Truth::Unknown => None,
    }
}

/// One scene: the chart of estimated against true error, the table per target, the CSV
/// rows (rank 0).
fn scene_report(
    s: &mut Study<'_, '_>,
    t: &TargetSummary,
    truth: Truth,
) -> Result<Vec<String>, Error> {
    let opt = |v: Option<f64>| v.map(|x| format!("{x:e}")).unwrap_or_default();
    let mut series = Vec::new();
    let mut rows = Vec::new();
    for (k, q) in t.sequences.iter().enumerate() {
        let pts = |f: &dyn Fn(&LevelSummary) -> Option<f64>| -> Vec<(f64, f64)> {
            q.levels
                .iter()
                .filter_map(|l| f(l).filter(|v| *v > 0.0).map(|v| (l.mean_bond_length, v)))
                .collect()
        };
        series.push(
            Series::line(
                &format!("{} true", q.method),
                pts(&|l| true_error(l, truth)),
            )
            .colored(k),
        );
        series.push(
            Series::markers(
                &format!("{} estimate", q.method),
                pts(&|l| l.estimated_error),
            )
            .colored(k),
        );
        let untrusted = pts(&|l| l.untrusted_estimate);
        if !untrusted.is_empty() {
            series.push(
                Series::markers(&format!("{} untrusted estimate", q.method), untrusted)
                    .colored(k)
                    .shaped(3),
            );
        }
        for (j, l) in q.levels.iter().enumerate() {
            rows.push(format!(
                "{},{},{j},{:e},{},{:e},{},{},{},{},{}",
                t.scene,
                q.method,
                l.mean_bond_length,
                l.particles,
                l.value,
                opt(l.observed_order),
                opt(l.estimated_error),
                opt(l.untrusted_estimate),
                opt(true_error(l, truth)),
                l.wall_s
            ));
        }
    }
    s.chart(
        &format!("{}_target_error", t.scene),
        &Chart {
            title: format!(
                "{}: true (lines), estimated (squares), untrusted (diamonds) error of {}",
                t.scene, t.probe
            ),
            x_label: "mean bond length".into(),
            y_label: "relative error".into(),
            log_x: true,
            log_y: true,
            series,
        },
    )?;
    s.say(&target_table(t, truth));
    s.say(&sequence_lines(t, truth));
    Ok(rows)
}

/// Per method, the whole sequence: its cost against its last level, and how far its
/// trusted estimates were from the true error.
fn sequence_lines(t: &TargetSummary, truth: Truth) -> String {
    let mut lines = vec![format!(
        "Whole sequences on {} (to the smallest target or the particle limit):\n",
        t.scene
    )];
    for q in &t.sequences {
        let ratios: Vec<f64> = q
            .levels
            .iter()
            .filter_map(|l| Some(l.estimated_error? / true_error(l, truth)?))
            .collect();
        let range = match ratios.iter().copied().reduce(f64::min) {
            Some(lo) => format!(
                "trusted estimate / true error {lo:.2}-{:.2} over {} levels",
                ratios.iter().copied().fold(lo, f64::max),
                ratios.len()
            ),
            None => "no trusted estimate with a true error".into(),
        };
        lines.push(format!(
            "- {}: {} levels to {} particles, cost {:.2}x the last level; {range}",
            q.method,
            q.levels.len(),
            q.levels.last().map_or(0, |l| l.particles),
            q.cost_ratio
        ));
    }
    lines.push(String::new());
    lines.join("\n")
}

/// Per target and method: where the run stops, at what cost and true error; the
/// cheapest method that reached the target.
fn target_table(t: &TargetSummary, truth: Truth) -> String {
    let mut lines = vec![
        format!("## {}: {} per target\n", t.scene, t.probe),
        "| E | method | outcome | level | h | particles | sequence s | cost ratio | true error |"
            .into(),
        "|---|---|---|---|---|---|---|---|---|".into(),
    ];
    for e in TARGETS {
        let mut best: Option<(f64, &str)> = None;
        for q in &t.sequences {
            lines.push(target_row(q, e, truth, &mut best));
        }
        lines.push(format!(
            "| {} | **cheapest** | {} | | | | | | |",
            pct(e),
            best.map_or("none reached it".to_string(), |b| format!(
                "{} ({:.3} s)",
                b.1, b.0
            ))
        ));
    }
    lines.push(String::new());
    lines.join("\n")
}

fn pct(e: f64) -> String {
    format!("{:.3} %", 100.0 * e)
}

fn target_row<'q>(
    q: &'q Sequence,
    e: f64,
    truth: Truth,
    best: &mut Option<(f64, &'q str)>,
) -> String {
    let Some((k, decision)) = stop_for(&q.levels, e) else {
        return format!(
            "| {} | {} | not reached within the particle limit | | | | | | |",
            pct(e),
            q.method
        );
    };
    let l = &q.levels[k];
    let wall: f64 = q.levels[..=k].iter().map(|l| l.wall_s).sum();
    let outcome = match decision {
        Decision::Reached => {
            if best.is_none_or(|b| wall < b.0) {
                *best = Some((wall, &q.method));
            }
            "reached".to_string()
        }
        _ => format!(
            "not trusted: {}",
            l.diagnosis.as_deref().unwrap_or_default()
        ),
    };
    format!(
        "| {} | {} | {outcome} | {k} | {:.4} | {} | {wall:.3} | {:.2} | {} |",
        pct(e),
        q.method,
        l.mean_bond_length,
        l.particles,
        wall / l.wall_s,
        true_error(l, truth).map_or("-".into(), pct)
    )
}

/// The beam: its deflection against the bond length, drifting (rank 0).
fn beam_report(s: &mut Study<'_, '_>, t: &TargetSummary) -> Result<(), Error> {
    let Some(q) = t.sequences.first() else {
        return Ok(());
    };
    let pts: Vec<(f64, f64)> = q
        .levels
        .iter()
        .map(|l| (l.mean_bond_length, -1e6 * l.value))
        .collect();
    s.chart(
        "beam_drift",
        &Chart {
            title: format!(
                "beam (fem): -{} against the bond length; a line on the log axis is a log(1/h) drift",
                t.probe
            ),
            x_label: "mean bond length".into(),
            y_label: format!("-{} (micrometres)", t.probe),
            log_x: true,
            log_y: false,
            series: vec![Series::line("fem", pts)],
        },
    )?;
    s.say(&format!(
        "The beam's {} is reported as not converging before any estimate: {}\n",
        t.probe,
        t.singular
            .as_deref()
            .unwrap_or("(no structural reason found)")
    ));
    Ok(())
}
