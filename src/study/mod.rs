//! Verification studies: many solves of the shipped scenes on the current MPI ranks,
//! written as a folder with `report.md`, the CSV behind every chart and the charts (PNG
//! and SVG). Errors are measured as documented in the README.

mod boundaries;
mod fracture;
mod solvers;
mod stability;
mod studies;
mod target;

use crate::error::Error;
use crate::io::chart::{self, Chart};
use crate::io::summary::RunSummary;
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::Method;
use crate::scenes::{self, file::Overrides};
use crate::session::{Prepared, RunOptions, Session};
use std::path::{Path, PathBuf};

/// A study `hlsm-par study NAME` runs: the one table the command line, `--help` and
/// `run/study` read.
#[derive(Debug)]
pub struct StudyInfo {
    /// Its name on the command line and as a folder.
    pub name: &'static str,
    /// One line about it.
    pub description: &'static str,
    run: fn(&mut Study<'_, '_>) -> Result<(), Error>,
}

/// Every study, in the order `run/study all` runs them.
pub const STUDIES: &[StudyInfo] = &[
    StudyInfo {
        name: "paper",
        description:
            "the paper's problems (sections 5.1-5.4) against closed forms and a 10x finer fem",
        run: studies::paper,
    },
    StudyInfo {
        name: "convergence",
        description:
            "error against lattice size and DOFs on the cantilever and the beam, with fitted rates",
        run: studies::convergence,
    },
    StudyInfo {
        name: "lattices",
        description: "the crack opening on lattice structures a-d (Fig. 14), over seeds",
        run: studies::lattices,
    },
    StudyInfo {
        name: "layouts",
        description: "hlsm sub-spring layouts a-d: zero modes, beam and crack errors, iterations",
        run: studies::layouts,
    },
    StudyInfo {
        name: "speed-accuracy",
        description: "error against wall time per method and scene, with the Pareto front",
        run: studies::speed_accuracy,
    },
    StudyInfo {
        name: "fracture",
        description: "three-point bending (Figs. 19-20): load-deflection, crack patterns and peak load per method, strategy and lattice size",
        run: fracture::fracture,
    },
    StudyInfo {
        name: "boundaries",
        description: "plate_hole, brazilian_disc, tension_square: sxx along x = 0, headline, traction and displacement per method, spring calibration, lattice orientation and hlsm recovery at three lattice sizes",
        run: boundaries::boundaries,
    },
    StudyInfo {
        name: "target-error",
        description: "--target-error replayed for E = 10 %, 1 %, 0.1 % on the cantilever, crack_plate and the beam: estimated against true error, the level chosen, its cost",
        run: target::target_error,
    },
    StudyInfo {
        name: "solvers",
        description: "solver presets per method against DOFs (cantilever), hlsm's CG + GAMG iterations from 1e3 to 1e6 particles on four scenes, hlsm's GAMG variants",
        run: solvers::solvers,
    },
    StudyInfo {
        name: "stability",
        description: "raw solver behaviour (guards off) against nu, lattice disturbance and layout",
        run: stability::stability,
    },
];

/// The study called `name`.
pub fn find(name: &str) -> Option<&'static StudyInfo> {
    STUDIES.iter().find(|s| s.name == name)
}

/// hlsm's sub springs in the studies: layout d, 2 per piece (the paper's recommendation).
pub const HLSM_SUBSPRINGS: SubSprings = SubSprings {
    layout: Layout::D,
    count: 2,
};

/// hlsm with layout d and 2 sub springs.
pub const HLSM: Method = Method::Hlsm(HLSM_SUBSPRINGS);

/// The three methods in the paper's order.
pub const METHODS: [Method; 3] = [Method::Fem, Method::Lsm, HLSM];

/// A study in progress: where it writes, how big it runs, the report so far.
pub struct Study<'a, 'p> {
    session: &'a Session<'p>,
    name: String,
    dir: PathBuf,
    /// Run the small version (for tests).
    pub quick: bool,
    report: String,
    runs: usize,
    /// A spinner on rank 0 when stdout is a terminal; else each solve prints a line.
    progress: Option<indicatif::ProgressBar>,
    /// How each solve runs (studies of failures turn the guards off).
    pub options: RunOptions<'static>,
}

