//! The program's commands: run (build the scene, then per method partition, assemble,
//! solve and write results; rank 0 prints the table), mesh, inspect and study.

use crate::cli::{self, Command, MethodChoice, Options};
use crate::error::Error;
use crate::io::{self, summary};
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::Method;
use crate::petsc::Petsc;
use crate::scenes::{self, file::SceneSource, Defaults};
use crate::session::{RunOptions, Session};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::Path;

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
    let mean_bond = scene.lattice.mean_bond_length();
    println!(
        "{}: {} particles, {} triangles, minimum angle {:.2} deg, worst aspect ratio {:.3}, mean bond {:.4}",
        scene.name,
        q.particles,
        q.triangles,
        q.min_angle_deg,
        q.max_aspect_ratio,
        mean_bond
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
            "mean_bond_length": mean_bond,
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
