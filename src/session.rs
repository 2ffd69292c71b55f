//! A PETSc session that builds, partitions and solves scenes, and turns each solve into
//! its run summary (probes, errors, timings): shared by the run command and the studies.

use crate::error::{agree, Error};
use crate::fields::{self, Fields};
use crate::inspect::{ShapeCount, Shapes};
use crate::io::{self, hdf5::Attr, summary};
use crate::lattice::{Figures, LatticeId};
use crate::methods::{Method, Model};
use crate::names::Named;
use crate::partition::{self, local::LocalLattice, Distribution, Ordering, Partitioner, Quality};
use crate::petsc::Petsc;
use crate::probes::{self, Locator};
use crate::scenes::{file::Overrides, file::SceneSource, ProbeShape, Scene};
use crate::solve::exchange::{self, Halo};
use crate::solve::timer::{peak_memory_mib, Phase, Timer};
use crate::solve::{self, constraints::Bodies, Problem, Solution};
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
    ordering: Ordering,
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

/// A scene ready to solve: built, partitioned, and cut into this rank's part.
pub struct Prepared {
    /// The scene. Its lattice is whole only on [`Session::prepare_whole`]; otherwise it
    /// is freed and each rank keeps its part.
    pub scene: Scene,
    /// Where the scene came from (its file, or the built-in scene's name), as errors
    /// name it.
    pub source_name: String,
    /// Mean bond length.
    pub mean_bond: f64,
    /// How the particles were split, and how well.
    pub partition: summary::PartitionSummary,
    /// The whole lattice's figures.
    pub figures: Figures,
    /// A fracture test's whole lattice's [`Lattice::id`](crate::lattice::Lattice::id),
    /// which ties its checkpoints to it, on every rank.
    pub lattice_id: Option<LatticeId>,
    local: LocalLattice,
    halo: Halo,
    firsts: Vec<usize>,
    /// The triangle shapes for the summary's spectra (rank 0), counted by the first
    /// output (stage `output`: they are only for the summary).
    shapes: std::cell::OnceCell<Option<Shapes>>,
    mesh_s: f64,
    partition_s: f64,
    distribute_s: f64,
    /// Peak memory of the largest rank at the end of mesh, partition, distribute (MiB).
    memory_mib: [f64; 3],
    /// Resident memory of the largest rank at the end of the same phases (MiB).
    resident_mib: [f64; 3],
}

impl Prepared {
    /// The model of `method` on this lattice.
    pub fn model(&self, method: Method) -> Model {
        self.scene.model_with(method, self.figures.alpha2d)
    }

    /// This rank's block of a result file's mesh rows (original order): the particles'
    /// coordinates from their owners, the triangles from the ranks that assemble them.
    /// Every rank calls it.
    pub fn mesh_rows<C: Communicator>(&self, world: &C) -> io::hdf5::MeshRows {
        let (local, figures) = (&self.local, &self.figures);
        let keys = &local.original[..local.owned];
        let owned: Vec<f64> = local.lattice.points[..local.owned]
            .iter()
            .flatten()
            .copied()
            .collect();
        let points = exchange::to_blocks(world, figures.particles, keys, &owned, 2);
        let triangle_keys: Vec<usize> = local
            .counted
            .iter()
            .map(|&t| local.original_triangle[t])
            .collect();
        let vertices: Vec<i64> = local
            .counted
            .iter()
            .flat_map(|&t| local.lattice.triangles[t].map(|k| local.original[k] as i64))
            .collect();
        let (ranks, rank) = (world.size() as usize, world.rank() as usize);
        io::hdf5::MeshRows {
            particles: figures.particles,
            triangles: figures.triangles,
            first_point: partition::block(figures.particles, ranks, rank).start,
            points,
            first_triangle: partition::block(figures.triangles, ranks, rank).start,
            vertices: exchange::to_blocks(world, figures.triangles, &triangle_keys, &vertices, 3),
        }
    }
}

impl<'p> Session<'p> {
    /// Registers the log stages.
    pub fn new(petsc: &'p Petsc, world: &'p SimpleCommunicator) -> Result<Self, Error> {
        Ok(Session {
            petsc,
            world,
            timer: Timer::register(petsc)?,
            partitioner: Partitioner::default(),
            ordering: Ordering::default(),
        })
    }