impl<'a, 'p> Study<'a, 'p> {
    /// The PETSc session (to set solver options per run).
    pub fn session_petsc(&self) -> &'p crate::petsc::Petsc {
        self.session.petsc()
    }

    /// The session the study solves in.
    pub fn session(&self) -> &'a Session<'p> {
        self.session
    }

    /// The study's folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Counts a run done outside [`Study::solve`] and shows its line.
    pub fn count(&mut self, line: String) {
        self.runs += 1;
        match &self.progress {
            Some(bar) => {
                bar.set_message(line);
                bar.inc(1);
            }
            None if self.root() => crate::say!("{line}"),
            None => {}
        }
    }

    /// Whether this rank writes (rank 0).
    pub fn root(&self) -> bool {
        self.session.root()
    }

    /// Builds and partitions a shipped scene with `overrides`.
    pub fn prepare(&self, scene: &str, overrides: &Overrides) -> Result<Prepared, Error> {
        let source = scenes::open(scene).map_err(Error::Input)?;
        self.session.prepare(&source, overrides)
    }

    /// [`Study::prepare`] keeping the whole lattice (to inspect it).
    pub fn prepare_whole(&self, scene: &str, overrides: &Overrides) -> Result<Prepared, Error> {
        let source = scenes::open(scene).map_err(Error::Input)?;
        self.session.prepare_whole(&source, overrides)
    }

    /// Solves a prepared scene; the summary on rank 0. Prints a progress line.
    pub fn solve(&mut self, prep: &Prepared, method: Method) -> Result<Option<RunSummary>, Error> {
        let r = self.session.run(prep, method, &self.options)?;
        self.runs += 1;
        if let Some(r) = &r {
            let h = r
                .headline
                .as_ref()
                .map(|h| format!(", {} {:+.3}%", h.name, 100.0 * h.rel_error))
                .unwrap_or_default();
            let layout = r
                .layout
                .as_deref()
                .map(|l| format!(" {l}"))
                .unwrap_or_default();
            let line = format!(
                "study {} [{}]: {} {}{layout}, {} particles, {} iterations, {:.2} s{h}",
                self.name,
                self.runs,
                r.scene,
                r.method,
                r.particles,
                r.ksp.iterations,
                r.timings_s.assemble + r.timings_s.solve
            );
            match &self.progress {
                Some(bar) => {
                    bar.set_message(line);
                    bar.inc(1);
                }
                None => crate::say!("{line}"),
            }
        }
        Ok(r)
    }

    /// Solves with `options` set for this solve only (the database is restored after); a
    /// solve that did not converge is `Ok(Err(reason))`, a result of the study, not its
    /// failure.
    pub fn attempt(
        &mut self,
        prep: &Prepared,
        method: Method,
        options: &[(&str, Option<&str>)],
    ) -> Result<Result<Option<RunSummary>, String>, Error> {
        let _scope = self.session.petsc().scoped_options(options)?;
        match self.solve(prep, method) {
            Ok(r) => Ok(Ok(r)),
            Err(Error::Solve(m)) => Ok(Err(m)),
            Err(e) => Err(e),
        }
    }

    /// Prepares and solves one scene with several methods (summaries on rank 0).
    pub fn solve_all(
        &mut self,
        scene: &str,
        overrides: &Overrides,
        methods: &[Method],
    ) -> Result<Vec<RunSummary>, Error> {
        let prep = self.prepare(scene, overrides)?;
        let mut out = Vec::new();
        for &m in methods {
            out.extend(self.solve(&prep, m)?);
        }
        Ok(out)
    }

    /// Appends Markdown to the report.
    pub fn say(&mut self, text: &str) {
        self.report += text;
        self.report.push('\n');
    }

    /// Writes a chart (rank 0) and links it in the report.
    pub fn chart(&mut self, name: &str, chart: &Chart) -> Result<(), Error> {
        if self.root() {
            chart.write(&self.dir, name).map_err(Error::Output)?;
        }
        self.say(&format!("![{}]({name}.png)\n\n(data: [{name}.csv]({name}.csv), vector: [{name}.svg]({name}.svg))\n", chart.title));
        Ok(())
    }

    /// Writes a grid chart (rank 0) and links it in the report.
    pub fn grid(&mut self, name: &str, grid: &chart::Grid) -> Result<(), Error> {
        if self.root() {
            grid.write(&self.dir, name).map_err(Error::Output)?;
        }
        self.say(&format!("![{}]({name}.png)\n\n(data: [{name}.csv]({name}.csv), vector: [{name}.svg]({name}.svg))\n", grid.title));
        Ok(())
    }

    /// Writes a CSV table (rank 0) and links it in the report.
    pub fn csv(&mut self, name: &str, header: &str, rows: &[String]) -> Result<(), Error> {
        if self.root() {
            let text = format!("{header}\n{}\n", rows.join("\n"));
            crate::io::write_text(&self.dir.join(format!("{name}.csv")), &text)
                .map_err(Error::Output)?;
        }
        self.say(&format!("\n(data: [{name}.csv]({name}.csv))\n"));
        Ok(())
    }
}

