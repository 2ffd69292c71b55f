//! The program: parse the command line, build the scene, then per method partition,
//! assemble, solve and write results; rank 0 prints the table.

use crate::cli::{self, Command, MethodChoice, Options};
use crate::error::Error;
use crate::fields;
use crate::io::{self, hdf5::Attr, summary};
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::Method;
use crate::partition::{metis_parts, Distribution};
use crate::petsc::Petsc;
use crate::probes::{self, Locator};
use crate::scenes::file::Overrides;
use crate::scenes::{self, file::SceneSource, Defaults, Scene};
use crate::solve::{self, constraints, Problem, Solution, Stages};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::Path;
use std::time::Instant;

/// Runs hlsm-par with `args` (program name first) on `world`.
pub fn run(world: &SimpleCommunicator, args: &[String]) -> Result<(), Error> {
    let root = world.rank() == 0;
    match cli::parse(args).map_err(Error::Input)? {
        Command::Help => {
            if root {
                println!("{}", cli::HELP);
            }
            Ok(())
        }
        Command::Mesh { options, png } => mesh(world, &options, png.as_deref()),
        Command::Inspect { options } => inspect(world, &options),
        Command::Study {
            name,
            out,
            quick,
            petsc_args,
        } => {
            let petsc = Petsc::init(world, &petsc_args)?;
            let result =
                Session::new(&petsc, world).and_then(|s| crate::study::run(&s, &name, &out, quick));
            report_unused(&petsc, root)?;
            result
        }
        Command::Run {
            options,
            petsc_args,
        } => {
            let source = scenes::open(&options.scene).map_err(Error::Input)?;
            let defaults = source.defaults().map_err(Error::Input)?;
            // The scene's PETSc options come first, so the command line's win.
            let mut all = vec![petsc_args[0].clone()];
            all.extend(defaults.petsc.iter().cloned());
            all.extend(petsc_args[1..].iter().cloned());
            let petsc = Petsc::init(world, &all)?;
            let result = solve_all(&petsc, world, &options, &source, &defaults);
            report_unused(&petsc, root)?;
            result
        }
    }
}

/// Warns about PETSc options nothing used; called even after a failure, since a misspelt
/// option is a likely cause.
fn report_unused(petsc: &Petsc, root: bool) -> Result<(), Error> {
    let unused = petsc.unused_options()?;
    if root {
        for (name, value) in unused {
            let value = value.map(|v| format!(" {v}")).unwrap_or_default();
            eprintln!("warning: PETSc option -{name}{value} was not used");
        }
    }
    Ok(())
}

/// The `mesh` command: build the lattice, print its quality, optionally draw it.
fn mesh(world: &SimpleCommunicator, options: &Options, png: Option<&Path>) -> Result<(), Error> {
    let source = scenes::open(&options.scene).map_err(Error::Input)?;
    let scene = source.build(&options.overrides).map_err(Error::Input)?;
    if world.rank() != 0 {
        return Ok(());
    }
    let q = scene.quality;
    println!(
        "{}: {} particles, {} triangles, minimum angle {:.2} deg, worst aspect ratio {:.3}, mean bond {:.4}",
        scene.name,
        q.particles,
        q.triangles,
        q.min_angle_deg,
        q.max_aspect_ratio,
        scene.lattice.mean_bond_length()
    );
    let parts: Vec<String> = scene
        .parts
        .iter()
        .map(|(k, v)| format!("{k} ({} edges)", v.len()))
        .collect();
    println!("boundary parts: {}", parts.join(", "));
    if let Some(png) = png {
        io::draw::mesh_png(png, &scene).map_err(Error::Output)?;
        println!("drawing: {}", png.display());
    }
    if let Some(json) = &options.json {
        let v = serde_json::json!({
            "scene": scene.name,
            "mesh": q,
            "mean_bond_length": scene.lattice.mean_bond_length(),
            "bond_pieces": scene.lattice.bond_pieces(),
            "parts": scene.parts.iter().map(|(k, v)| (k.clone(), v.len())).collect::<std::collections::BTreeMap<_, _>>(),
        });
        io::write_text(
            json,
            &serde_json::to_string_pretty(&v).map_err(|e| Error::Output(e.to_string()))?,
        )
        .map_err(Error::Output)?;
    }
    Ok(())
}

