//! A PETSc session that builds, partitions and solves scenes, and turns each solve into
//! its run summary (probes, errors, timings): shared by the run command and the studies.

use crate::error::{agree, Error};
use crate::fields;
use crate::io::{self, hdf5::Attr, summary};
use crate::methods::Method;
use crate::names::Named;
use crate::partition::{self, Distribution, Partitioner, Quality};
use crate::petsc::Petsc;
use crate::probes::{self, Locator};
use crate::scenes::{file::Overrides, file::SceneSource, Scene};
use crate::solve::timer::{peak_memory_mib, Phase, Timer};
use crate::solve::{self, Problem, Solution};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::path::Path;

/// Whether PT-Scotch can run in this process (bad input if not, on every rank).
fn ptscotch_usable() -> Result<(), Error> {
    let refuse = |why: &str| {
        Err(Error::Input(format!(
            "--partitioner ptscotch: {why}: use metis or geometric"
        )))
    };
    if crate::petsc::INDEX_BITS != 32 {
        // Measured: PT-Scotch fails in its graph gather ("communication error").
        return refuse(
            "Debian's 64-bit-index PETSc links the 32-bit PT-Scotch, which fails on its graphs",
        );
    }
    // Debian's PT-Scotch is threaded: without MPI_THREAD_MULTIPLE it crashes or hangs on
    // 4 or more ranks.
    if mpi::environment::threading_support() != mpi::Threading::Multiple {
        return refuse("PT-Scotch needs MPI_THREAD_MULTIPLE, which this MPI did not grant");
    }
    Ok(())
}

/// Every rank's block of parts (`partition::block` of `n`), joined on every rank.
fn all_gather_parts(world: &SimpleCommunicator, local: &[usize], n: usize) -> Vec<usize> {
    let ranks = world.size() as usize;
    let counts: Vec<i32> = (0..ranks)
        .map(|r| partition::block(n, ranks, r).len() as i32)
        .collect();
    let displs: Vec<i32> = (0..ranks)
        .map(|r| partition::block(n, ranks, r).start as i32)
        .collect();
    let mine: Vec<u32> = local.iter().map(|&p| p as u32).collect();
    let mut all = vec![0u32; n];
    let mut part = mpi::datatype::PartitionMut::new(&mut all[..], counts, displs);
    world.all_gather_varcount_into(&mine[..], &mut part);
    all.into_iter().map(|p| p as usize).collect()
}

pub(crate) fn slowest(world: &SimpleCommunicator, seconds: f64) -> f64 {
    let mut max = 0.0;
    world.all_reduce_into(&seconds, &mut max, SystemOperation::max());
    max
}

/// A PETSc session with its log stages: builds scenes and solves them, for the run
/// command and for studies.
pub struct Session<'p> {
    petsc: &'p Petsc,
    world: &'p SimpleCommunicator,
    timer: Timer<'p>,
    partitioner: Partitioner,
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
    /// Mean bond length.
    pub mean_bond: f64,
    /// How the particles were split, and how well.
    pub partition: summary::PartitionSummary,
    adjacency: crate::lattice::Adjacency,
    dist: Distribution,
    locator: Option<Locator>,
    mesh_s: f64,
    partition_s: f64,
    distribute_s: f64,
    /// Peak memory of the largest rank at the end of mesh, partition, distribute (MiB).
    memory_mib: [f64; 3],
}

impl<'p> Session<'p> {
    /// Registers the log stages.
    pub fn new(petsc: &'p Petsc, world: &'p SimpleCommunicator) -> Result<Self, Error> {
        Ok(Session {
            petsc,
            world,
            timer: Timer::register(petsc)?,
            partitioner: Partitioner::default(),
        })
    }

    /// The same session splitting particles with `partitioner`.
    pub fn with_partitioner(mut self, partitioner: Partitioner) -> Self {
        self.partitioner = partitioner;
        self
    }

    /// Whether this is rank 0.
    pub fn root(&self) -> bool {
        self.world.rank() == 0
    }