/// A spinner with the count of solves and the last one's line.
fn spinner(name: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new_spinner();
    let style = indicatif::ProgressStyle::with_template(
        "{spinner} {elapsed_precise} {pos} solves  {wide_msg}",
    )
    .expect("a valid template");
    bar.set_style(style);
    bar.set_message(format!("study {name}: starting"));
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// Runs `info` into `dir` (`quick`: the small version). A study that fails leaves no
/// folder it made.
pub fn run(session: &Session<'_>, info: &StudyInfo, dir: &Path, quick: bool) -> Result<(), Error> {
    let name = info.name;
    // The folders this run makes are removed again if the study fails.
    let fresh = session
        .root()
        .then(|| crate::files::to_be_made(dir))
        .flatten();
    let writable = if session.root() {
        crate::files::writable_folder("--out", dir)
    } else {
        Ok(())
    };
    if writable.is_err() {
        crate::files::remove_if_made(dir, fresh.as_deref());
    }
    crate::error::agree(session.world(), writable)?;
    if session.root() {
        // An earlier run's report would stand for this run's if it fails (it said
        // "PETSc options: none" beside a failed run with -ksp_max_it 3).
        let _ = std::fs::remove_file(dir.join("report.md"));
    }
    let mut study = Study {
        session,
        name: name.to_string(),
        dir: dir.to_path_buf(),
        quick,
        report: String::new(),
        runs: 0,
        progress: (session.root() && crate::show::bar_drawable()).then(|| spinner(name)),
        options: RunOptions::default(),
    };
    study.say(&format!(
        "# Study `{name}`{}\n",
        if quick { " (quick version)" } else { "" }
    ));
    // The PETSc options of the run change its numbers: the report says which it had.
    let given: Vec<String> = session
        .petsc()
        .options()?
        .into_iter()
        .map(|(name, value)| match value {
            Some(v) => format!("-{name} {v}"),
            None => format!("-{name}"),
        })
        .collect();
    let (petsc, said) = match given.join(" ") {
        none if none.is_empty() => (none, "none beyond each run's defaults".to_string()),
        all => (format!(" {all}"), all),
    };
    study.say(&format!(
        "Regenerate with `run/study {name}` (or `mpirun -n RANKS hlsm-par study {name}{} --out DIR{petsc}`). \
         Errors are measured as in the README (section Studies). PETSc options: {}.\n",
        if quick { " --quick" } else { "" },
        said
    ));
    let ran = (info.run)(&mut study);
    if let Some(bar) = study.progress.take() {
        bar.finish_and_clear();
    }
    if ran.is_err() && fresh.is_some() {
        let _ = std::fs::remove_dir_all(dir);
        crate::files::remove_if_made(dir, fresh.as_deref());
    }
    ran?;
    if study.root() {
        crate::io::write_text(&dir.join("report.md"), &study.report).map_err(Error::Output)?;
        crate::say!(
            "study {name}: {} runs, report {}",
            study.runs,
            dir.join("report.md").display()
        );
    }
    Ok(())
}