/// The `inspect` command (rank 0 computes and prints).
fn inspect(world: &SimpleCommunicator, options: &Options) -> Result<(), Error> {
    let source = scenes::open(&options.scene).map_err(Error::Input)?;
    let defaults = source.defaults().map_err(Error::Input)?;
    let scene = source.build(&options.overrides).map_err(Error::Input)?;
    if world.rank() != 0 {
        return Ok(());
    }
    println!(
        "{}: {} particles, {} triangles",
        scene.name,
        scene.lattice.points.len(),
        scene.lattice.triangles.len()
    );
    let all: Vec<crate::inspect::Inspection> = methods(options, &defaults)
        .into_iter()
        .map(|m| crate::inspect::inspect(&scene, m))
        .collect();
    for i in &all {
        print!("{}", crate::inspect::describe(i));
    }
    if let Some(json) = &options.json {
        let v = if all.len() == 1 {
            serde_json::to_value(&all[0])
        } else {
            serde_json::to_value(&all)
        }
        .map_err(|e| Error::Output(e.to_string()))?;
        let mut v = v;
        if let Some(o) = v.as_object_mut() {
            o.insert(
                "scene".into(),
                serde_json::Value::String(scene.name.clone()),
            );
        }
        io::write_text(
            json,
            &serde_json::to_string_pretty(&v).map_err(|e| Error::Output(e.to_string()))?,
        )
        .map_err(Error::Output)?;
    }
    Ok(())
}

fn methods(options: &Options, defaults: &Defaults) -> Vec<Method> {
    let choices = options.methods.clone().unwrap_or_else(|| {
        defaults
            .method
            .as_deref()
            .and_then(cli::parse_methods)
            .unwrap_or_else(|| cli::ALL_METHODS.to_vec())
    });
    let layout = options
        .layout
        .or_else(|| defaults.layout.as_deref().and_then(Layout::parse))
        .unwrap_or(Layout::D);
    let count = options.subsprings.or(defaults.subsprings).unwrap_or(2);
    choices
        .iter()
        .map(|m| match m {
            MethodChoice::Fem => Method::Fem,
            MethodChoice::Lsm => Method::Lsm,
            MethodChoice::Hlsm => Method::Hlsm(SubSprings { layout, count }),
        })
        .collect()
}

fn slowest(world: &SimpleCommunicator, seconds: f64) -> f64 {
    let mut max = 0.0;
    world.all_reduce_into(&seconds, &mut max, SystemOperation::max());
    max
}

/// A PETSc session with its log stages: builds scenes and solves them, for the run
/// command and for studies.
pub struct Session<'p> {
    petsc: &'p Petsc,
    world: &'p SimpleCommunicator,
    stages: Stages<'p>,
}

/// How to run one solve.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions<'a> {
    /// Folder for the result files (none: measure only).
    pub write: Option<&'a Path>,
    /// Time a second assembly.
    pub reassemble: bool,
    /// Run hlsm layouts with spurious modes anyway.
    pub allow_spurious_modes: bool,
    /// Redirect or refuse solvers that cannot handle the matrix (off only in studies of
    /// the raw behaviour).
    pub solver_guard: bool,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        RunOptions {
            write: None,
            reassemble: false,
            allow_spurious_modes: false,
            solver_guard: true,
        }
    }
}

/// A scene ready to solve: built, partitioned, indexed for probes (rank 0).
pub struct Prepared {
    /// The scene.
    pub scene: Scene,
    adjacency: crate::lattice::Adjacency,
    dist: Distribution,
    locator: Option<Locator>,
    mean_bond: f64,
    mesh_s: f64,
    partition_s: f64,
}

impl<'p> Session<'p> {
    /// Registers the log stages.
    pub fn new(petsc: &'p Petsc, world: &'p SimpleCommunicator) -> Result<Self, Error> {
        Ok(Session {
            petsc,
            world,
            stages: Stages::register(petsc)?,
        })
    }

    /// Whether this is rank 0.
    pub fn root(&self) -> bool {
        self.world.rank() == 0
    }

