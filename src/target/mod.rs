//! `--target-error E`: the lattice an accuracy needs. Solves the scene on lattices from
//! its size down by a fixed ratio, estimates each level's error of one probe by
//! Richardson extrapolation with the order observed on the last three levels
//! ([`richardson`]), and stops at the first level whose estimate is at most E, unless
//! the sequence shows (or the scene says, [`checks`]) that the estimate cannot be
//! trusted. `--method auto` runs two levels of every method and continues with the one
//! predicted to reach E cheapest.

pub mod checks;
pub mod richardson;
pub mod summary;

use crate::error::{agree, Error};
use crate::io::summary::RunSummary;
use crate::methods::Method;
use crate::scenes::{file::Overrides, file::SceneSource, ProbeShape};
use crate::session::{Prepared, RunOptions, Session};
use crate::show::sig;
use mpi::traits::*;
use richardson::Level;
use std::path::Path;
use summary::{AutoChoice, LevelSummary, Prediction, Sequence, TargetSummary, Verdict};

/// The default ratio of lattice sizes between levels: each level has about twice the
/// particles of the one before.
pub const DEFAULT_RATIO: f64 = std::f64::consts::SQRT_2;

/// Lattice sizes that give the lattice of the level before (it snaps to the body) are
/// skipped; after this many in a row the sequence stops.
const MAX_SKIPS: usize = 64;

/// What the user asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetOptions {
    /// The relative error to reach, in (0, 1).
    pub error: f64,
    /// The probe (default: the scene's headline).
    pub probe: Option<String>,
    /// Continue past a diagnosis to the particle limit.
    pub anyway: bool,
    /// Lattice size ratio between levels.
    pub ratio: f64,
    /// `--method auto`: choose the method after two levels.
    pub auto: bool,
}

/// A target run checked against its scene, ready to go.
pub struct Plan {
    first: Prepared,
    overrides: Overrides,
    size: f64,
    limit: usize,
    probe: crate::scenes::Probe,
    singular: Option<String>,
    methods: Vec<Method>,
    options: TargetOptions,
}

impl Plan {
    /// The scene's name.
    pub fn scene(&self) -> &str {
        &self.first.scene.name
    }

    /// The scene, as its first level was prepared.
    pub fn scene_spec(&self) -> &crate::scenes::Scene {
        &self.first.scene
    }

    /// The methods the run may solve.
    pub fn methods(&self) -> &[Method] {
        &self.methods
    }

    /// A quantity the scene makes singular ends the run before anything is solved
    /// (unless `--target-error-anyway`): exit 1 with the reason, printed by rank 0.
    pub fn refuse_singular(&self, session: &Session<'_>) -> Result<(), Error> {
        let refused = match (&self.singular, self.options.anyway, session.root()) {
            (Some(why), false, true) => Err(Error::Target(format!(
                "{why} (nothing was solved; --target-error-anyway solves the sequence to show it)"
            ))),
            _ => Ok(()),
        };
        agree(session.world(), refused)
    }

    /// The guards' verdict on every method (bad input before anything is solved).
    pub fn check(&self, session: &Session<'_>, opts: &RunOptions<'_>) -> Result<(), Error> {
        for &m in &self.methods {
            agree(session.world(), session.check(&self.first, m, opts))?;
        }
        Ok(())
    }
}

