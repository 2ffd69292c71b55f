//! The failure units a rank finds from its part of the lattice alone
//! (`fracture::part_units`) against the whole lattice's (`fracture::units`), run under
//! `mpirun` by `tests/ranks.rs`: arguments the scene, its lattice size and the
//! partitioner. Every rank checks, for lsm, hlsm and fem, that each piece of its
//! triangles has the whole lattice's unit, that the units it measures are the whole's
//! (pieces, point, limit) and measured at an owned end, that the ranks measure every
//! unit once, that the lattice's figures count them, and that with every third unit
//! broken each rank learns the broken units' pieces and points and has the whole
//! lattice's intact pieces. Then, with triangles taken out (a cut, a cut and a random
//! half of the rest), that the bodies a rank finds from its part (`fracture::part_bodies`)
//! are the whole lattice's: labels, count, the bodies the supports hold, the fragments a
//! further breaking cuts loose, and the mechanism search's zones gathered from the ranks
//! (`fracture::part_zones`). Last, that the pins against the modes of a lattice of which
//! half the triangles keep at most one piece are one rank's (`fracture::part_pins`), with
//! the scene's supports and with more on the modes. Prints the bodies, fragments and
//! zones of each damage, the modes and pins, and `units agree`, on rank 0, or what
//! differs and exits 1. Also that no rank keeps the whole lattice after the split, a
//! fracture test's neither (its lattice id stays, on every rank).

use hlsm_par::fracture::mechanisms::{Mechanisms, Zone};
use hlsm_par::fracture::part_bodies::PartBodies;
use hlsm_par::fracture::part_pins;
use hlsm_par::fracture::part_units::{BrokenUnits, PartUnits};
use hlsm_par::fracture::part_zones::ZoneSource;
use hlsm_par::fracture::units::{Mark, Units};
use hlsm_par::fracture::{Broken, Fragment};
use hlsm_par::methods::{hlsm, Dof, Method, Model};
use hlsm_par::partition::{Ordering, Partitioner};
use hlsm_par::petsc::Petsc;
use hlsm_par::scenes::held::unheld;
use hlsm_par::scenes::{self, file::Overrides, Fixed};
use hlsm_par::session::{RunOptions, Session};
use hlsm_par::solve::constraints::Bodies;
use hlsm_par::solve::exchange;
use mpi::collective::SystemOperation;
use mpi::traits::*;

