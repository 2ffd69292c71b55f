//! The bodies of a damaged lattice found from each rank's part, as the whole lattice's
//! `Lattice::bodies_of` and [`held::unheld`] find them. A body is labelled by its lowest
//! particle (original numbering): each rank gives every connected piece of its part the
//! least label in it, and its ghosts take their owners' labels, until no label changes
//! anywhere. Pulling from the owners is enough: a triangle is in the part of each of its
//! corners' owners, so every owner sees every link of its particles. Which bodies the supports
//! hold follows from the supports' bodies (every rank gets every support's) and those
//! bodies' centroids and radii, the centroids summed in fixed point so that the verdicts
//! are those of one rank, bit for bit, whatever the number of ranks.

use super::Fragment;
use crate::geom::{dist, FixedPoint, Point};
use crate::methods::Dof;
use crate::partition::local::LocalLattice;
use crate::scenes::held::{self, Shape};
use crate::scenes::Fixed;
use crate::solve::constraints::{Bodies, Taken};
use crate::solve::exchange::{self, Halo};
use mpi::collective::SystemOperation;
use mpi::traits::*;

/// The bodies at this rank's particles.
#[derive(Clone, Debug, PartialEq)]
pub struct PartBodies {
    /// The body of each local particle: the original number of its lowest particle.
    pub label: Vec<usize>,
    /// The bodies the supports hold (labels, ascending), the same on every rank.
    pub held: Vec<usize>,
    /// How many bodies the whole lattice has.
    pub count: usize,
}

impl PartBodies {
    /// The bodies that the part's triangles for which `live` holds (local numbers) make,
    /// and which of them the supports `fixed` hold. Every rank calls it.
    pub fn find<C: Communicator>(
        world: &C,
        local: &LocalLattice,
        halo: &Halo,
        fixed: &[Fixed],
        live: impl Fn(usize) -> bool,
    ) -> Self {
        let label = labels(world, local, halo, live);
        let lowest = (0..local.owned)
            .filter(|&k| label[k] == local.original[k])
            .count();
        let mut count = 0u64;
        world.all_reduce_into(&(lowest as u64), &mut count, SystemOperation::sum());
        let held = held(world, local, &label, fixed);
        PartBodies {
            label,
            held,
            count: count as usize,
        }
    }

    /// Whether local particle `k` is in a body no support holds.
    pub fn is_loose(&self, k: usize) -> bool {
        self.held.binary_search(&self.label[k]).is_err()
    }

    /// What a solve takes out at the `owned` particles, with the DOFs pinned against
    /// the `mechanisms`.
    pub fn taken(&self, owned: usize, mechanisms: Vec<(usize, Dof)>) -> Taken {
        Taken {
            loose: (0..owned).map(|k| self.is_loose(k)).collect(),
            firsts: self.held.clone(),
            mechanisms,
        }
    }

    /// The bodies loose here that `before` held (all, if `before` is none), as fragments
    /// of `step`, in the order of their lowest particles. Every rank calls it.
    pub fn fragments<C: Communicator>(
        &self,
        world: &C,
        local: &LocalLattice,
        before: Option<&PartBodies>,
        step: usize,
    ) -> Vec<Fragment> {
        // Bodies only split, so a body lies in one body of before: held then if its lowest
        // particle was.
        let firsts: Vec<u64> = (0..local.owned)
            .filter(|&k| self.label[k] == local.original[k] && self.is_loose(k))
            .filter(|&k| before.is_none_or(|b| !b.is_loose(k)))
            .flat_map(|k| {
                let p = local.lattice.points[k];
                [local.original[k] as u64, p[0].to_bits(), p[1].to_bits()]
            })
            .collect();
        let mut new: Vec<(usize, Point)> = exchange::all_gather(world, &firsts)
            .chunks(3)
            .map(|r| (r[0] as usize, [f64::from_bits(r[1]), f64::from_bits(r[2])]))
            .collect();
        new.sort_unstable_by_key(|f| f.0);
        if new.is_empty() {
            return Vec::new();
        }
        let mut here = vec![0u64; new.len()];
        for &b in &self.label[..local.owned] {
            if let Ok(i) = new.binary_search_by_key(&b, |f| f.0) {
                here[i] += 1;
            }
        }
        let mut particles = vec![0u64; new.len()];
        world.all_reduce_into(&here[..], &mut particles[..], SystemOperation::sum());
        new.iter()
            .zip(particles)
            .map(|(&(_, at), n)| Fragment {
                step,
                particles: n as usize,
                at,
            })
            .collect()
    }

    /// The whole lattice's [`Bodies`] (numbered in the order of their lowest particles,
    /// as `Lattice::bodies_of` numbers them) on every rank, for the `n` particles: the
    /// reference the example `part_units` checks the parts' bodies against (a run never
    /// joins them). Every rank calls it.
    pub fn whole<C: Communicator>(&self, world: &C, local: &LocalLattice, n: usize) -> Bodies {
        let rows: Vec<u64> = (0..local.owned)
            .flat_map(|k| [local.original[k] as u64, self.label[k] as u64])
            .collect();
        let mut label = vec![usize::MAX; n];
        for r in exchange::all_gather(world, &rows).chunks(2) {
            label[r[0] as usize] = r[1] as usize;
        }
        let (mut of, mut loose) = (vec![0; n], Vec::new());
        for p in 0..n {
            of[p] = if label[p] == p {
                loose.push(self.held.binary_search(&p).is_err());
                loose.len() - 1
            } else {
                of[label[p]]
            };
        }
        assert_eq!(loose.len(), self.count, "every body has a lowest particle");
        Bodies {
            of,
            count: loose.len(),
            loose,
        }
    }
}

