//! Fracture of the three-point bending beam (paper section 6.4, Figs. 19-20): fem, lsm
//! and hlsm with the `all` and `event` strategies at several lattice sizes; the
//! load-deflection curves overlaid, the crack patterns side by side, and the peak load
//! against lattice size with its cost, next to the beam-theory estimate.

use super::{Study, METHODS};
use crate::error::Error;
use crate::fracture::run::{run, FractureOptions};
use crate::fracture::summary::FractureRun;
use crate::fracture::units::{cracks, Mark, Units};
use crate::fracture::Strategy;
use crate::io::chart::{Chart, Series};
use crate::io::draw::{cracks_png, BondLayer, CrackPanel};
use crate::names::Named;
use crate::scenes::file::Overrides;
use crate::session::Prepared;
use crate::show::{short, sig};

/// The paper's test (one-particle supports and load) and the same beam on plates.
const SCENES: [&str; 2] = ["fracture_3pb", "fracture_3pb_platens"];
/// Beam theory: `F = 2 b h^2 sigma_t / (3 L)` (b = 1, h = 100, L = 400 mm, sigma_t = 1
/// MPa), at the bending deflection `sigma_t L^2 / (6 E h)`.
const BEAM_THEORY: (f64, f64) = (2.0 * 100.0 * 100.0 / (3.0 * 400.0), 400.0 * 400.0 / 6e5);

/// One finished run with what drawing it needs.
struct Done {
    scene: &'static str,
    size: f64,
    run: FractureRun,
    lattice: std::rc::Rc<crate::lattice::Lattice>,
    young: f64,
}

fn one(
    s: &mut Study<'_, '_>,
    prep: &Prepared,
    strategy: Strategy,
    method: crate::methods::Method,
) -> Result<Option<FractureRun>, Error> {
    let spec = prep
        .scene
        .fracture
        .clone()
        .expect("fracture_3pb is a fracture scene");
    let opts = FractureOptions {
        reuse_growth: crate::solve::resolve::REUSE_GROWTH,
        out: s
            .dir()
            .join("runs")
            .join(format!("{}_{}", strategy.name(), prep.mean_bond.round())),
        checkpoint_every: usize::MAX,
        resume: None,
        allow_spurious_modes: false,
    };
    let made = if s.root() {
        std::fs::create_dir_all(&opts.out)
            .map_err(|e| Error::Output(format!("{}: {e}", opts.out.display())))
    } else {
        Ok(())
    };
    crate::error::agree(s.session().world(), made)?;
    let r = run(s.session(), prep, method, &spec, &opts, None)?;
    if let Some(r) = &r {
        s.count(format!(
            "study fracture: {} {}, mean bond {}, {} particles, peak {:.2} at {:.3}, {} broken, {:.2} s",
            r.method,
            strategy.name(),
            crate::show::sig(r.mean_bond_length, 4),
            r.particles,
            r.peak_load,
            r.deflection_at_peak,
            r.broken_pieces,
            r.cost.total_s
        ));
    }
    Ok(r)
}