fn main() {
    let universe = mpi::initialize().expect("MPI starts");
    let world = universe.world();
    let args: Vec<String> = std::env::args().collect();
    let size = args.get(2).and_then(|s| s.parse::<f64>().ok());
    let (Some(scene), Some(size), Some(_)) = (args.get(1), size, args.get(3)) else {
        eprintln!("usage: part_units SCENE LATTICE_SIZE metis|geometric");
        std::process::exit(2);
    };
    let partitioner = match args[3].as_str() {
        "metis" => Partitioner::Metis,
        _ => Partitioner::Geometric,
    };
    let mut wrong = Vec::new();
    {
        let petsc = Petsc::init(&world, &["part_units".to_string()]).expect("PETSc starts");
        let session = Session::new(&petsc, &world)
            .expect("a session")
            .with_partitioner(partitioner, Ordering::Natural);
        let source = scenes::open(scene).unwrap_or_else(|e| {
            if world.rank() == 0 {
                eprintln!("part_units: {e}");
            }
            std::process::exit(2)
        });
        let overrides = Overrides {
            lattice_size: Some(size),
            ..Overrides::default()
        };
        let prep = session
            .prepare_whole(&source, &overrides)
            .unwrap_or_else(|e| {
                // Every rank has it (the preparation agrees): rank 0 says it.
                if world.rank() == 0 {
                    eprintln!("part_units: {e}");
                }
                std::process::exit(2)
            });
        let problem = session.problem(&prep, &RunOptions::default());
        let local = problem.local;
        let lattice = &prep.scene.lattice;
        let hlsm = Method::Hlsm(hlsm::SubSprings {
            layout: hlsm::Layout::D,
            count: 2,
        });
        // Rows of the owned particles to the blocks of the original numbering, and back
        // (a frame written by blocks, a checkpoint's solution read by them).
        let keys = &local.original[..local.owned];
        let rows: Vec<f64> = keys
            .iter()
            .flat_map(|&k| [k as f64, 0.5 - k as f64])
            .collect();
        let n = prep.figures.particles;
        let block = exchange::to_blocks(&world, n, keys, &rows, 2);
        let (ranks, rank) = (world.size() as usize, world.rank() as usize);
        let mine = hlsm_par::partition::block(n, ranks, rank);
        if block
            .chunks(2)
            .zip(mine)
            .any(|(r, k)| r != [k as f64, 0.5 - k as f64])
        {
            wrong.push("the rows of this rank's block differ".into());
        }
        if exchange::from_blocks(&world, n, keys, &block, 2) != rows {
            wrong.push("the owned rows from the blocks differ".into());
        }
        for method in [Method::Lsm, hlsm, Method::Fem] {
            let whole = Units::new(lattice, method, 3.0, 2.0);
            let limit = hlsm_par::fracture::units::limit(method, prep.mean_bond, 3.0, 2.0);
            let part = PartUnits::new(&world, local, &prep.figures, method, limit);
            let mut say = |what: String| wrong.push(format!("{method:?}: {what}"));
            let figures = &prep.figures;
            let counted = match method {
                Method::Fem => figures.triangles,
                _ => figures.bonds,
            };
            if counted != whole.len() {
                say(format!("the figures count {counted} units"));
            }
            if (part.count, part.kind, part.limit) != (whole.len(), whole.kind, whole.limit) {
                say(format!("{} units, limit {}", part.count, part.limit));
                continue;
            }
            for (t, ids) in part.of_piece.iter().enumerate() {
                for (e, &u) in ids.iter().enumerate() {
                    let piece = 3 * local.original_triangle[t] + e;
                    if !whole.pieces[u].contains(&piece) {
                        say(format!("piece {piece} given unit {u}"));
                    }
                }
            }
            for (i, &u) in part.measured.iter().enumerate() {
                let pieces: Vec<usize> = part
                    .pieces(i)
                    .iter()
                    .map(|&p| 3 * local.original_triangle[p / 3] + p % 3)
                    .collect();
                let by = part.measured_at(&local.lattice, i);
                let at = local.original[by];
                if pieces != whole.pieces[u]
                    || part.at(&local.lattice, i) != whole.at[u]
                    || by >= local.owned
                    || at != whole.measured_at(lattice, u)
                {
                    say(format!("unit {u}: pieces {pieces:?} at {at}"));
                }
            }
            if part.measured.windows(2).any(|w| w[0] >= w[1]) {
                say("measured units not ascending".into());
            }
            // Every third unit broken: each rank learns them from their measurers.
            let broken: Broken = (0..whole.len()).filter(|u| u % 3 == 1).collect();
            let order: Vec<usize> = broken.iter().copied().collect();
            let mut learnt = BrokenUnits::default();
            learnt.learn(&world, &part, local, order.iter().copied());
            for &u in &order {
                let b = learnt.get(u);
                let mark = Mark::of(whole.kind, lattice, whole.pieces[u][0]);
                if b.pieces != whole.pieces[u] || b.at != whole.at[u] || b.mark != mark {
                    say(format!("broken unit {u}: {b:?}"));
                }
            }
            let intact = whole.intact(lattice.triangles.len(), &broken);
            // Each rank's block of the triangles, as it writes its rows of a frame.
            let (ranks, rank) = (world.size() as usize, world.rank() as usize);
            let rows = hlsm_par::partition::block(lattice.triangles.len(), ranks, rank);
            let flags: Vec<u8> = intact[rows.clone()]
                .iter()
                .flatten()
                .map(|&i| i as u8)
                .collect();
            if learnt.intact_rows(rows, &order) != flags {
                say("the broken units' intact pieces differ".into());
            }
            let mine: Vec<[bool; 3]> = local.original_triangle.iter().map(|&t| intact[t]).collect();
            if part.intact(&broken) != mine {
                say("the part's intact pieces differ".into());
            }
            let mut total = 0u64;
            world.all_reduce_into(
                &(part.measured.len() as u64),
                &mut total,
                SystemOperation::sum(),
            );
            if total as usize != whole.len() {
                say(format!("{total} units measured, not {}", whole.len()));
            }
        }
        // What a run keeps of the whole lattice: nothing on any rank, a fracture test's
        // too (its result files are written from the parts), with the fracture test's
        // lattice id on every rank.
        let kept = session
            .prepare(&source, &overrides)
            .expect("prepared above");
        let fracture = kept.scene.fracture.is_some();
        let whole_here = !kept.scene.lattice.points.is_empty();
        if whole_here {
            wrong.push(format!("the whole lattice kept: {whole_here}"));
        }
        if kept.lattice_id != fracture.then(|| lattice.id()) {
            wrong.push(format!("lattice id {:?}", kept.lattice_id));
        }
        drop(kept);
        let models = [prep.model(Method::Lsm), prep.model(hlsm)];
        check_bodies(&world, &problem, &mut wrong);
        check_pins(&world, &problem, &models, &mut wrong);
    }
    let mut bad = 0u64;
    world.all_reduce_into(&(wrong.len() as u64), &mut bad, SystemOperation::sum());
    for w in wrong.iter().take(5) {
        eprintln!("[rank {}]: {w}", world.rank());
    }
    if world.rank() == 0 && bad == 0 {
        println!("units agree");
    }
    drop(universe);
    std::process::exit(i32::from(bad > 0));
}