/// Builds the first level and checks that the scene can be refined, has the probe, and
/// that the probe samples fixed points (bad input otherwise, before anything is solved).
pub fn plan(
    session: &Session<'_>,
    source: &SceneSource,
    overrides: &Overrides,
    methods: Vec<Method>,
    options: &TargetOptions,
) -> Result<Plan, Error> {
    let world = session.world();
    let size = agree(
        world,
        source
            .lattice_estimate(overrides)
            .map_err(Error::Input)
            .and_then(|e| {
                e.map(|(s, _)| s).ok_or_else(|| {
                    Error::Input(format!(
                        "--target-error: {} is a Gmsh mesh, whose lattice is fixed: a target error needs a lattice it can refine",
                        source.source()
                    ))
                })
            }),
    )?;
    // The whole lattice: the checks below read it.
    let first = session.prepare_whole(source, overrides)?;
    let scene = &first.scene;
    let probe = agree(world, target_probe(scene, options)).cloned()?;
    let singular = checks::singular(scene, &probe);
    Ok(Plan {
        overrides: overrides.clone(),
        size,
        limit: overrides
            .max_particles
            .unwrap_or(crate::scenes::file::DEFAULT_MAX_PARTICLES),
        probe,
        singular,
        methods,
        options: options.clone(),
        first,
    })
}

fn target_probe<'s>(
    scene: &'s crate::scenes::Scene,
    options: &TargetOptions,
) -> Result<&'s crate::scenes::Probe, Error> {
    if scene.fracture.is_some() {
        return Err(Error::Input(format!(
            "--target-error: {} is a fracture test: a target error is for elastic scenes",
            scene.name
        )));
    }
    let (name, key) = match (&options.probe, &scene.headline) {
        (Some(p), _) => (p.clone(), "--target"),
        (None, Some(h)) => (h.clone(), "headline"),
        (None, None) => {
            return Err(Error::Input(format!(
                "--target-error: the scene {} names no headline probe: give --target PROBE",
                scene.name
            )))
        }
    };
    let names: Vec<&str> = scene.probes.iter().map(|p| p.name.as_str()).collect();
    let probe = scene
        .probes
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| {
            Error::Input(format!(
                "{key} {name}: the scene {} has no such probe (its probes: {})",
                scene.name,
                names.join(", ")
            ))
        })?;
    if let ProbeShape::Part(_) = probe.shape {
        return Err(Error::Input(format!(
            "{key} {name}: a traction probe samples the particles of its part, which change with the lattice: give a point or line probe"
        )));
    }
    Ok(probe)
}

/// One method's sequence in progress.
struct Track {
    method: Method,
    expected: f64,
    running: bool,
    /// Per level (rank 0): `(x, y)` bits and value of every sample.
    samples: Vec<Vec<((u64, u64), f64)>>,
    runs: Vec<RunSummary>,
    levels: Vec<LevelSummary>,
    verdict: Option<Verdict>,
    reasons: Vec<String>,
    extrapolated: Option<Vec<f64>>,
}

impl Track {
    /// The levels on the samples every level has.
    /// The largest relative tolerance or true residual of the last three levels' solves.
    fn residual(&self) -> f64 {
        let runs = &self.runs[self.runs.len().saturating_sub(3)..];
        runs.iter()
            .map(|r| r.ksp.rtol.max(r.ksp.true_residual))
            .fold(0.0, f64::max)
    }

    /// The relative change the solves of the last three levels resolve.
    fn resolution(&self) -> f64 {
        richardson::resolution(self.residual())
    }

    /// Where the last three levels differ by no more than a loose solver leaves (below
    /// [`richardson::RESOLUTION_FACTOR`] times its tolerance, past the resolution's cap),
    /// the advice that says so.
    fn solver_noise(&self) -> Option<String> {
        let (spread, residual) = (richardson::spread(&self.aligned()), self.residual());
        (spread <= richardson::RESOLUTION_FACTOR * residual).then(|| {
            format!(
                "the levels differ by {spread:.1e}, within what a solve to a relative residual of {residual:.1e} leaves: lower -ksp_rtol"
            )
        })
    }

    /// The assessment of the last three levels.
    fn assess(&self) -> richardson::Assessment {
        richardson::assess(&self.aligned(), self.expected, self.resolution())
    }