    /// The same session splitting particles with `partitioner` and ordering each part's
    /// particles in `ordering`.
    pub fn with_partitioner(mut self, partitioner: Partitioner, ordering: Ordering) -> Self {
        self.partitioner = partitioner;
        self.ordering = ordering;
        self
    }

    /// Whether this is rank 0.
    pub fn root(&self) -> bool {
        self.world.rank() == 0
    }

    /// Builds `source` with `overrides` (stage `mesh`), checks it is held, partitions it
    /// (stage `partition`) and keeps this rank's part (stage `distribute`). The whole
    /// lattice is freed, unless the scene is a fracture test.
    pub fn prepare(&self, source: &SceneSource, overrides: &Overrides) -> Result<Prepared, Error> {
        self.prepare_keeping(source, overrides, false)
    }

    /// [`Session::prepare`] keeping the whole lattice on every rank (for studies that
    /// inspect it).
    pub fn prepare_whole(
        &self,
        source: &SceneSource,
        overrides: &Overrides,
    ) -> Result<Prepared, Error> {
        self.prepare_keeping(source, overrides, true)
    }

    fn prepare_keeping(
        &self,
        source: &SceneSource,
        overrides: &Overrides,
        whole: bool,
    ) -> Result<Prepared, Error> {
        let (world, ranks) = (self.world, self.world.size() as usize);
        let mut scene = {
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
        let (local, halo, quality, figures, firsts, lattice_id) = {
            let _t = self.timer.scope(Phase::Distribute)?;
            let dist = Distribution::new(&parts, ranks, self.ordering, &adjacency);
            let quality = Quality::of(&adjacency, &parts, ranks);
            let figures = Figures::of(&scene.lattice, &adjacency);
            drop((parts, adjacency));
            let local = LocalLattice::extract(&scene.lattice, &dist, world.rank() as usize);
            let halo = Halo::new(world, &local, &dist);
            let firsts = Bodies::of_scene(&scene).firsts();
            let lattice_id = scene.fracture.is_some().then(|| scene.lattice.id());
            if !whole {
                scene.lattice = crate::lattice::Lattice::default();
            }
            // What the whole lattice and its graph held goes back to the system, not
            // only to the allocator (README, Scaling).
            crate::petsc::return_free_heap();
            (local, halo, quality, figures, firsts, lattice_id)
        };
        let distribute_s = slowest(world, self.timer.take(Phase::Distribute));
        let memory_mib = [Phase::Mesh, Phase::Partition, Phase::Distribute]
            .map(|p| slowest(world, self.timer.peak_mib(p)));
        let resident_mib = [Phase::Mesh, Phase::Partition, Phase::Distribute]
            .map(|p| slowest(world, self.timer.resident_mib(p)));
        Ok(Prepared {
            scene,
            source_name: source.source().to_string(),
            partition: summary::PartitionSummary {
                partitioner,
                ordering: self.ordering.name().into(),
                quality,
            },
            mean_bond: figures.mean_bond,
            figures,
            lattice_id,
            local,
            halo,
            firsts,
            shapes: std::cell::OnceCell::new(),
            mesh_s,
            partition_s,
            distribute_s,
            memory_mib,
            resident_mib,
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
                let result = crate::petsc::partition_graph(self.petsc, &graph, ranks, "ptscotch")
                    .map_err(|e| match crate::solve::REFUSED_VALUE.contains(&e.code) {
                        // A type or value of -mat_partitioning_* that PETSc does not know
                        // (an imbalance of 5 was blamed on -mat_partitioning_type, not
                        // given).
                        true => Error::Input(format!(
                            "--partitioner ptscotch: PETSc refused the partitioning options {}: {}",
                            partitioning_options(self.petsc),
                            e.message
                        )),
                        false => e.into(),
                    });
                let (local, ran) = agree(world, result)?;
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
            figures: &prep.figures,
            local: &prep.local,
            halo: &prep.halo,
            firsts: &prep.firsts,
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

    /// The phases' timer and log stages.
    pub fn timer(&self) -> &Timer<'p> {
        &self.timer
    }

    /// The guards' verdict on solving `prep` with `method` (bad input: a refused layout,
    /// an explicit CG on an indefinite matrix, loads that do no work), before anything is
    /// solved or written.
    pub fn check(
        &self,
        prep: &Prepared,
        method: Method,
        opts: &RunOptions<'_>,
    ) -> Result<(), Error> {
        // Collective, so first: the checks below may fail on some ranks only.
        let loads = self.loads_do_work(prep, method);
        let model = prep.model(method);
        solve::guards::spurious_modes(&model, opts.allow_spurious_modes)?;
        if opts.solver_guard {
            let ksp = self.petsc.option("-ksp_type")?;
            let explicit = ksp.is_some();
            let ksp = ksp.unwrap_or_else(|| solve::DEFAULT_KSP.to_string());
            solve::guards::krylov_for(&model, &ksp, explicit)?;
        }
        self.blocks_fit(prep)?;
        loads
    }

    /// Bad input if the scene's loads do no work on any rank: nothing would move (a zero
    /// force, or a traction on a part held in its direction), and every method solved for
    /// a zero field and reported its errors as 100 %.
    fn loads_do_work(&self, prep: &Prepared, method: Method) -> Result<(), Error> {
        let prescribed = solve::constraints::prescribed(&prep.scene, method, &prep.firsts);
        let here = solve::loads::do_work_here(&prep.scene, &prep.local, method, &prescribed);
        let mut anywhere = 0u8;
        self.world
            .all_reduce_into(&u8::from(here), &mut anywhere, SystemOperation::max());
        if anywhere == 1 {
            return Ok(());
        }
        Err(Error::Input(format!(
            "{}: the loads do no work (no force or traction on a free DOF and no prescribed displacement but 0): the solution is 0",
            prep.source_name
        )))
    }

    /// Bad input if the preconditioner's block counts (block Jacobi's blocks, additive
    /// Schwarz's subdomains, [`solve::guards::BLOCK_COUNTS`]) give this rank more blocks
    /// than its part has block rows (the start-up check saw whole numbers >= 1).
    fn blocks_fit(&self, prep: &Prepared) -> Result<(), Error> {
        let pc = self.petsc.option("-pc_type")?.unwrap_or_default();
        let Some(&(_, total, local)) = solve::guards::BLOCK_COUNTS
            .iter()
            .find(|c| pc.eq_ignore_ascii_case(c.0))
        else {
            return Ok(());
        };
        let count = |name: &str| -> Result<Option<(String, usize)>, Error> {
            Ok(self.petsc.option(name)?.and_then(|v| {
                let n = v.parse().ok()?;
                Some((format!("{name} {v}"), n))
            }))
        };
        let (total, local) = (count(total)?, count(local)?);
        let (ranks, rank) = (self.world.size() as usize, self.world.rank() as usize);
        let here = solve::guards::blocks_here(
            total.as_ref().map(|t| t.1),
            local.as_ref().map(|l| l.1),
            ranks,
            rank,
        );
        match (here, local.or(total)) {
            (Some(n), Some((option, _))) => solve::guards::blocks_fit(&option, n, prep.local.owned),
            _ => Ok(()),
        }
    }

    /// Solves `prep` with `method`; rank 0 measures probes and, with `opts.write`, writes
    /// the result files into that folder. The summary is returned on rank 0. The ranks
    /// agree on the outcome ([`agree`]), so that a failure inside PETSc on some ranks only
    /// ends the job instead of sending those ranks on to the next run alone.
    pub fn run(
        &self,
        prep: &Prepared,
        method: Method,
        opts: &RunOptions<'_>,
    ) -> Result<Option<summary::RunSummary>, Error> {
        agree(self.world, self.run_here(prep, method, opts))
    }

    /// [`Session::run`] on this rank.
    fn run_here(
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
        let [mesh, partition, distribute] = prep.resident_mib;
        let resident = summary::PhaseMemory {
            mesh,
            partition,
            distribute,
            assemble: slowest(world, self.timer.resident_mib(Phase::Assemble)),
            solve: slowest(world, self.timer.resident_mib(Phase::Solve)),
            output: slowest(world, self.timer.resident_mib(Phase::Output)),
        };
        let peak = slowest(world, peak_memory_mib());
        let fit = self.fit_counts(prep, &sol.model);
        Ok(written.map(|w| {
            let mut r = run_summary(prep, &sol, ranks, timings, peak, fit, w);
            r.memory_mib = memory;
            r.resident_mib = resident;
            r.partition = Some(prep.partition.clone());
            r
        }))
    }
}

impl Session<'_> {
    /// Every rank recovers the fields of its particles and writes its block of the HDF5
    /// file; the probes and errors are measured where the data is and joined on rank 0,
    /// which with `write` writes the other files and renames them all into place. Rank 0
    /// gets what it wrote and measured.
    fn output(
        &self,
        prep: &Prepared,
        sol: &Solution,
        write: Option<&Path>,
    ) -> Result<Option<Written>, Error> {
        let (scene, local) = (&prep.scene, &prep.local);
        // Every rank outputs at the same point: the shapes' gather is collective.
        prep.shapes.get_or_init(|| shapes_of(self.world, local));
        let owned = fields::recover_rows(
            &local.lattice,
            &sol.model,
            &sol.dofs,
            scene.recovery,
            0..local.owned,
        );
        let h5 = match write {
            Some(dir) => Some(self.write_hdf5(prep, sol, &owned, dir)?),
            None => None,
        };
        let probes = self.probes(prep, sol, owned);
        let body_l2_error = self.body_l2_error(prep, sol);
        let written = probes.map(|probes| {
            let files = match (write, h5) {
                (Some(dir), Some(h5)) => Some(write_files(prep, sol, &probes, dir, h5)?),
                _ => None,
            };
            Ok(Written {
                files,
                probes,
                body_l2_error,
            })
        });
        agree(self.world, written.transpose().map_err(Error::Output))
    }

    /// The HDF5 result file under a temporary name, written by every rank (its block of
    /// the rows, which `owned`, the fields of its particles, are moved into); returns the
    /// temporary and final paths.
    fn write_hdf5(
        &self,
        prep: &Prepared,
        sol: &Solution,
        owned: &Fields,
        dir: &Path,
    ) -> Result<(std::path::PathBuf, std::path::PathBuf), Error> {
        let world = self.world;
        let (scene, ranks) = (&prep.scene, world.size() as usize);
        let (mesh, block) = self.blocks(prep, owned);
        let path = result_file(dir, &scene.name, sol.model.method);
        let mut id = std::process::id();
        world.process_at_rank(0).broadcast_into(&mut id);
        let tmp = io::temporary_name_for(&path, id);
        let seconds = [slowest(world, sol.assemble_s), slowest(world, sol.solve_s)];
        let attrs = attributes(scene, sol, ranks, seconds);
        let result = io::hdf5::write_parallel(world, &tmp, &path, &mesh, &block, &attrs);
        let result = agree(world, result.map_err(Error::Output));
        if result.is_err() && self.root() {
            io::hdf5::discard(&tmp);
        }
        result.map(|()| (tmp, path))
    }

    /// This rank's block of the result file's rows (original order): the particles'
    /// coordinates and fields from their owners, the triangles from the ranks that
    /// assemble them.
    fn blocks(&self, prep: &Prepared, owned: &Fields) -> (io::hdf5::MeshRows, Fields) {
        let (world, local, figures) = (self.world, &prep.local, &prep.figures);
        let general = owned.general_dofs.is_some();
        let width = 8 + 2 * usize::from(general);
        let mut rows = Vec::with_capacity(local.owned * width);
        for k in 0..local.owned {
            rows.extend(owned.displacement[k]);
            rows.extend(owned.strain[k]);
            rows.extend(owned.stress[k]);
            if let Some(g) = &owned.general_dofs {
                rows.extend(g[k]);
            }
        }
        let keys = &local.original[..local.owned];
        let block = exchange::to_blocks(world, figures.particles, keys, &rows, width);
        let row = |r: &[f64], at: usize| [r[at], r[at + 1], r[at + 2]];
        let chunks = || block.chunks(width);
        let fields = Fields {
            displacement: chunks().map(|r| [r[0], r[1]]).collect(),
            strain: chunks().map(|r| row(r, 2)).collect(),
            stress: chunks().map(|r| row(r, 5)).collect(),
            general_dofs: general.then(|| chunks().map(|r| [r[8], r[9]]).collect()),
            recovery: owned.recovery,
        };
        (prep.mesh_rows(world), fields)
    }

    /// Every probe, each sampled where its data is and joined on rank 0 (which gets
    /// them): a traction from the owners of the part's particles, a point by the rank
    /// whose triangle holds it best.
    fn probes(
        &self,
        prep: &Prepared,
        sol: &Solution,
        owned: Fields,
    ) -> Option<Vec<probes::ProbeResult>> {
        let (world, scene, local, model) = (self.world, &prep.scene, &prep.local, &sol.model);
        let root = self.world.process_at_rank(0);
        let points = scene
            .probes
            .iter()
            .any(|p| !matches!(p.shape, ProbeShape::Part(_)));
        // Only point and line probes need the ghosts' fields and a triangle search.
        let (fields, locator) = if points {
            let fields = ghosted(world, &prep.halo, owned, &sol.dofs, model);
            (fields, Some(Locator::new(&local.lattice, prep.mean_bond)))
        } else {
            (owned, None)
        };
        let forces = solve::loads::owned_forces(scene, local, model.method);
        let mut out = Vec::new();
        for probe in &scene.probes {
            let (mine, width) = match &probe.shape {
                ProbeShape::Part(part) => {
                    let f = &sol.dofs;
                    let here = |p| local.owned_of(p);
                    (
                        probes::normal_forces(&local.lattice, model, f, &forces, part, here),
                        1,
                    )
                }
                _ => {
                    let c = probes::candidates(
                        &local.lattice,
                        &local.original_triangle,
                        model,
                        &sol.dofs,
                        &fields,
                        locator.as_ref().expect("built for point probes"),
                        probe,
                    );
                    (c.concat(), 3)
                }
            };
            if !self.root() {
                root.gather_into(&mine[..]);
                continue;
            }
            let mut all = vec![0.0; mine.len() * world.size() as usize];
            root.gather_into_root(&mine[..], &mut all[..]);
            let per_rank = all.chunks(mine.len().max(1));
            out.push(match &probe.shape {
                ProbeShape::Part(part) => {
                    let sum = per_rank.fold(vec![0.0; mine.len()], |mut s, r| {
                        s.iter_mut().zip(r).for_each(|(s, f)| *s += f);
                        s
                    });
                    probes::part_result(probe, part, &sum)
                }
                _ => {
                    let candidates: Vec<Vec<probes::Candidate>> = per_rank
                        .map(|r| r.chunks(width).map(|c| [c[0], c[1], c[2]]).collect())
                        .collect();
                    probes::point_result(scene, probe, &probes::best(&candidates))
                }
            });
        }
        self.root().then_some(out)
    }

    /// The relative L2 displacement error over the body against the scene's closed form,
    /// summed over every rank's triangles (on every rank).
    fn body_l2_error(&self, prep: &Prepared, sol: &Solution) -> Option<f64> {
        let exact = prep.scene.reference.as_ref()?;
        let local = &prep.local;
        let triangles = local.counted.iter().copied();
        let mine = probes::l2_magnitude(&local.lattice, &sol.model, exact, triangles.clone());
        let mut magnitude = 0.0f64;
        self.world
            .all_reduce_into(&mine, &mut magnitude, SystemOperation::max());
        let scale = probes::l2_scale(magnitude);
        let sums = probes::l2_sums(
            &local.lattice,
            &sol.model,
            &sol.dofs,
            exact,
            triangles,
            scale,
        );
        let mut total = [0.0f64; 3];
        self.world
            .all_reduce_into(&sums[..], &mut total[..], SystemOperation::sum());
        probes::l2_error_of(total)
    }

    /// The triangle-calibration fit counts over every rank's triangles, if the run fits.
    fn fit_counts(
        &self,
        prep: &Prepared,
        model: &Model,
    ) -> Option<crate::methods::calibration::FitCounts> {
        use crate::methods::calibration::{Calibration, FitCounts};
        if prep.scene.calibration != Calibration::Triangle || model.method == Method::Fem {
            return None;
        }
        let local = &prep.local;
        let mine = FitCounts::of(
            local.counted.iter().map(|&t| local.lattice.triangle(t)),
            &model.material.d_matrix_tensor_shear(),
        );
        let counts = [mine.exact, mine.least_squares, mine.negative].map(|c| c as u64);
        let mut sum = [0u64; 3];
        let world = self.world;
        world.all_reduce_into(&counts[..], &mut sum[..], SystemOperation::sum());
        let mut worst = 0.0;
        world.all_reduce_into(&mine.worst_residual, &mut worst, SystemOperation::max());
        Some(FitCounts {
            exact: sum[0] as usize,
            least_squares: sum[1] as usize,
            negative: sum[2] as usize,
            worst_residual: worst,
        })
    }
}

/// The fields of every local particle: `owned`'s rows, the ghosts' strain and stress
/// from their owners, the displacement and strain DOFs from `dofs`.
fn ghosted(
    world: &SimpleCommunicator,
    halo: &Halo,
    owned: Fields,
    dofs: &[f64],
    model: &Model,
) -> Fields {
    let bs = model.method.dofs_per_particle();
    let n = dofs.len() / bs;
    let mut rows: Vec<f64> = owned
        .strain
        .iter()
        .zip(&owned.stress)
        .flat_map(|(e, s)| e.iter().chain(s).copied())
        .collect();
    rows.resize(n * 6, 0.0);
    halo.update(world, &mut rows, 6);
    let block = |p: usize| &dofs[p * bs..(p + 1) * bs];
    Fields {
        displacement: (0..n).map(|p| [block(p)[0], block(p)[1]]).collect(),
        strain: rows.chunks(6).map(|r| [r[0], r[1], r[2]]).collect(),
        stress: rows.chunks(6).map(|r| [r[3], r[4], r[5]]).collect(),
        general_dofs: (bs == 4).then(|| (0..n).map(|p| [block(p)[2], block(p)[3]]).collect()),
        recovery: owned.recovery,
    }
}

/// The lattice's triangle shapes (on rank 0), counted by every rank over the triangles
/// it assembles.
fn shapes_of(world: &SimpleCommunicator, local: &LocalLattice) -> Option<Shapes> {
    let corners = |t: usize| local.lattice.triangles[t].map(|p| local.lattice.points[p]);
    let mine: Vec<f64> = crate::inspect::shape_counts(
        local
            .counted
            .iter()
            .map(|&t| (local.original_triangle[t], corners(t))),
    )
    .iter()
    .flat_map(|c| c.row())
    .collect();
    let all = exchange::gather_to_root(world, &mine)?;
    let counts = all.chunks(ShapeCount::WIDTH).map(ShapeCount::of_row);
    Some(Shapes::merge(counts, SPECTRUM_SHAPES))
}

/// What rank 0 wrote and measured for one method.
struct Written {
    files: Option<summary::Files>,
    probes: Vec<probes::ProbeResult>,
    body_l2_error: Option<f64>,
}

/// The summary's spectra cover this many of the most common triangle shapes.
const SPECTRUM_SHAPES: usize = 200;

/// One method's result files (the HDF5 file `(temporary, final)`, written already, the
/// XDMF, a CSV per probe), renamed into place together.
fn write_files(
    prep: &Prepared,
    sol: &Solution,
    probes: &[probes::ProbeResult],
    dir: &Path,
    (h5_tmp, h5): (std::path::PathBuf, std::path::PathBuf),
) -> Result<summary::Files, String> {
    let stem = format!("{}_{}", prep.scene.name, sol.model.method.name());
    let path = |name: String| dir.join(name);
    let mut set = io::FileSet::new();
    set.adopt(h5_tmp, &h5);
    let xdmf = io::xdmf::describe(
        &format!("{stem}.h5"),
        prep.figures.particles,
        prep.figures.triangles,
        sol.model.method.has_strain_dofs(),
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
        ("recovery", Attr::Text(scene.recovery.name().into())),
        ("ksp_type", Attr::Text(sol.outcome.ksp_type.clone())),
        ("pc_type", Attr::Text(sol.outcome.pc_type.clone())),
        (
            "ksp_iterations",
            Attr::Integer(sol.outcome.iterations as i64),
        ),
        ("ksp_reason", Attr::Text(sol.outcome.reason.clone())),
        ("ksp_true_residual", Attr::Number(sol.outcome.true_residual)),
        ("ksp_operator", Attr::Text(sol.operator.into())),
        ("assemble_s", Attr::Number(assemble_s)),
        ("solve_s", Attr::Number(solve_s)),
    ];
    if let Some(p) = &sol.outcome.package {
        a.push(("pc_package", Attr::Text(p.clone())));
    }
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
        name: format!(
            "{}({},{})",
            r.quantity,
            crate::show::short(r.x[0]),
            crate::show::short(r.y[0])
        ),
        value,
        reference,
        rel_error: (value - reference) / reference.abs(),
    })
}