/// The bodies each rank finds from its part against the whole lattice's, for three
/// damages, each a further breaking of the one before.
fn check_bodies(
    world: &mpi::topology::SimpleCommunicator,
    problem: &hlsm_par::solve::Problem<'_, mpi::topology::SimpleCommunicator>,
    wrong: &mut Vec<String>,
) {
    let (scene, local) = (problem.scene, problem.local);
    let lattice = &scene.lattice;
    let n = lattice.points.len();
    let xs: Vec<f64> = lattice.points.iter().map(|p| p[0]).collect();
    let middle = (xs.iter().copied().fold(f64::MAX, f64::min)
        + xs.iter().copied().fold(f64::MIN, f64::max))
        / 2.0;
    let crosses = |t: usize| {
        let x = lattice.triangles[t].map(|p| lattice.points[p][0]);
        x.iter().any(|&a| a < middle) && x.iter().any(|&a| a >= middle)
    };
    // A fixed pseudo-random half of the triangles, of which a fifth keep one piece.
    let random = |t: usize| (t as u64).wrapping_mul(6364136223846793005) >> 62 < 2;
    let cut: &dyn Fn(usize) -> [bool; 3] = &|t| [!crosses(t); 3];
    let damages: [&dyn Fn(usize) -> [bool; 3]; 3] = [&|_| [true; 3], cut, &|t| {
        if random(t) {
            [false, false, !crosses(t) && t % 5 == 0]
        } else {
            cut(t)
        }
    }];
    let mut triangles_of = vec![Vec::new(); n];
    for (t, corners) in lattice.triangles.iter().enumerate() {
        corners.iter().for_each(|&p| triangles_of[p].push(t));
    }
    let source = ZoneSource::new(world, local);
    let mut before: Option<(PartBodies, Vec<bool>)> = None;
    for (d, damage) in damages.iter().enumerate() {
        let mut say = |what: String| wrong.push(format!("bodies of damage {d}: {what}"));
        let intact: Vec<[bool; 3]> = (0..lattice.triangles.len()).map(damage).collect();
        let live = |t: usize| intact[t].iter().any(|&a| a);
        let (of, count) = lattice.bodies_of(live);
        let fixed = scene.fixed.iter().map(|f| (f.particle, f.component));
        let mut loose = vec![false; count];
        unheld(&lattice.points, &of, count, fixed)
            .into_iter()
            .for_each(|b| loose[b] = true);
        let mut lowest = vec![usize::MAX; count];
        for (p, &b) in of.iter().enumerate() {
            lowest[b] = lowest[b].min(p);
        }
        let part_live = |t: usize| live(local.original_triangle[t]);
        let part = PartBodies::find(world, local, problem.halo, &scene.fixed, part_live);
        if part.count != count {
            say(format!("{} bodies, not {count}", part.count));
            return;
        }
        for (k, &p) in local.original.iter().enumerate() {
            if part.label[k] != lowest[of[p]] {
                say(format!("particle {p} labelled {}", part.label[k]));
            }
        }
        let held: Vec<usize> = (0..count)
            .filter(|&b| !loose[b])
            .map(|b| lowest[b])
            .collect();
        if part.held != held {
            say(format!("held {:?}, not {held:?}", part.held));
        }
        let whole = part.whole(world, local, n);
        if whole.of != of || whole.loose != loose || whole.count != count {
            say("the joined bodies differ".into());
        }
        // The fragments: the bodies loose now whose lowest particle was held before.
        let was_loose = |p: usize| before.as_ref().is_some_and(|b| b.1[p]);
        let expected: Vec<Fragment> = (0..count)
            .filter(|&b| loose[b] && !was_loose(lowest[b]))
            .map(|b| Fragment {
                step: d,
                particles: of.iter().filter(|&&q| q == b).count(),
                at: lattice.points[lowest[b]],
            })
            .collect();
        let fragments = part.fragments(world, local, before.as_ref().map(|b| &b.0), d);
        if fragments != expected {
            say(format!(
                "{} fragments, not {}: {:?}",
                fragments.len(),
                expected.len(),
                fragments.first()
            ));
        }
        let loose_of: Vec<bool> = (0..n).map(|p| loose[of[p]]).collect();
        // The mechanism search's zones around every seventh owned particle's first
        // triangle, gathered from the ranks, against the whole lattice's.
        let part_intact: Vec<[bool; 3]> =
            local.original_triangle.iter().map(|&t| intact[t]).collect();
        let seeds: Vec<Vec<usize>> = (0..local.owned)
            .step_by(2)
            .filter_map(|k| local.lattice.triangles.iter().find(|c| c.contains(&k)))
            .map(|c| {
                let mut seed = c.map(|q| local.original[q]).to_vec();
                seed.sort_unstable();
                seed
            })
            .collect();
        let zones = source.zones(world, &part_intact, &part, &seeds);
        for (seed, zone) in seeds.iter().zip(&zones) {
            let whole = Zone::of_lattice(lattice, &triangles_of, &intact, seed, |p| loose_of[p]);
            if *zone != whole {
                say(format!(
                    "the zone around {seed:?}: {} particles and {} triangles, not {} and {}",
                    zone.particles.len(),
                    zone.triangles.len(),
                    whole.particles.len(),
                    whole.triangles.len()
                ));
            }
        }
        if world.rank() == 0 {
            println!(
                "damage {d}: {count} bodies, {} held, {} fragments, {} zones on rank 0",
                held.len(),
                expected.len(),
                zones.len()
            );
        }
        before = Some((part, loose_of));
    }
}