    fn aligned(&self) -> Vec<Level> {
        use std::collections::HashMap;
        // Each level's samples by position: a line probe has up to 1e5 of them, and a
        // search per sample and level took 49 s at three levels.
        let by_position: Vec<HashMap<(u64, u64), f64>> = self
            .samples
            .iter()
            .map(|l| l.iter().copied().collect())
            .collect();
        let common: Vec<(u64, u64)> = self.samples[0]
            .iter()
            .map(|s| s.0)
            .filter(|k| by_position.iter().all(|l| l.contains_key(k)))
            .collect();
        by_position
            .iter()
            .zip(&self.levels)
            .map(|(l, lv)| Level {
                h: lv.mean_bond_length,
                values: common.iter().map(|k| l[k]).collect(),
            })
            .collect()
    }
}

/// A level's value: the point probe's, or the RMS of a line's samples.
fn scalar(values: &[f64]) -> f64 {
    match values {
        [v] => *v,
        _ => richardson::norm(values) / (values.len().max(1) as f64).sqrt(),
    }
}

/// The smallest target error: a hundred times the finest resolution the levels are read
/// with ([`richardson::resolution`]); below it no solver tolerance could help.
pub const SMALLEST_TARGET: f64 = 1e-12;

/// Codes rank 0 sends after each level.
const GO_ON: u8 = 0;
const STOP: u8 = 1;

/// Runs the sequence of `plan`, writes the result files of each method's last level
/// into `out`, prints the table and writes the summary to `json`; succeeds when every
/// method (the chosen one, with `auto`) reached the target.
pub fn run(
    session: &Session<'_>,
    plan: Plan,
    source: &SceneSource,
    out: &Path,
    json: &Path,
    base: &RunOptions<'_>,
) -> Result<(), Error> {
    let summary = solve(session, plan, source, Some(out), base)?;
    let verdict = match summary {
        Some(s) => report(&s, json),
        None => Ok(()),
    };
    agree(session.world(), verdict)
}

/// Rank 0: the table, the JSON, and the run's outcome.
fn report(s: &TargetSummary, json: &Path) -> Result<(), Error> {
    print_summary(s);
    let text = serde_json::to_string_pretty(s).map_err(|e| Error::Output(e.to_string()))?;
    crate::io::write_text(json, &text).map_err(Error::Output)?;
    crate::say!("summary: {}", json.display());
    let failures: Vec<String> = s
        .sequences
        .iter()
        .filter(|q| !matches!(q.verdict, Verdict::Reached | Verdict::NotChosen))
        .map(|q| format!("{}: {}", q.method, q.reasons.join("; ")))
        .collect();
    match failures.is_empty() {
        true => Ok(()),
        false => Err(Error::Target(failures.join("; "))),
    }
}

/// What a level with a trusted or untrusted estimate means for target `e`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// Solve the next level.
    GoOn,
    /// The estimate is at most `e`.
    Reached,
    /// The estimate is not to be trusted.
    NotTrusted,
}

/// The decision after `level` (the stop rule of a run, and of a study replaying one
/// sequence for several targets).
pub fn decide(level: &LevelSummary, e: f64) -> Decision {
    match (level.estimated_error, &level.diagnosis) {
        (_, Some(_)) => Decision::NotTrusted,
        (Some(est), None) if est <= e => Decision::Reached,
        _ => Decision::GoOn,
    }
}