/// The study.
pub fn fracture(s: &mut Study<'_, '_>) -> Result<(), Error> {
    let (sizes, steps): (&[f64], usize) = if s.quick {
        (&[16.0], 20)
    } else {
        (&[8.0, 8.0 / 2f64.sqrt(), 4.0], 100)
    };
    s.say(&format!(
        "fracture_3pb (400 x 100 mm, E = 1000 MPa, nu = 0.2, sigma_t = 1 MPa), the top midpoint pushed down to 0.5 mm; `all` in {steps} load steps, `event` sequentially linear. A bond breaks when its largest piece elongation passes l* sigma_t / E, an element when its largest principal stress passes sigma_t. Beam theory: F = 2 b h^2 sigma_t / (3 L) = {:.1} N at a bending deflection of {:.2} mm.\n",
        BEAM_THEORY.0, BEAM_THEORY.1
    ));
    s.say("fracture_3pb_platens is the same beam on 10 mm bearing plates, pushed by a 10 mm platen to 1 mm.\n");
    let mut done: Vec<(Strategy, Done)> = Vec::new();
    for (scene, strategy) in SCENES
        .into_iter()
        .flat_map(|sc| [Strategy::All, Strategy::Event].map(|st| (sc, st)))
    {
        for &size in sizes {
            let o = Overrides {
                lattice_size: Some(size),
                // `event` has no load steps.
                steps: (strategy != Strategy::Event).then_some(steps),
                strategy: Some(strategy),
                ..Default::default()
            };
            // Whole: rank 0's crack panels draw it (the runs need the parts only).
            let mut prep = s.prepare_whole(scene, &o)?;
            let whole = std::mem::take(&mut prep.scene.lattice);
            let lattice = std::rc::Rc::new(if s.root() { whole } else { Default::default() });
            for m in METHODS {
                // Every rank solves; the summary (and so the entry) is rank 0's.
                if let Some(run) = one(s, &prep, strategy, m)? {
                    let lattice = lattice.clone();
                    let young = prep.scene.material.e;
                    done.push((
                        strategy,
                        Done {
                            scene,
                            size,
                            run,
                            lattice,
                            young,
                        },
                    ));
                }
            }
        }
    }
    if !s.root() {
        return Ok(());
    }
    table(s, &done)?;
    for scene in SCENES {
        s.say(&format!("## {scene}\n"));
        for strategy in [Strategy::All, Strategy::Event] {
            curves(s, &done, scene, strategy, sizes[0])?;
            panels(s, &done, scene, strategy, *sizes.last().expect("a size"))?;
        }
        peaks(s, &done, scene)?;
    }
    Ok(())
}

fn table(s: &mut Study<'_, '_>, done: &[(Strategy, Done)]) -> Result<(), Error> {
    s.say("| scene | strategy | method | mean bond (mm) | particles | peak load (N) | vs beam theory | deflection at peak (mm) | broken | solves | first solve (s) | mean re-solve (s) | ratio | after a breaking: re-solves, ratio | total (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for (strategy, d) in done {
        let r = &d.run;
        let c = &r.cost;
        s.say(&format!(
            "| {} | {} | {} | {:.2} | {} | {:.2} | {:+.1}% | {:.3} | {} | {} | {:.4} | {:.4} | {:.2} | {}, {:.2} | {:.2} |",
            d.scene, strategy.name(), r.method, r.mean_bond_length, r.particles, r.peak_load,
            100.0 * (r.peak_load / BEAM_THEORY.0 - 1.0), r.deflection_at_peak, r.broken_pieces,
            r.resolves + 1, c.first_solve_s, c.mean_resolve_s, c.resolve_ratio,
            c.after_break.solves, c.after_break.ratio, c.total_s
        ));
        rows.push(format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            d.scene,
            strategy.name(),
            r.method,
            r.mean_bond_length,
            r.particles,
            r.peak_load,
            r.deflection_at_peak,
            r.broken_pieces,
            r.resolves + 1,
            c.first_solve_s,
            c.mean_resolve_s,
            c.resolve_ratio,
            c.after_break.solves,
            c.after_break.ratio,
            c.total_s
        ));
    }
    s.say("");
    s.csv(
        "fracture_runs",
        "scene,strategy,method,mean_bond,particles,peak_load,deflection_at_peak,broken,solves,first_solve_s,mean_resolve_s,resolve_ratio,resolves_after_break,after_break_ratio,total_s",
        &rows,
    )
}

/// "lattice size 16 mm (mean bond 14.24 mm)": the size asked for and the bond the
/// lattice of `scene` at that size has (the runs' table and folders give the latter).
fn lattice_label(done: &[(Strategy, Done)], scene: &str, size: f64) -> String {
    let bond = done
        .iter()
        .find(|(_, d)| d.size == size && d.scene == scene)
        .map(|(_, d)| d.run.mean_bond_length);
    match bond {
        Some(b) => format!(
            "lattice size {} mm (mean bond {} mm)",
            short(size),
            sig(b, 4)
        ),
        None => format!("lattice size {} mm", short(size)),
    }
}