fn run_summary(
    prep: &Prepared,
    sol: &Solution,
    ranks: usize,
    mut timings: summary::Timings,
    peak_memory_mib: f64,
    fit: Option<crate::methods::calibration::FitCounts>,
    written: Written,
) -> summary::RunSummary {
    let (scene, m) = (&prep.scene, &sol.model);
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
    summary::RunSummary {
        scene: scene.name.clone(),
        method: m.method.name().into(),
        layout,
        subsprings,
        plane: m.material.plane.name().into(),
        ranks,
        particles: prep.figures.particles,
        triangles: prep.figures.triangles,
        bond_pieces: prep.figures.bond_pieces(),
        mean_bond_length: prep.mean_bond,
        dofs: sol.dof_count,
        nnz: sol.nnz,
        assembly_mallocs: sol.assembly_mallocs,
        e: m.material.e,
        nu: m.material.nu,
        alpha2d: m.alpha2d,
        kn: m.springs.kn,
        ks: m.springs.ks,
        negative_ks: m.method.has_springs() && fit.map_or(m.springs.ks < 0.0, |f| f.negative > 0),
        ksp: summary::KspSummary {
            ksp_type: sol.outcome.ksp_type.clone(),
            pc: sol.outcome.pc_type.clone(),
            iterations: sol.outcome.iterations,
            reason: sol.outcome.reason.clone(),
            true_residual: sol.outcome.true_residual,
            rtol: sol.outcome.rtol,
            package: sol.outcome.package.clone(),
            operator: sol.operator.into(),
        },
        timings_s: timings,
        peak_memory_mib,
        memory_mib: summary::PhaseMemory::default(),
        resident_mib: summary::PhaseMemory::default(),
        partition: None,
        petsc_index_bits: crate::petsc::INDEX_BITS,
        calibration: crate::names::Named::name(scene.calibration).into(),
        recovery: crate::names::Named::name(scene.recovery).into(),
        fit,
        headline: headline(scene, &written.probes),
        notes: sol.notes.clone(),
        spectrum: spectrum_summary(prep.shapes.get().and_then(Option::as_ref), m),
        mesh: scene.quality,
        probes: written.probes,
        body_l2_error: written.body_l2_error,
        files: written.files,
    }
}