/// Solves the sequence of `plan` (result files into `write`, if given); the summary on
/// rank 0.
pub fn solve(
    session: &Session<'_>,
    plan: Plan,
    source: &SceneSource,
    write: Option<&Path>,
    base: &RunOptions<'_>,
) -> Result<Option<TargetSummary>, Error> {
    let clock = std::time::Instant::now();
    let world = session.world();
    let root = session.root();
    let o = &plan.options;
    let mut tracks: Vec<Track> = plan
        .methods
        .iter()
        .map(|&m| Track {
            method: m,
            expected: checks::expected_order(m, plan.probe.quantity),
            running: true,
            samples: vec![],
            runs: vec![],
            levels: vec![],
            verdict: None,
            reasons: vec![],
            extrapolated: None,
        })
        .collect();
    let mut auto = None;
    let scene = plan.first.scene.name.clone();
    let mut prep = Some(plan.first);
    let mut size = plan.size;
    let mut previous_particles = 0;
    let mut skips = 0;
    let mut level = 0;
    while tracks.iter().any(|t| t.running) {
        let here = match prep.take() {
            Some(p) => p,
            None => {
                size /= o.ratio;
                let overrides = Overrides {
                    lattice_size: Some(size),
                    ..plan.overrides.clone()
                };
                let estimate = agree(
                    world,
                    source.lattice_estimate(&overrides).map_err(Error::Input),
                )?
                .map_or(f64::INFINITY, |e| e.1);
                if estimate > plan.limit as f64 {
                    for t in tracks.iter_mut().filter(|t| t.running) {
                        t.running = false;
                        t.verdict = Some(Verdict::ParticleLimit);
                        // An estimate below E that is not trusted yet is no level reaching E.
                        let pending = t
                            .levels
                            .last()
                            .and_then(|l| l.untrusted_estimate.filter(|_| l.diagnosis.is_none()))
                            .filter(|&e| e <= o.error)
                            .map(|e| {
                                format!(
                                    " (the last level's estimate, {}, is below it but not trusted yet: that takes a fourth level whose window agrees)",
                                    percent(e)
                                )
                            })
                            .unwrap_or_default();
                        t.reasons.push(format!(
                            "no trusted estimate reached {}{pending} before the particle limit {}: the next level, lattice size {}, would have about {estimate:.3e} particles; raise it with --max-particles",
                            percent(o.error), plan.limit, sig(size, 5)
                        ));
                    }
                    break;
                }
                let p = session.prepare(source, &overrides)?;
                if p.figures.particles == previous_particles {
                    skips += 1;
                    if skips > MAX_SKIPS {
                        return Err(Error::Solve(format!(
                            "--target-error: {MAX_SKIPS} lattice sizes below {} give the same lattice",
                            sig(size, 5)
                        )));
                    }
                    continue;
                }
                p
            }
        };
        skips = 0;
        previous_particles = here.figures.particles;
        let choosing = o.auto && level < 2;
        let opts = RunOptions {
            write: write.filter(|_| !choosing),
            ..*base
        };
        let mut codes = vec![GO_ON; tracks.len()];
        for (k, t) in tracks.iter_mut().enumerate() {
            if !t.running {
                continue;
            }
            match session.run(&here, t.method, &opts) {
                Ok(Some(r)) => {
                    codes[k] = record(t, r, size, &plan.probe.name, plan.singular.as_deref(), o)
                }
                Ok(None) => {}
                // Bad input ends the run on every rank (its verdict is collective).
                Err(e) if e.exit_code() == 2 => return Err(e),
                // A failed solve ends this method's sequence (every rank sees it); the
                // others go on, and its result files of earlier levels are removed.
                Err(e) => {
                    t.running = false;
                    t.verdict = Some(Verdict::Failed);
                    t.reasons = vec![format!("level {}: {e}", t.levels.len())];
                    if let (true, Some(dir)) = (root, write) {
                        crate::session::remove_results(dir, &here.scene, t.method);
                    }
                }
            }
        }
        world.process_at_rank(0).broadcast_into(&mut codes[..]);
        for (t, &c) in tracks.iter_mut().zip(&codes) {
            if t.running && c == STOP {
                t.running = false;
            }
        }
        if o.auto && level == 1 {
            let mut pick = [u8::MAX];
            if root {
                if let Some(choice) = predict(&tracks, o, plan.limit) {
                    pick[0] = choice.0 as u8;
                    auto = Some(choice.1);
                }
            }
            world.process_at_rank(0).broadcast_into(&mut pick[..]);
            for (k, t) in tracks.iter_mut().enumerate() {
                if k != pick[0] as usize && t.running {
                    t.running = false;
                    t.verdict = Some(Verdict::NotChosen);
                }
            }
        }
        level += 1;
    }
    Ok(root.then(|| {
        let report = Report {
            scene: &scene,
            probe: &plan.probe,
            singular: plan.singular.clone(),
            limit: plan.limit,
            options: o,
            ranks: world.size() as usize,
        };
        finish(&report, tracks, auto, clock.elapsed().as_secs_f64())
    }))
}