/// Fig. 19: the load-deflection curves of the three methods at one size.
fn curves(
    s: &mut Study<'_, '_>,
    done: &[(Strategy, Done)],
    scene: &str,
    strategy: Strategy,
    size: f64,
) -> Result<(), Error> {
    let mut series: Vec<Series> = done
        .iter()
        .filter(|(st, d)| *st == strategy && d.size == size && d.scene == scene)
        .enumerate()
        .map(|(k, (_, d))| {
            let c = &d.run.curve;
            Series::line(
                &d.run.method,
                c.deflection
                    .iter()
                    .copied()
                    .zip(c.load.iter().copied())
                    .collect(),
            )
            .colored(k)
        })
        .collect();
    let (load, deflection) = BEAM_THEORY;
    series.push(Series::markers("beam theory (bending)", vec![(deflection, load)]).colored(4));
    let chart = Chart {
        title: format!(
            "{scene}, {} strategy, {}: load against deflection (Fig. 19)",
            strategy.name(),
            lattice_label(done, scene, size)
        ),
        x_label: "deflection of the top midpoint (mm)".into(),
        y_label: "load (N per mm thickness)".into(),
        log_x: false,
        log_y: false,
        series,
    };
    s.chart(&format!("{scene}_load_{}", strategy.name()), &chart)
}

/// Fig. 20: the crack pattern of each method at one size, one above the other.
fn panels(
    s: &mut Study<'_, '_>,
    done: &[(Strategy, Done)],
    scene: &str,
    strategy: Strategy,
    size: f64,
) -> Result<(), Error> {
    let mut list = Vec::new();
    for (st, d) in done {
        if *st != strategy || d.size != size || d.scene != scene {
            continue;
        }
        let r = &d.run;
        let method = METHODS
            .into_iter()
            .find(|m| m.name() == r.method)
            .expect("a study method");
        let units = Units::new(&d.lattice, method, d.young, r.tensile_strength);
        let marks = r.broken.unit.iter();
        let (broken, deleted) =
            cracks(marks.map(|&u| Mark::of(units.kind, &d.lattice, units.pieces[u][0])));
        list.push(CrackPanel {
            title: Some(format!(
                "{}: {} {} broken, peak {:.1} N",
                r.method, r.broken_pieces, r.units, r.peak_load
            )),
            bonds: BondLayer::of(&d.lattice),
            broken,
            deleted,
        });
    }
    let name = format!("{scene}_cracks_{}", strategy.name());
    cracks_png(&s.dir().join(format!("{name}.png")), &list).map_err(Error::Output)?;
    s.say(&format!(
        "![{scene}: crack patterns, {} strategy, {} (Fig. 20)]({name}.png)\n",
        strategy.name(),
        lattice_label(done, scene, size)
    ));
    Ok(())
}

/// Peak load against lattice size per method and strategy.
fn peaks(s: &mut Study<'_, '_>, done: &[(Strategy, Done)], scene: &str) -> Result<(), Error> {
    let mut series = Vec::new();
    for (k, strategy) in [Strategy::All, Strategy::Event].into_iter().enumerate() {
        for (c, m) in METHODS.iter().enumerate() {
            let pts: Vec<(f64, f64)> = done
                .iter()
                .filter(|(st, d)| *st == strategy && d.run.method == m.name() && d.scene == scene)
                .map(|(_, d)| (d.run.mean_bond_length, d.run.peak_load))
                .collect();
            series.push(
                Series::line(&format!("{} {}", m.name(), strategy.name()), pts)
                    .colored(c)
                    .shaped(3 * k + c),
            );
        }
    }
    // Beam theory's peak as a line across the lattice sizes run, so the axis holds it.
    let sizes = series.iter().flat_map(|l| l.points.iter().map(|p| p.0));
    let (lo, hi) = sizes.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (load, _) = BEAM_THEORY;
    if lo <= hi {
        series.push(
            Series::line(
                &format!("beam theory (bending) {} N", crate::show::short(load)),
                vec![(lo, load), (hi, load)],
            )
            .colored(4),
        );
    }
    let chart = Chart {
        title: format!("{scene}: peak load against lattice size"),
        x_label: "mean bond length l* (mm)".into(),
        y_label: "peak load (N per mm thickness)".into(),
        log_x: false,
        log_y: false,
        series,
    };
    s.chart(&format!("{scene}_peak_load"), &chart)
}