/// Spurious modes and negative eigenvalues of the lattice's triangle matrices (the most
/// common shapes, `shapes`: rank 0's).
fn spectrum_summary(shapes: Option<&Shapes>, model: &Model) -> summary::SpectrumSummary {
    let (classes, total) = shapes.map_or((Vec::new(), 0), |s| s.spectra(model));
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

/// The result file of `method` on the scene `scene` in the folder `dir`.
pub fn result_file(dir: &Path, scene: &str, method: Method) -> std::path::PathBuf {
    dir.join(format!("{scene}_{}.h5", method.name()))
}

/// Checks, before anything is made, that every method's result file in `out` can be
/// written with parallel HDF5 (its path's length), and that no folder stands where one
/// of its files goes ([`crate::files::result_targets`]).
pub fn check_result_paths(out: &Path, scene: &Scene, methods: &[Method]) -> Result<(), Error> {
    methods
        .iter()
        .try_for_each(|&m| {
            io::hdf5::check_parallel_path("--out", out, &result_file(out, &scene.name, m))?;
            crate::files::result_targets(&result_files(out, scene, m))
        })
        .map_err(Error::Input)
}

/// The files a single solve of `method` writes into `out`: the result file, its XDMF
/// and a CSV per probe.
fn result_files(out: &Path, scene: &Scene, method: Method) -> Vec<std::path::PathBuf> {
    let h5 = result_file(out, &scene.name, method);
    let stem = format!("{}_{}", scene.name, method.name());
    let csvs = scene
        .probes
        .iter()
        .map(|p| out.join(format!("{stem}_{}.csv", p.name)));
    [h5.with_extension("xmf"), h5]
        .into_iter()
        .chain(csvs)
        .collect()
}

/// Removes a failed method's result files from an earlier run, so the folder never mixes
/// this run's results with older ones.
pub fn remove_results(out: &Path, scene: &Scene, method: Method) {
    for f in result_files(out, scene, method) {
        let _ = std::fs::remove_file(f);
    }
}

/// The `-mat_partitioning_*` options given, as `-name value` words.
fn partitioning_options(petsc: &Petsc) -> String {
    let given: Vec<String> = petsc
        .options()
        .unwrap_or_default()
        .into_iter()
        .filter(|(name, _)| name.to_ascii_lowercase().starts_with("mat_partitioning_"))
        .map(|(name, value)| match value {
            Some(v) => format!("-{name} {v}"),
            None => format!("-{name}"),
        })
        .collect();
    if given.is_empty() {
        "(none given)".into()
    } else {
        given.join(" ")
    }
}