/// Records a level of `t` (rank 0) and says whether its sequence goes on.
fn record(
    t: &mut Track,
    r: RunSummary,
    size: f64,
    probe: &str,
    singular: Option<&str>,
    o: &TargetOptions,
) -> u8 {
    let p = r
        .probes
        .iter()
        .find(|p| p.name == probe)
        .expect("the plan checked the probe");
    t.samples.push(
        p.x.iter()
            .zip(&p.y)
            .zip(&p.value)
            .map(|((x, y), v)| ((x.to_bits(), y.to_bits()), *v))
            .collect(),
    );
    t.levels.push(LevelSummary {
        lattice_size: size,
        mean_bond_length: r.mean_bond_length,
        particles: r.particles,
        dofs: r.dofs,
        value: scalar(&p.value),
        values: p.value.clone(),
        observed_order: None,
        estimated_error: None,
        untrusted_estimate: None,
        final_estimated_error: None,
        true_error: p.rel_l2_error,
        diagnosis: None,
        resolved: false,
        iterations: r.ksp.iterations,
        wall_s: r.timings_s.total,
    });
    t.runs.push(r);
    let n = t.levels.len();
    let mut code = GO_ON;
    if n >= 3 {
        let a = t.assess();
        // The window before counts if it was in range itself.
        let before = (n >= 4)
            .then(|| &t.levels[n - 2])
            .filter(|l| l.diagnosis.is_none())
            .and_then(|l| l.observed_order);
        let unsteady = match (&a.diagnosis, a.order) {
            (None, Some(p)) => richardson::unsteady(p, before, t.expected),
            _ => None,
        };
        let spread = a.errors[n - 1].filter(|_| a.resolved);
        let coarse =
            spread
                .filter(|&e| e > o.error)
                .map(|spread| richardson::Diagnosis::BelowResolution {
                    spread,
                    target: o.error,
                });
        let mut reasons: Vec<String> = a
            .diagnosis
            .iter()
            .chain(&unsteady)
            .chain(&coarse)
            .map(ToString::to_string)
            .collect();
        // Levels that differ by no more than the solver's noise say nothing about the
        // lattice, whatever order they seem to have (-ksp_rtol 1e-3 on the cantilever:
        // "reached" at a true error of 0.146 % for a target of 0.12 %, and on 2 ranks
        // only).
        if !a.resolved {
            reasons.extend(t.solver_noise());
        }
        reasons.extend(singular.map(String::from));
        let lv = &mut t.levels[n - 1];
        lv.observed_order = a.order;
        lv.resolved = a.resolved;
        t.extrapolated = a.extrapolated.clone();
        let e = a.errors[n - 1];
        match (reasons.is_empty(), before) {
            // Three levels that agree within the solver's resolution need no order.
            (true, _) if a.resolved => lv.estimated_error = e,
            // Two windows in a row, in range and agreeing: the estimate is trusted.
            (true, Some(_)) => lv.estimated_error = e,
            // One window so far: the next must agree before the estimate counts.
            (true, None) => lv.untrusted_estimate = e,
            (false, _) => {
                lv.untrusted_estimate = e;
                lv.diagnosis = Some(reasons.join("; "));
            }
        }
        match decide(lv, o.error) {
            Decision::Reached => {
                t.verdict = Some(Verdict::Reached);
                code = STOP;
            }
            Decision::NotTrusted if !o.anyway => {
                t.verdict = Some(Verdict::NotTrusted);
                t.reasons = reasons;
                code = STOP;
            }
            _ => {}
        }
    }
    progress(t, probe);
    code
}