    /// Builds `source` with `overrides` (stage `mesh`), checks it is held, partitions it
    /// (stage `partition`).
    pub fn prepare(&self, source: &SceneSource, overrides: &Overrides) -> Result<Prepared, Error> {
        let (world, root, ranks) = (self.world, self.root(), self.world.size() as usize);
        let t = Instant::now();
        let scene = self.stages.mesh.run(|| {
            let scene = source.build(overrides).map_err(Error::Input)?;
            constraints::check_rigid_motion(&scene)
                .map_err(|e| Error::Input(format!("{}: {e}", source.source())))?;
            Ok::<_, Error>(scene)
        })?;
        let mesh_s = slowest(world, t.elapsed().as_secs_f64());
        let t = Instant::now();
        let adjacency = scene.lattice.adjacency();
        let dist = self.stages.partition.run(|| {
            let parts = if root {
                metis_parts(&adjacency, ranks).map_err(Error::Input)?
            } else {
                vec![0; scene.lattice.points.len()]
            };
            let mut buf: Vec<u32> = parts.iter().map(|&p| p as u32).collect();
            world.process_at_rank(0).broadcast_into(&mut buf[..]);
            let parts: Vec<usize> = buf.into_iter().map(|p| p as usize).collect();
            Ok::<_, Error>(Distribution::from_parts(&parts, ranks))
        })?;
        let partition_s = slowest(world, t.elapsed().as_secs_f64());
        let locator = root.then(|| Locator::new(&scene.lattice));
        let mean_bond = scene.lattice.mean_bond_length();
        Ok(Prepared {
            scene,
            adjacency,
            dist,
            locator,
            mean_bond,
            mesh_s,
            partition_s,
        })
    }

    /// The PETSc session.
    pub fn petsc(&self) -> &'p Petsc {
        self.petsc
    }

    /// Solves `prep` with `method`; rank 0 measures probes and, with `opts.write`, writes
    /// the result files into that folder. The summary is returned on rank 0.
    pub fn run(
        &self,
        prep: &Prepared,
        method: Method,
        opts: &RunOptions<'_>,
    ) -> Result<Option<summary::RunSummary>, Error> {
        let world = self.world;
        let ranks = world.size() as usize;
        let problem = Problem {
            scene: &prep.scene,
            adjacency: &prep.adjacency,
            dist: &prep.dist,
            world,
            reassemble: opts.reassemble,
            allow_spurious_modes: opts.allow_spurious_modes,
            solver_guard: opts.solver_guard,
        };
        let sol = solve::solve(self.petsc, &self.stages, &problem, method)?;
        let write = opts.write;
        let t = Instant::now();
        let written = self.stages.output.run(|| match &prep.locator {
            Some(loc) => measure(&prep.scene, &sol, ranks, loc, write)
                .map(Some)
                .map_err(Error::Output),
            None => Ok(None),
        })?;
        let timings = summary::Timings {
            mesh: prep.mesh_s,
            partition: prep.partition_s,
            assemble: slowest(world, sol.assemble_s),
            reassemble: sol.reassemble_s.map(|s| slowest(world, s)),
            solve: slowest(world, sol.solve_s),
            output: slowest(world, t.elapsed().as_secs_f64()),
            total: 0.0,
        };
        let peak = slowest(world, peak_memory_mib());
        Ok(
            written
                .map(|w| run_summary(&prep.scene, &sol, ranks, timings, peak, prep.mean_bond, w)),
        )
    }
}

fn solve_all(
    petsc: &Petsc,
    world: &SimpleCommunicator,
    options: &Options,
    source: &SceneSource,
    defaults: &Defaults,
) -> Result<(), Error> {
    let session = Session::new(petsc, world)?;
    let prep = session.prepare(source, &options.overrides)?;
    let out_dir = options.out.clone();
    if session.root() {
        std::fs::create_dir_all(&out_dir)
            .map_err(|e| Error::Output(format!("{}: {e}", out_dir.display())))?;
    }
    let mut runs = Vec::new();
    let opts = RunOptions {
        write: Some(&out_dir),
        reassemble: options.reassemble,
        allow_spurious_modes: options.allow_spurious_modes,
        solver_guard: true,
    };
    for method in methods(options, defaults) {
        runs.extend(session.run(&prep, method, &opts)?);
    }
    if session.root() {
        print_table(&runs);
        let json = options
            .json
            .clone()
            .unwrap_or_else(|| out_dir.join(format!("{}_summary.json", prep.scene.name)));
        let text = serde_json::to_string_pretty(&summary::Summary { runs })
            .map_err(|e| Error::Output(e.to_string()))?;
        io::write_text(&json, &text).map_err(Error::Output)?;
        println!("summary: {}", json.display());
    }
    Ok(())
}

/// What rank 0 wrote and measured for one method.
struct Written {
    files: Option<summary::Files>,
    probes: Vec<probes::ProbeResult>,
    body_l2_error: Option<f64>,
}