    /// Builds `source` with `overrides` (stage `mesh`), checks it is held, partitions it
    /// (stage `partition`).
    pub fn prepare(&self, source: &SceneSource, overrides: &Overrides) -> Result<Prepared, Error> {
        let (world, root, ranks) = (self.world, self.root(), self.world.size() as usize);
        let scene = {
            let _t = self.timer.scope(Phase::Mesh)?;
            let scene = source
                .build(overrides)
                .map_err(Error::Input)
                .and_then(|scene| {
                    crate::scenes::held::check_rigid_motion(&scene)
                        .map_err(|e| Error::Input(format!("{}: {e}", source.source())))?;
                    Ok(scene)
                });
            agree(world, scene)?
        };
        let mesh_s = slowest(world, self.timer.take(Phase::Mesh));
        let (adjacency, parts, partitioner) = {
            let _t = self.timer.scope(Phase::Partition)?;
            let adjacency = scene.lattice.adjacency();
            let (parts, partitioner) = self.parts(&scene, &adjacency, ranks)?;
            (adjacency, parts, partitioner)
        };
        let partition_s = slowest(world, self.timer.take(Phase::Partition));
        let (dist, quality) = {
            let _t = self.timer.scope(Phase::Distribute)?;
            (
                Distribution::from_parts(&parts, ranks),
                Quality::of(&adjacency, &parts, ranks),
            )
        };
        drop(parts);
        let distribute_s = slowest(world, self.timer.take(Phase::Distribute));
        let memory_mib = [Phase::Mesh, Phase::Partition, Phase::Distribute]
            .map(|p| slowest(world, self.timer.peak_mib(p)));
        let mean_bond = scene.lattice.mean_bond_length();
        let locator = root.then(|| Locator::new(&scene.lattice, mean_bond));
        Ok(Prepared {
            scene,
            partition: summary::PartitionSummary {
                partitioner,
                quality,
            },
            adjacency,
            dist,
            locator,
            mean_bond,
            mesh_s,
            partition_s,
            distribute_s,
            memory_mib,
        })
    }

    /// The part of every particle (the same on every rank) and the name of the
    /// partitioner that made them.
    fn parts(
        &self,
        scene: &Scene,
        adjacency: &crate::lattice::Adjacency,
        ranks: usize,
    ) -> Result<(Vec<usize>, String), Error> {
        let world = self.world;
        let n = scene.lattice.points.len();
        if n < ranks {
            return agree(
                world,
                Err(Error::Input(format!(
                    "{n} particles cannot be split over {ranks} ranks"
                ))),
            );
        }
        let name = self.partitioner.name().to_string();
        let parts = match self.partitioner {
            Partitioner::Metis => {
                // METIS runs on rank 0; its verdict reaches every rank.
                let parts = if self.root() {
                    partition::metis_parts(adjacency, ranks).map_err(Error::Input)
                } else {
                    Ok(vec![0; n])
                };
                let parts = agree(world, parts)?;
                let mut buf: Vec<u32> = parts.iter().map(|&p| p as u32).collect();
                world.process_at_rank(0).broadcast_into(&mut buf[..]);
                return Ok((buf.into_iter().map(|p| p as usize).collect(), name));
            }
            // The same on every rank: it reads only the coordinates.
            Partitioner::Geometric => partition::geometric_parts(&scene.lattice.points, ranks),
            Partitioner::PtScotch => {
                agree(world, ptscotch_usable())?;
                let rows = partition::block(n, ranks, world.rank() as usize);
                let (offsets, neighbours) = partition::graph_rows(adjacency, rows);
                let graph = crate::petsc::GraphRows {
                    offsets: &offsets,
                    neighbours: &neighbours,
                    global_vertices: n,
                };
                let result = crate::petsc::partition_graph(self.petsc, &graph, ranks, "ptscotch");
                let (local, ran) = agree(world, result.map_err(Error::from))?;
                return Ok((all_gather_parts(world, &local, n), ran));
            }
        };
        Ok((parts, name))
    }

    /// The communicator.
    pub fn world(&self) -> &'p SimpleCommunicator {
        self.world
    }

    /// The problem of `prep` as the solver sees it.
    pub fn problem<'a>(
        &self,
        prep: &'a Prepared,
        opts: &RunOptions<'_>,
    ) -> Problem<'a, SimpleCommunicator>
    where
        'p: 'a,
    {
        Problem {
            scene: &prep.scene,
            adjacency: &prep.adjacency,
            dist: &prep.dist,
            world: self.world,
            reassemble: opts.reassemble,
            allow_spurious_modes: opts.allow_spurious_modes,
            solver_guard: opts.solver_guard,
        }
    }

    /// The PETSc session.
    pub fn petsc(&self) -> &'p Petsc {
        self.petsc
    }

    /// The guards' verdict on solving `prep` with `method` (bad input: a refused layout,
    /// an explicit CG on an indefinite matrix), before anything is solved or written.
    pub fn check(
        &self,
        prep: &Prepared,
        method: Method,
        opts: &RunOptions<'_>,
    ) -> Result<(), Error> {
        let model = prep.scene.model(method);
        solve::guards::spurious_modes(&model, opts.allow_spurious_modes)?;
        if opts.solver_guard {
            let ksp = self.petsc.option("-ksp_type")?;
            let explicit = ksp.is_some();
            let ksp = ksp.unwrap_or_else(|| solve::DEFAULT_KSP.to_string());
            solve::guards::krylov_for(&model, &ksp, explicit)?;
        }
        Ok(())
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
        let problem = self.problem(prep, opts);
        let sol = solve::solve(self.petsc, &self.timer, &problem, method)?;
        let written = {
            let _t = self.timer.scope(Phase::Output)?;
            self.output(prep, &sol, opts.write)?
        };
        let timings = summary::Timings {
            mesh: prep.mesh_s,
            partition: prep.partition_s,
            distribute: prep.distribute_s,
            assemble: slowest(world, sol.assemble_s),
            reassemble: sol.reassemble_s.map(|s| slowest(world, s)),
            solve: slowest(world, sol.solve_s),
            setup: slowest(world, sol.setup_s),
            output: slowest(world, self.timer.take(Phase::Output)),
            total: 0.0,
        };
        let [mesh, partition, distribute] = prep.memory_mib;
        let memory = summary::PhaseMemory {
            mesh,
            partition,
            distribute,
            assemble: slowest(world, sol.memory_mib[0]),
            solve: slowest(world, sol.memory_mib[1]),
            output: slowest(world, self.timer.peak_mib(Phase::Output)),
        };
        let peak = slowest(world, peak_memory_mib());
        Ok(written.map(|w| {
            let mut r = run_summary(&prep.scene, &sol, ranks, timings, peak, prep.mean_bond, w);
            r.memory_mib = memory;
            r.partition = Some(prep.partition.clone());
            r
        }))
    }
}