/// `v` formatted by `f`, or a dash.
fn opt(v: Option<f64>, f: &dyn Fn(f64) -> String) -> String {
    v.map(f).unwrap_or_else(|| "-".into())
}

/// A relative error in per cent with four significant digits.
fn percent(e: f64) -> String {
    format!("{}%", sig(100.0 * e, 4))
}

/// One line per level (rank 0).
fn progress(t: &Track, probe: &str) {
    let n = t.levels.len();
    let l = &t.levels[n - 1];
    // A line's value over this level's own samples: the table's is over those every
    // level has, known at the end.
    let value = match l.values.len() {
        1 => format!("{:.6e}", l.value),
        k => format!("{:.6e} (RMS of its {k} samples)", l.value),
    };
    crate::say!(
        "target {probe}: {} level {}: size {}, h {}, {} particles, value {value}, order {}, estimated error {}{}",
        t.method.name(),
        n - 1,
        sig(l.lattice_size, 5),
        sig(l.mean_bond_length, 5),
        l.particles,
        opt(l.observed_order, &|p| format!("{p:.2}")),
        opt(l.estimated_error, &percent),
        match (&l.diagnosis, l.resolved) {
            (Some(d), _) => format!(" ({d})"),
            (None, true) => " (the last three levels agree within the solver's tolerance)".into(),
            (None, false) => String::new(),
        }
    );
}

/// Predicted costs within this factor of the cheapest count as a tie.
const TIE: f64 = 1.25;

/// `--method auto` after two levels (rank 0): each method's predicted cost to reach the
/// target, from its two-level error estimate with its expected order and the work of its
/// second level (nonzeros times iterations, growing with the DOFs: the solver taken to
/// scale linearly). Returns the chosen track's index.
fn predict(tracks: &[Track], o: &TargetOptions, limit: usize) -> Option<(usize, AutoChoice)> {
    let candidates: Vec<usize> = (0..tracks.len())
        .filter(|&k| tracks[k].running && tracks[k].levels.len() == 2)
        .collect();
    // Work of a level: matrix nonzeros times Krylov iterations (a CG iteration is
    // dominated by its MatMult); one seconds-per-work for all methods, from the second
    // levels' wall times, so the choice rests on counts, not on the noise of small runs.
    let work = |t: &Track, k: usize| t.runs[k].nnz as f64 * t.runs[k].ksp.iterations.max(1) as f64;
    let (wall, total): (f64, f64) = candidates
        .iter()
        .map(|&k| (tracks[k].levels[1].wall_s, work(&tracks[k], 1)))
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    let tau = wall / total;
    let predictions: Vec<Prediction> = candidates
        .iter()
        .map(|&k| {
            let t = &tracks[k];
            let levels = t.aligned();
            let p = t.expected;
            let e1 = richardson::two_level_error(&levels[0], &levels[1], p);
            let steps = match e1 {
                Some(e) if e > o.error => {
                    ((e / o.error).ln() / (p * o.ratio.ln())).ceil().max(1.0) as i32
                }
                _ => 1,
            };
            // An estimate is trusted from the fourth level (two windows that agree).
            let level = (1 + steps).max(3) as usize;
            let growth = o.ratio.powi(2);
            let l1 = &t.levels[1];
            let later: f64 = (2..=level).map(|j| growth.powi(j as i32 - 1)).sum();
            // A count (the ratio's powers leave round-off: 308.0000000000001).
            let particles = (l1.particles as f64 * growth.powi(level as i32 - 1)).round();
            Prediction {
                method: t.method.name().into(),
                error_at_second_level: e1,
                level,
                mean_bond_length: l1.mean_bond_length / o.ratio.powi(level as i32 - 1),
                particles,
                sequence_wall_s: tau * (work(t, 0) + work(t, 1) * (1.0 + later)),
                within_limit: e1.is_some() && particles <= limit as f64,
                error_at_level: e1.map(|e| e * o.ratio.powf(-p * (level as f64 - 1.0))),
            }
        })
        .collect();
    // The cheapest within the limit; wall times of small lattices are noisy, so among
    // those within TIE of it the one predicted most accurate at its level wins.
    let cost = |p: &Prediction| (!p.within_limit, p.sequence_wall_s);
    let cheapest = (0..predictions.len()).min_by(|&a, &b| {
        cost(&predictions[a])
            .partial_cmp(&cost(&predictions[b]))
            .expect("finite costs")
    })?;
    let best = &predictions[cheapest];
    let chosen = (0..predictions.len())
        .filter(|&k| {
            let p = &predictions[k];
            p.within_limit == best.within_limit && p.sequence_wall_s <= TIE * best.sequence_wall_s
        })
        .min_by(|&a, &b| {
            let e = |k: usize| predictions[k].error_at_level.unwrap_or(f64::INFINITY);
            e(a).partial_cmp(&e(b)).expect("finite errors")
        })
        .unwrap_or(cheapest);
    let choice = AutoChoice {
        chosen: predictions[chosen].method.clone(),
        predictions,
        reached_level: None,
        sequence_wall_s: 0.0,
    };
    for p in &choice.predictions {
        let Some(e1) = p.error_at_second_level else {
            crate::say!(
                "target auto: {}: no prediction (the quantity is zero on both levels)",
                p.method
            );
            continue;
        };
        crate::say!(
            "target auto: {} error at level 1 about {}, predicted to reach {} at level {} (h {}, {:.3e} particles) in {:.3} s{}",
            p.method,
            percent(e1),
            percent(o.error),
            p.level,
            sig(p.mean_bond_length, 5),
            p.particles,
            p.sequence_wall_s,
            if p.within_limit { "" } else { ", past the particle limit" }
        );
    }
    crate::say!("target auto: continuing with {}", choice.chosen);
    Some((candidates[chosen], choice))
}

