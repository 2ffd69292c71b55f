//! The program: parse the command line, build the scene, then per method partition,
//! assemble, solve and write results; rank 0 prints the table.

use crate::cli::{self, Command, MethodChoice, Options};
use crate::error::Error;
use crate::fields;
use crate::io::{self, hdf5::Attr, summary};
use crate::methods::hlsm::SubSprings;
use crate::methods::Method;
use crate::partition::{metis_parts, Distribution};
use crate::petsc::Petsc;
use crate::scenes::{beam, Scene};
use crate::solve::{self, constraints, Problem, Solution, Stages};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs hlsm-par with `args` (program name first) on `world`.
pub fn run(world: &SimpleCommunicator, args: &[String]) -> Result<(), Error> {
    let root = world.rank() == 0;
    let (options, petsc_args) = match cli::parse(args).map_err(Error::Input)? {
        Command::Help => {
            if root {
                println!("{}", cli::HELP);
            }
            return Ok(());
        }
        Command::Run {
            options,
            petsc_args,
        } => (options, petsc_args),
    };
    let petsc = Petsc::init(world, &petsc_args)?;
    let result = solve_all(&petsc, world, &options);
    // Report unused options even after a failure: a misspelt option is a likely cause.
    let unused = petsc.unused_options()?;
    if root {
        for (name, value) in unused {
            let value = value.map(|v| format!(" {v}")).unwrap_or_default();
            eprintln!("warning: PETSc option -{name}{value} was not used");
        }
    }
    result
}

fn methods(options: &Options) -> Vec<Method> {
    options
        .methods
        .iter()
        .map(|m| match m {
            MethodChoice::Fem => Method::Fem,
            MethodChoice::Lsm => Method::Lsm,
            MethodChoice::Hlsm => Method::Hlsm(SubSprings {
                layout: options.layout,
                count: options.subsprings,
            }),
        })
        .collect()
}

fn slowest(world: &SimpleCommunicator, seconds: f64) -> f64 {
    let mut max = 0.0;
    world.all_reduce_into(&seconds, &mut max, SystemOperation::max());
    max
}

fn solve_all(petsc: &Petsc, world: &SimpleCommunicator, options: &Options) -> Result<(), Error> {
    let stages = Stages::register(petsc)?;
    let (ranks, root) = (world.size() as usize, world.rank() == 0);

    let t = Instant::now();
    let scene = stages.mesh.run(|| {
        let material = crate::methods::material::Material {
            e: options.young,
            nu: options.nu,
            plane: options.plane,
        };
        let scene = beam::scene(options.lattice_size, material).map_err(Error::Input)?;
        constraints::check_rigid_motion(&scene).map_err(Error::Input)?;
        Ok::<_, Error>(scene)
    })?;
    let mesh_s = slowest(world, t.elapsed().as_secs_f64());

    let t = Instant::now();
    let adjacency = scene.lattice.adjacency();
    let dist = stages.partition.run(|| {
        let mut parts = if root {
            metis_parts(&adjacency, ranks).map_err(Error::Input)?
        } else {
            vec![0; scene.lattice.points.len()]
        };
        let mut buf: Vec<u32> = parts.iter().map(|&p| p as u32).collect();
        world.process_at_rank(0).broadcast_into(&mut buf[..]);
        parts = buf.into_iter().map(|p| p as usize).collect();
        Ok::<_, Error>(Distribution::from_parts(&parts, ranks))
    })?;
    let partition_s = slowest(world, t.elapsed().as_secs_f64());

    let out_dir = options.out.clone();
    if root {
        std::fs::create_dir_all(&out_dir)
            .map_err(|e| Error::Output(format!("{}: {e}", out_dir.display())))?;
    }
    let problem = Problem {
        scene: &scene,
        adjacency: &adjacency,
        dist: &dist,
        world,
    };
    let mut runs = Vec::new();
    for method in methods(options) {
        let sol = solve::solve(petsc, &stages, &problem, method)?;
        let t = Instant::now();
        let files = stages.output.run(|| {
            if root {
                write_results(&out_dir, &scene, &sol, ranks).map_err(Error::Output)
            } else {
                Ok(files_for(&out_dir, &scene, method))
            }
        })?;
        let output_s = slowest(world, t.elapsed().as_secs_f64());
        let timings = summary::Timings {
            mesh: mesh_s,
            partition: partition_s,
            assemble: slowest(world, sol.assemble_s),
            solve: slowest(world, sol.solve_s),
            output: output_s,
            total: 0.0,
        };
        let peak = slowest(world, peak_memory_mib());
        runs.push(run_summary(&scene, &sol, ranks, timings, peak, files));
    }
    if root {
        print_table(&runs);
        let json = options
            .json
            .clone()
            .unwrap_or_else(|| out_dir.join(format!("{}_summary.json", scene.name)));
        let text = serde_json::to_string_pretty(&summary::Summary { runs })
            .map_err(|e| Error::Output(e.to_string()))?;
        io::write_text(&json, &text).map_err(Error::Output)?;
        println!("summary: {}", json.display());
    }
    Ok(())
}