fn measure(
    scene: &Scene,
    sol: &Solution,
    ranks: usize,
    locator: &Locator,
    write: Option<&Path>,
) -> Result<Written, String> {
    let stem = format!("{}_{}", scene.name, sol.model.method.name());
    let f = fields::recover(&scene.lattice, &sol.model, &sol.dofs);
    let mut files = None;
    if let Some(dir) = write {
        let path = |name: String| dir.join(name).display().to_string();
        let h5 = path(format!("{stem}.h5"));
        io::hdf5::write(
            Path::new(&h5),
            &scene.lattice,
            &f,
            &attributes(scene, sol, ranks),
        )?;
        let xdmf = io::xdmf::describe(
            &format!("{stem}.h5"),
            scene.lattice.points.len(),
            scene.lattice.triangles.len(),
            f.general_dofs.is_some(),
        );
        let xmf = path(format!("{stem}.xmf"));
        io::write_text(Path::new(&xmf), &xdmf)?;
        files = Some(summary::Files {
            hdf5: h5,
            xdmf: xmf,
            probes_csv: vec![],
        });
    }
    let mut results = Vec::new();
    for probe in &scene.probes {
        let r = probes::sample(scene, &sol.model, &sol.dofs, &f, locator, probe);
        if let (Some(dir), Some(files)) = (write, files.as_mut()) {
            let csv = dir.join(format!("{stem}_{}.csv", probe.name));
            io::write_text(&csv, &probes::csv(&r))?;
            files.probes_csv.push(csv.display().to_string());
        }
        results.push(r);
    }
    let body_l2_error = scene
        .reference
        .as_ref()
        .and_then(|c| probes::body_l2_error(&scene.lattice, &sol.model, &sol.dofs, c));
    Ok(Written {
        files,
        probes: results,
        body_l2_error,
    })
}

fn attributes(scene: &Scene, sol: &Solution, ranks: usize) -> Vec<(String, Attr)> {
    let m = &sol.model;
    let mut a = vec![
        ("scene", Attr::Text(scene.name.clone())),
        ("method", Attr::Text(m.method.name().into())),
        ("plane", Attr::Text(m.material.plane.name().into())),
        ("E", Attr::Number(m.material.e)),
        ("nu", Attr::Number(m.material.nu)),
        ("kn", Attr::Number(m.springs.kn)),
        ("ks", Attr::Number(m.springs.ks)),
        ("alpha2d", Attr::Number(m.alpha2d)),
        ("ranks", Attr::Integer(ranks as i64)),
        ("ksp_type", Attr::Text(sol.outcome.ksp_type.clone())),
        ("pc_type", Attr::Text(sol.outcome.pc_type.clone())),
        (
            "ksp_iterations",
            Attr::Integer(sol.outcome.iterations as i64),
        ),
        ("ksp_reason", Attr::Text(sol.outcome.reason.clone())),
        ("assemble_s", Attr::Number(sol.assemble_s)),
        ("solve_s", Attr::Number(sol.solve_s)),
    ];
    if let Method::Hlsm(s) = m.method {
        a.push(("layout", Attr::Text(s.layout.name().into())));
        a.push(("subsprings", Attr::Integer(s.count as i64)));
    }
    a.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

fn headline(scene: &Scene, probes: &[probes::ProbeResult]) -> Option<summary::HeadlineSummary> {
    let name = scene.headline.as_ref()?;
    let r = probes.iter().find(|p| &p.name == name)?;
    let (value, reference) = (*r.value.first()?, (*r.reference.first()?)?);
    Some(summary::HeadlineSummary {
        name: format!("{}({},{})", r.quantity, r.x[0], r.y[0]),
        value,
        reference,
        rel_error: (value - reference) / reference.abs(),
    })
}

fn run_summary(
    scene: &Scene,
    sol: &Solution,
    ranks: usize,
    mut timings: summary::Timings,
    peak_memory_mib: f64,
    mean_bond_length: f64,
    written: Written,
) -> summary::RunSummary {
    let m = &sol.model;
    timings.total =
        timings.mesh + timings.partition + timings.assemble + timings.solve + timings.output;
    let (layout, subsprings) = match m.method {
        Method::Hlsm(s) => (Some(s.layout.name().to_string()), Some(s.count)),
        _ => (None, None),
    };
    summary::RunSummary {
        scene: scene.name.clone(),
        method: m.method.name().into(),
        layout,
        subsprings,
        plane: m.material.plane.name().into(),
        ranks,
        particles: scene.lattice.points.len(),
        triangles: scene.lattice.triangles.len(),
        bond_pieces: scene.lattice.bond_pieces(),
        mean_bond_length,
        dofs: sol.dof_count,
        nnz: sol.nnz,
        assembly_mallocs: sol.assembly_mallocs,
        e: m.material.e,
        nu: m.material.nu,
        alpha2d: m.alpha2d,
        kn: m.springs.kn,
        ks: m.springs.ks,
        negative_ks: m.springs.ks < 0.0,
        ksp: summary::KspSummary {
            ksp_type: sol.outcome.ksp_type.clone(),
            pc: sol.outcome.pc_type.clone(),
            iterations: sol.outcome.iterations,
            reason: sol.outcome.reason.clone(),
        },
        timings_s: timings,
        peak_memory_mib,
        headline: headline(scene, &written.probes),
        notes: sol.notes.clone(),
        spectrum: spectrum_summary(scene, m),
        mesh: scene.quality,
        probes: written.probes,
        body_l2_error: written.body_l2_error,
        files: written.files,
    }
}

/// Spurious modes and negative eigenvalues of the lattice's triangle matrices (the 200
/// most common shapes).
fn spectrum_summary(scene: &Scene, model: &crate::methods::Model) -> summary::SpectrumSummary {
    let (classes, total) = crate::methods::spectrum::shape_classes(&scene.lattice, model, 200);
    summary::SpectrumSummary {
        spurious_modes_per_triangle: crate::methods::spectrum::spurious_per_triangle(model),
        layout_spurious_modes: crate::methods::spectrum::layout_spurious_modes(model.method),
        shape_classes: total,
        classes_checked: classes.len(),
        triangles_with_negative_eigenvalues: classes
            .iter()
            .filter(|c| c.negative_eigenvalues > 0)
            .map(|c| c.count)
            .sum(),
        max_negative_eigenvalues: classes
            .iter()
            .map(|c| c.negative_eigenvalues)
            .max()
            .unwrap_or(0),
    }
}

/// Largest resident set of this process so far, from `/proc/self/status` (MiB).
fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map(|kib| kib / 1024.0)
        .unwrap_or(f64::NAN)
}