/// What the summary says about the run besides the sequences.
struct Report<'a> {
    scene: &'a str,
    probe: &'a crate::scenes::Probe,
    singular: Option<String>,
    limit: usize,
    options: &'a TargetOptions,
    ranks: usize,
}

/// Rank 0: the final estimates and the summary.
fn finish(
    report: &Report<'_>,
    tracks: Vec<Track>,
    auto: Option<AutoChoice>,
    total_s: f64,
) -> TargetSummary {
    let o = report.options;
    let mut sequences = Vec::new();
    for mut t in tracks {
        let n = t.levels.len();
        if n >= 3 {
            let a = t.assess();
            if a.diagnosis.is_none() && report.singular.is_none() {
                for (l, e) in t.levels.iter_mut().zip(&a.errors) {
                    l.final_estimated_error = *e;
                }
            }
        }
        // Each level's value over the samples every level has, as extrapolated.
        let aligned = if n > 0 { t.aligned() } else { vec![] };
        for (l, a) in t.levels.iter_mut().zip(&aligned) {
            l.value = scalar(&a.values);
        }
        let common_samples = aligned.first().map_or(0, |a| a.values.len());
        let verdict = t.verdict.unwrap_or(Verdict::ParticleLimit);
        let sequence_wall_s: f64 = t.levels.iter().map(|l| l.wall_s).sum();
        let final_wall_s = t.levels.last().map_or(0.0, |l| l.wall_s);
        let trusted = verdict == Verdict::Reached;
        sequences.push(Sequence {
            method: t.method.name().into(),
            expected_order: t.expected,
            chosen_level: trusted.then(|| n - 1),
            extrapolated: t.extrapolated.as_deref().filter(|_| trusted).map(scalar),
            extrapolated_values: t.extrapolated.clone().filter(|_| trusted),
            sequence_wall_s,
            final_wall_s,
            cost_ratio: sequence_wall_s / final_wall_s,
            levels: t.levels,
            common_samples,
            verdict,
            reasons: t.reasons,
            final_run: t.runs.pop(),
        });
    }
    let auto = auto.map(|mut a| {
        if let Some(q) = sequences.iter().find(|q| q.method == a.chosen) {
            a.reached_level = q.chosen_level;
            a.sequence_wall_s = q.sequence_wall_s;
        }
        a
    });
    TargetSummary {
        scene: report.scene.to_string(),
        probe: report.probe.name.clone(),
        quantity: crate::names::Named::name(report.probe.quantity).into(),
        shape: match report.probe.shape {
            ProbeShape::Line { .. } => "line",
            _ => "point",
        }
        .into(),
        target_error: o.error,
        ratio: o.ratio,
        anyway: o.anyway,
        max_particles: report.limit,
        ranks: report.ranks,
        singular: report.singular.clone(),
        sequences,
        auto,
        total_s,
    }
}