impl Session<'_> {
    /// Every rank writes its rows of the HDF5 file; rank 0 measures the probes and, with
    /// `write`, writes the other files and renames them all into place. Rank 0 gets what
    /// it wrote and measured.
    fn output(
        &self,
        prep: &Prepared,
        sol: &Solution,
        write: Option<&Path>,
    ) -> Result<Option<Written>, Error> {
        let world = self.world;
        let scene = &prep.scene;
        let whole = prep
            .locator
            .as_ref()
            .map(|_| fields::recover(&scene.lattice, &sol.model, &sol.dofs, scene.recovery));
        let h5 = match write {
            Some(dir) => Some(self.write_hdf5(prep, sol, whole.as_ref(), dir)?),
            None => None,
        };
        let written = match (&prep.locator, whole) {
            (Some(loc), Some(f)) => measure(scene, sol, loc, &f, write, h5).map(Some),
            _ => Ok(None),
        };
        agree(world, written.map_err(Error::Output))
    }

    /// The HDF5 result file under a temporary name, written by every rank (its block of
    /// the rows; `whole` holds rank 0's fields); returns the temporary and final paths.
    fn write_hdf5(
        &self,
        prep: &Prepared,
        sol: &Solution,
        whole: Option<&fields::Fields>,
        dir: &Path,
    ) -> Result<(std::path::PathBuf, std::path::PathBuf), Error> {
        let world = self.world;
        let (scene, ranks, rank) = (&prep.scene, world.size() as usize, world.rank() as usize);
        let lattice = &scene.lattice;
        let rows = io::hdf5::Rows {
            points: partition::block(lattice.points.len(), ranks, rank),
            triangles: partition::block(lattice.triangles.len(), ranks, rank),
        };
        let mine = match whole {
            Some(f) => f.rows(rows.points.clone()),
            None => fields::recover_rows(
                lattice,
                &sol.model,
                &sol.dofs,
                scene.recovery,
                rows.points.clone(),
            ),
        };
        let path = dir.join(format!("{}_{}.h5", scene.name, sol.model.method.name()));
        let mut id = std::process::id();
        world.process_at_rank(0).broadcast_into(&mut id);
        let tmp = io::temporary_name_for(&path, id);
        let seconds = [slowest(world, sol.assemble_s), slowest(world, sol.solve_s)];
        let attrs = attributes(scene, sol, ranks, seconds);
        let result = io::hdf5::write_parallel(world, &tmp, lattice, &rows, &mine, &attrs);
        let result = agree(world, result.map_err(Error::Output));
        if result.is_err() && self.root() {
            let _ = std::fs::remove_file(&tmp);
        }
        result.map(|()| (tmp, path))
    }
}

/// What rank 0 wrote and measured for one method.
struct Written {
    files: Option<summary::Files>,
    probes: Vec<probes::ProbeResult>,
    body_l2_error: Option<f64>,
}