/// The mechanism pins each rank finds from its part (`fracture::part_pins`) against the
/// whole lattice's, for lsm and hlsm, with the lattice cut in two and a pseudo-random
/// half of the triangles reduced to at most one piece, and the modes searched around 150
/// of them; with the
/// scene's supports and with every other particle held too (many held bodies, small
/// ones among them).
fn check_pins(
    world: &mpi::topology::SimpleCommunicator,
    problem: &hlsm_par::solve::Problem<'_, mpi::topology::SimpleCommunicator>,
    models: &[Model],
    wrong: &mut Vec<String>,
) {
    let (scene, local) = (problem.scene, problem.local);
    let lattice = &scene.lattice;
    let half = |t: usize| (t as u64).wrapping_mul(6364136223846793005) >> 63 == 0;
    // Without the triangles across x = 3/4 of the width: two bodies, held each when
    // every other particle is.
    let xs = || lattice.points.iter().map(|p| p[0]);
    let (low, high) = (xs().fold(f64::MAX, f64::min), xs().fold(f64::MIN, f64::max));
    let cut = low + 0.75 * (high - low);
    let crosses = |t: usize| {
        let x = lattice.triangles[t].map(|p| lattice.points[p][0]);
        x.iter().any(|&a| a < cut) && x.iter().any(|&a| a >= cut)
    };
    let intact: Vec<[bool; 3]> = (0..lattice.triangles.len())
        .map(|t| match (crosses(t), half(t)) {
            (true, _) => [false; 3],
            (false, true) => [false, false, t % 3 == 0],
            (false, false) => [true; 3],
        })
        .collect();
    let live = |t: usize| intact[t].iter().any(|&a| a);
    let part_live = |t: usize| live(local.original_triangle[t]);
    let mut triangles_of = vec![Vec::new(); lattice.points.len()];
    for (t, corners) in lattice.triangles.iter().enumerate() {
        corners.iter().for_each(|&p| triangles_of[p].push(t));
    }
    let damaged: Vec<usize> = (0..lattice.triangles.len()).filter(|&t| half(t)).collect();
    let every = damaged.len().div_ceil(150).max(1);
    let hold = |particle: usize, component: Dof| Fixed {
        particle,
        component,
        value: 0.0,
    };
    let mut every_other = scene.fixed.clone();
    every_other.extend(
        (0..lattice.points.len())
            .step_by(2)
            .flat_map(|p| [hold(p, Dof::Ux), hold(p, Dof::Uy)]),
    );
    for (name, held_by) in [("scene", &scene.fixed), ("every other", &every_other)] {
        let (of, count) = lattice.bodies_of(live);
        let mut loose = vec![false; count];
        let fixed = held_by.iter().map(|f| (f.particle, f.component));
        unheld(&lattice.points, &of, count, fixed)
            .into_iter()
            .for_each(|b| loose[b] = true);
        let held = loose.iter().filter(|&&l| !l).count();
        let loose_of: Vec<bool> = of.iter().map(|&b| loose[b]).collect();
        let bodies = Bodies { of, count, loose };
        let part = PartBodies::find(world, local, problem.halo, held_by, part_live);
        let mut said = Vec::new();
        for model in models {
            let mut found = Mechanisms::new(model.method);
            for &t in damaged.iter().step_by(every) {
                let seed = lattice.triangles[t];
                let zone =
                    Zone::of_lattice(lattice, &triangles_of, &intact, &seed, |p| loose_of[p]);
                found
                    .zone_modes(model, &zone)
                    .into_iter()
                    .for_each(|m| found.add(m));
            }
            // And with more supports on every third particle a mode moves: those combine
            // the modes with the bodies' rigid motions, into null vectors over every rank
            // that the elimination of the pivots must reach.
            let bs = model.method.dofs_per_particle();
            let mut moved: Vec<usize> = found.modes().iter().flatten().map(|e| e.0 / bs).collect();
            moved.sort_unstable();
            moved.dedup();
            let mut more = held_by.clone();
            more.extend(moved.iter().step_by(3).map(|&p| hold(p, Dof::Ux)));
            let kind = model.method.kind();
            for supports in [held_by, &more] {
                let fixed = supports.iter().map(|f| (f.particle, f.component));
                let expected = found.pins(lattice, &bodies, fixed);
                let pins = part_pins::pins(world, local, &part, supports, &found);
                if pins != expected {
                    wrong.push(format!(
                        "{name} supports, {kind:?}: pins {} DOFs, not {}: {:?}, not {:?}",
                        pins.len(),
                        expected.len(),
                        pins.iter().take(4).collect::<Vec<_>>(),
                        expected.iter().take(4).collect::<Vec<_>>()
                    ));
                }
                said.push(format!(
                    "{kind:?} {} modes, {} pins",
                    found.count(),
                    pins.len()
                ));
            }
        }
        if world.rank() == 0 {
            println!(
                "pins, {name} supports: {count} bodies, {held} held, {}",
                said.join("; ")
            );
        }
    }
}