/// The levels of each sequence as a table, and how each ended (rank 0).
fn print_summary(s: &TargetSummary) {
    if let Some(a) = &s.auto {
        if let Some(p) = a.predictions.iter().find(|p| p.method == a.chosen) {
            let happened = match a.reached_level {
                Some(k) => format!("it reached it at level {k} in {:.3} s", a.sequence_wall_s),
                None => format!("it did not reach it ({:.3} s)", a.sequence_wall_s),
            };
            crate::say!(
                "auto: {} was predicted to reach the target at level {} in {:.3} s; {happened}",
                a.chosen,
                p.level,
                p.sequence_wall_s
            );
        }
    }
    crate::say!(
        "{} target: relative error of {} ({} {}) within {}, levels by {:.4} in lattice size, {}",
        s.scene,
        s.probe,
        s.shape,
        s.quantity,
        percent(s.target_error),
        s.ratio,
        crate::names::count(s.ranks, "rank")
    );
    for q in &s.sequences {
        crate::say!(
            "{:<6} {:>5} {:>9} {:>9} {:>9} {:>14} {:>6} {:>10} {:>10} {:>10} {:>8}",
            q.method,
            "level",
            "h",
            "particles",
            "DOFs",
            "value",
            "order",
            "estimate",
            "final_est",
            "true",
            "wall_s"
        );
        for (k, l) in q.levels.iter().enumerate() {
            crate::say!(
                "{:<6} {:>5} {:>9} {:>9} {:>9} {:>14.6e} {:>6} {:>10} {:>10} {:>10} {:>8.3}",
                "",
                k,
                sig(l.mean_bond_length, 5),
                l.particles,
                l.dofs,
                l.value,
                opt(l.observed_order, &|p| format!("{p:.2}")),
                opt(l.estimated_error, &percent),
                opt(l.final_estimated_error, &percent),
                opt(l.true_error, &percent),
                l.wall_s
            );
        }
        match (q.verdict, q.chosen_level) {
            (Verdict::Reached, Some(k)) => crate::say!(
                "{:<6} reached: level {k}, h {}, {} particles; {} {}; the sequence cost {:.2}x its last level",
                "",
                sig(q.levels[k].mean_bond_length, 5),
                q.levels[k].particles,
                if q.levels[k].resolved {
                    "the same on the last three lattices (within the solver's tolerance):"
                } else {
                    "extrapolated"
                },
                opt(q.extrapolated, &|v| format!("{v:.6e}")),
                q.cost_ratio
            ),
            (Verdict::NotChosen, _) => crate::say!("{:<6} not chosen by --method auto", ""),
            (Verdict::Failed, _) => crate::say!("{:<6} failed: {}", "", q.reasons.join("; ")),
            _ => {
                for r in &q.reasons {
                    crate::say!("{:<6} not reached: {r}", "");
                }
            }
        }
    }
}