/// Rank 0's probes and errors, and with `write` its result files (the HDF5 file
/// `h5`, written already, renamed with them).
fn measure(
    scene: &Scene,
    sol: &Solution,
    locator: &Locator,
    f: &fields::Fields,
    write: Option<&Path>,
    h5: Option<(std::path::PathBuf, std::path::PathBuf)>,
) -> Result<Written, String> {
    let stem = format!("{}_{}", scene.name, sol.model.method.name());
    let forces = solve::loads::nodal_forces(scene, sol.model.method);
    let probes: Vec<probes::ProbeResult> = scene
        .probes
        .iter()
        .map(|p| probes::sample(scene, &sol.model, &sol.dofs, f, locator, p, &forces))
        .collect();
    let body_l2_error = scene
        .reference
        .as_ref()
        .and_then(|c| probes::body_l2_error(&scene.lattice, &sol.model, &sol.dofs, c));
    let files = match (write, h5) {
        (Some(dir), Some(h5)) => Some(write_files(scene, f, &probes, dir, &stem, h5)?),
        _ => None,
    };
    Ok(Written {
        files,
        probes,
        body_l2_error,
    })
}

/// One method's result files (the HDF5 file `(temporary, final)`, written already, the
/// XDMF, a CSV per probe), renamed into place together.
fn write_files(
    scene: &Scene,
    f: &fields::Fields,
    probes: &[probes::ProbeResult],
    dir: &Path,
    stem: &str,
    (h5_tmp, h5): (std::path::PathBuf, std::path::PathBuf),
) -> Result<summary::Files, String> {
    let path = |name: String| dir.join(name);
    let mut set = io::FileSet::new();
    set.adopt(h5_tmp, &h5);
    let xdmf = io::xdmf::describe(
        &format!("{stem}.h5"),
        scene.lattice.points.len(),
        scene.lattice.triangles.len(),
        f.general_dofs.is_some(),
    );
    let xmf = path(format!("{stem}.xmf"));
    set.text(&xmf, &xdmf)?;
    let mut csvs = Vec::new();
    for r in probes {
        let csv = path(format!("{stem}_{}.csv", r.name));
        set.text(&csv, &probes::csv(r))?;
        csvs.push(csv.display().to_string());
    }
    set.commit()?;
    Ok(summary::Files {
        hdf5: h5.display().to_string(),
        xdmf: xmf.display().to_string(),
        probes_csv: csvs,
    })
}

/// The root attributes, the same on every rank (`seconds`: the slowest rank's assembly
/// and solve).
fn attributes(
    scene: &Scene,
    sol: &Solution,
    ranks: usize,
    [assemble_s, solve_s]: [f64; 2],
) -> Vec<(String, Attr)> {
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
        ("calibration", Attr::Text(scene.calibration.name().into())),
        ("strain_recovery", Attr::Text(scene.recovery.name().into())),
        ("ksp_type", Attr::Text(sol.outcome.ksp_type.clone())),
        ("pc_type", Attr::Text(sol.outcome.pc_type.clone())),
        (
            "ksp_iterations",
            Attr::Integer(sol.outcome.iterations as i64),
        ),
        ("ksp_reason", Attr::Text(sol.outcome.reason.clone())),
        ("assemble_s", Attr::Number(assemble_s)),
        ("solve_s", Attr::Number(solve_s)),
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
    timings.total = timings.mesh
        + timings.partition
        + timings.distribute
        + timings.assemble
        + timings.solve
        + timings.output;
    let (layout, subsprings) = match m.method {
        Method::Hlsm(s) => (Some(s.layout.name().to_string()), Some(s.count)),
        _ => (None, None),
    };
    let fit = (scene.calibration == crate::methods::calibration::Calibration::Triangle
        && m.method != Method::Fem)
        .then(|| {
            let l = &scene.lattice;
            crate::methods::calibration::FitCounts::of(
                (0..l.triangles.len()).map(|t| l.triangle(t)),
                &m.material.d_matrix_tensor_shear(),
            )
        });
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
        negative_ks: fit.map_or(m.springs.ks < 0.0, |f| f.negative > 0),
        ksp: summary::KspSummary {
            ksp_type: sol.outcome.ksp_type.clone(),
            pc: sol.outcome.pc_type.clone(),
            iterations: sol.outcome.iterations,
            reason: sol.outcome.reason.clone(),
        },
        timings_s: timings,
        peak_memory_mib,
        memory_mib: summary::PhaseMemory::default(),
        partition: None,
        petsc_index_bits: crate::petsc::INDEX_BITS,
        calibration: crate::names::Named::name(scene.calibration).into(),
        recovery: crate::names::Named::name(scene.recovery).into(),
        fit,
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
    let (classes, total) = crate::inspect::shape_classes(&scene.lattice, model, 200);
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

/// Removes a failed method's result files from an earlier run, so the folder never mixes
/// this run's results with older ones.
pub fn remove_results(out: &Path, scene: &Scene, method: Method) {
    let stem = format!("{}_{}", scene.name, method.name());
    let mut names = vec![format!("{stem}.h5"), format!("{stem}.xmf")];
    names.extend(
        scene
            .probes
            .iter()
            .map(|p| format!("{stem}_{}.csv", p.name)),
    );
    for n in names {
        let _ = std::fs::remove_file(out.join(n));
    }
}