/// The body label of every local particle (the original number of its body's lowest
/// particle).
fn labels<C: Communicator>(
    world: &C,
    local: &LocalLattice,
    halo: &Halo,
    live: impl Fn(usize) -> bool,
) -> Vec<usize> {
    let (piece, pieces) = local.lattice.bodies_of(live);
    let mut label: Vec<u64> = local.original.iter().map(|&p| p as u64).collect();
    loop {
        let before = label.clone();
        let mut least = vec![u64::MAX; pieces];
        for (&c, &l) in piece.iter().zip(&label) {
            least[c] = least[c].min(l);
        }
        for (l, &c) in label.iter_mut().zip(&piece) {
            *l = least[c];
        }
        halo.update(world, &mut label, 1);
        let changed = u8::from(label != before);
        let mut any = 0u8;
        world.all_reduce_into(&changed, &mut any, SystemOperation::max());
        if any == 0 {
            return label.into_iter().map(|l| l as usize).collect();
        }
    }
}

/// The labels of the bodies the supports `fixed` hold, ascending, on every rank.
fn held<C: Communicator>(
    world: &C,
    local: &LocalLattice,
    label: &[usize],
    fixed: &[Fixed],
) -> Vec<usize> {
    // Every support with its body and point, in the scene's order.
    let mine = fixed
        .iter()
        .enumerate()
        .filter_map(|(i, f)| local.owned_of(f.particle).map(|k| (i, label[k], k)))
        .collect();
    let supports = gather_points(world, local, mine);
    let mut bodies: Vec<usize> = supports.iter().map(|s| s.1).collect();
    bodies.sort_unstable();
    bodies.dedup();
    if bodies.is_empty() {
        return bodies;
    }
    let shapes = shapes(world, local, label, &bodies);
    (0..bodies.len())
        .filter(|&b| {
            let shape = shapes[b].0;
            let of_body = supports.iter().filter(|s| s.1 == bodies[b]);
            held::holds(shape, of_body.map(|s| (s.2, fixed[s.0].component)))
        })
        .map(|b| bodies[b])
        .collect()
}

/// The shape (centroid and radius) and the number of particles of each body of
/// `bodies` (labels, ascending), from the owned particles' `label`s and points, on every
/// rank: the centroids are summed in fixed point ([`FixedPoint`], scaled to the largest
/// coordinate), so they are the same bit for bit whatever the number of ranks. Every
/// rank calls it.
pub fn shapes<C: Communicator>(
    world: &C,
    local: &LocalLattice,
    label: &[usize],
    bodies: &[usize],
) -> Vec<(Shape, usize)> {
    let owned =
        || (0..local.owned).filter_map(|k| Some((k, bodies.binary_search(&label[k]).ok()?)));
    let here = held::extent(&local.lattice.points[..local.owned]);
    let mut extent = 0.0;
    world.all_reduce_into(&here, &mut extent, SystemOperation::max());
    let scale = FixedPoint::for_extent(extent);
    let mut sums = vec![([0i128; 2], 0u64); bodies.len()];
    for (k, b) in owned() {
        let p = local.lattice.points[k];
        sums[b].0[0] += scale.of(p[0]);
        sums[b].0[1] += scale.of(p[1]);
        sums[b].1 += 1;
    }
    let rows: Vec<u64> = sums
        .iter()
        .flat_map(|&([x, y], n)| {
            let (x, y) = (x as u128, y as u128);
            [x as u64, (x >> 64) as u64, y as u64, (y >> 64) as u64, n]
        })
        .collect();
    let mut total = vec![([0i128; 2], 0u64); bodies.len()];
    for rank in exchange::all_gather(world, &rows).chunks(5 * bodies.len().max(1)) {
        for (t, r) in total.iter_mut().zip(rank.chunks(5)) {
            let part = |lo: u64, hi: u64| ((u128::from(hi) << 64) | u128::from(lo)) as i128;
            t.0[0] = t.0[0].wrapping_add(part(r[0], r[1]));
            t.0[1] = t.0[1].wrapping_add(part(r[2], r[3]));
            t.1 += r[4];
        }
    }
    let centre: Vec<Point> = total
        .iter()
        .map(|&(s, n)| held::centroid(&scale, s, n))
        .collect();
    let mut radius_here = vec![0.0f64; bodies.len()];
    for (k, b) in owned() {
        radius_here[b] = radius_here[b].max(dist(local.lattice.points[k], centre[b]));
    }
    let mut radius = vec![0.0f64; bodies.len()];
    world.all_reduce_into(&radius_here[..], &mut radius[..], SystemOperation::max());
    (0..bodies.len())
        .map(|b| {
            let shape = Shape {
                centre: centre[b],
                radius: radius[b],
            };
            (shape, total[b].1 as usize)
        })
        .collect()
}

/// Every rank's `(a, b, owned particle)` as `(a, b, the particle's point)` on every
/// rank, sorted by `a` and `b`. Every rank calls it.
pub fn gather_points<C: Communicator>(
    world: &C,
    local: &LocalLattice,
    mine: Vec<(usize, usize, usize)>,
) -> Vec<(usize, usize, Point)> {
    let rows: Vec<u64> = mine
        .into_iter()
        .flat_map(|(a, b, k)| {
            let p = local.lattice.points[k];
            [a as u64, b as u64, p[0].to_bits(), p[1].to_bits()]
        })
        .collect();
    let mut all: Vec<(usize, usize, Point)> = exchange::all_gather(world, &rows)
        .chunks(4)
        .map(|r| {
            let at = [f64::from_bits(r[2]), f64::from_bits(r[3])];
            (r[0] as usize, r[1] as usize, at)
        })
        .collect();
    all.sort_unstable_by_key(|s| (s.0, s.1));
    all
}