fn files_for(dir: &Path, scene: &Scene, method: Method) -> summary::Files {
    let stem = format!("{}_{}", scene.name, method.name());
    let path = |ext: &str| dir.join(format!("{stem}.{ext}")).display().to_string();
    summary::Files {
        hdf5: path("h5"),
        xdmf: path("xmf"),
    }
}

fn write_results(
    dir: &Path,
    scene: &Scene,
    sol: &Solution,
    ranks: usize,
) -> Result<summary::Files, String> {
    let files = files_for(dir, scene, sol.model.method);
    let f = fields::recover(&scene.lattice, &sol.model, &sol.dofs);
    io::hdf5::write(
        Path::new(&files.hdf5),
        &scene.lattice,
        &f,
        &attributes(scene, sol, ranks),
    )?;
    let h5_name = PathBuf::from(&files.hdf5)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let xdmf = io::xdmf::describe(
        &h5_name,
        scene.lattice.points.len(),
        scene.lattice.triangles.len(),
        f.general_dofs.is_some(),
    );
    io::write_text(Path::new(&files.xdmf), &xdmf)?;
    Ok(files)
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

fn run_summary(
    scene: &Scene,
    sol: &Solution,
    ranks: usize,
    mut timings: summary::Timings,
    peak_memory_mib: f64,
    files: summary::Files,
) -> summary::RunSummary {
    let m = &sol.model;
    let bs = m.method.dofs_per_particle();
    let h = &scene.headline;
    let value = sol.dofs[h.particle * bs + h.component];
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
        mean_bond_length: scene.lattice.mean_bond_length(),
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
        headline: summary::HeadlineSummary {
            name: h.name.clone(),
            value,
            reference: h.reference,
            rel_error: (value - h.reference) / h.reference.abs(),
        },
        files,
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
    println!(
        "{} scene: {} particles, {} triangles, mean bond {:.4} m, {} ranks, E = {:e}, nu = {}, plane {}",
        first.scene, first.particles, first.triangles, first.mean_bond_length, first.ranks, first.e, first.nu, first.plane
    );
    println!(
        "{:<6} {:>9} {:>9} {:>6} {:>11} {:>9} {:>14} {:>12} {:>9}",
        "method",
        "particles",
        "DOFs",
        "iters",
        "assemble_s",
        "solve_s",
        first.headline.name,
        "- reference",
        "rel"
    );
    for r in runs {
        let h = &r.headline;
        println!(
            "{:<6} {:>9} {:>9} {:>6} {:>11.3} {:>9.3} {:>14.6e} {:>12.3e} {:>+8.2}%",
            r.method,
            r.particles,
            r.dofs,
            r.ksp.iterations,
            r.timings_s.assemble,
            r.timings_s.solve,
            h.value,
            h.value - h.reference,
            100.0 * h.rel_error
        );
        if r.negative_ks {
            println!(
                "       note: ks = {:.4e} < 0 for nu = {} (plane {}): the springs are indefinite",
                r.ks, r.nu, r.plane
            );
        }
    }
    println!(
        "reference: Euler-Bernoulli {:.4e} m (ignores shear; the 2D answer is a few % larger)",
        first.headline.reference
    );
}