fn print_table(runs: &[summary::RunSummary]) {
    let Some(first) = runs.first() else { return };
    let q = &first.mesh;
    println!(
        "{} scene: {} particles, {} triangles, mean bond {:.4}, min angle {:.1} deg, {} ranks, E = {:e}, nu = {}, plane {}",
        first.scene, first.particles, first.triangles, first.mean_bond_length, q.min_angle_deg, first.ranks, first.e, first.nu, first.plane
    );
    let hname = first
        .headline
        .as_ref()
        .map(|h| h.name.clone())
        .unwrap_or_else(|| "-".into());
    println!(
        "{:<6} {:>9} {:>9} {:>6} {:>11} {:>9} {:>14} {:>12} {:>9}",
        "method",
        "particles",
        "DOFs",
        "iters",
        "assemble_s",
        "solve_s",
        hname,
        "- reference",
        "rel"
    );
    for r in runs {
        let (value, diff, rel) = match &r.headline {
            Some(h) => (
                format!("{:.6e}", h.value),
                format!("{:.3e}", h.value - h.reference),
                format!("{:+.2}%", 100.0 * h.rel_error),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        println!(
            "{:<6} {:>9} {:>9} {:>6} {:>11.3} {:>9.3} {:>14} {:>12} {:>9}",
            r.method,
            r.particles,
            r.dofs,
            r.ksp.iterations,
            r.timings_s.assemble,
            r.timings_s.solve,
            value,
            diff,
            rel
        );
        if r.negative_ks {
            println!(
                "       note: ks = {:.4e} < 0 for nu = {} (plane {}): negative shear springs",
                r.ks, r.nu, r.plane
            );
        }
        for n in &r.notes {
            println!("       note: {n}");
        }
    }
    if let Some(h) = &first.headline {
        println!("reference {}: {:.4e}", h.name, h.reference);
    }
    for r in runs {
        let errors: Vec<String> = r
            .probes
            .iter()
            .filter_map(|p| {
                p.rel_l2_error
                    .filter(|_| p.x.len() > 1)
                    .map(|e| format!("{} {:.3}%", p.name, 100.0 * e))
            })
            .chain(
                r.body_l2_error
                    .map(|e| format!("body L2 {:.3}%", 100.0 * e)),
            )
            .collect();
        if !errors.is_empty() {
            println!("{:<6} L2 errors: {}", r.method, errors.join(", "));
        }
    }
}
