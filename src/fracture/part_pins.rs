//! The mechanism pins found from each rank's part, as the whole lattice's
//! `Mechanisms::pins` finds them. Every rank knows the modes; the labels of the
//! particles they move, the supports of the bodies they reach and those bodies' shapes
//! are gathered from the owners. A body of few particles beyond the modes' is gathered
//! whole and pinned by every rank alike; the others stay spread: each rank holds the
//! null vectors' entries at its own particles, and the ranks agree on each pivot
//! ([`WorldShare`]), so the pins are one rank's, bit for bit, whatever the number of
//! ranks.

use super::mechanisms::pins::{self, Alone, BodyData, Candidate, Share};
use super::mechanisms::Mechanisms;
use super::part_bodies::{self, PartBodies};
use crate::geom::Point;
use crate::methods::Dof;
use crate::partition::local::LocalLattice;
use crate::scenes::Fixed;
use crate::solve::exchange;
use mpi::collective::SystemOperation;
use mpi::traits::*;
use std::collections::HashMap;

/// The DOFs (`particle`, component) to pin against the null vectors of the held bodies
/// of `bodies` that the modes `found` reach, with the supports `fixed`, on every rank.
/// Every rank calls it.
pub fn pins<C: Communicator>(
    world: &C,
    local: &LocalLattice,
    bodies: &PartBodies,
    fixed: &[Fixed],
    found: &Mechanisms,
) -> Vec<(usize, Dof)> {
    let method = found.method();
    let bs = method.dofs_per_particle();
    if found.modes().is_empty() {
        return Vec::new();
    }
    let label = labels_of_modes(world, local, bodies, found);
    let held = |l: usize| bodies.held.binary_search(&l).is_ok();
    let parts = found.parts(|p| Some(label[&p]).filter(|&l| held(l)));
    let keys: Vec<usize> = parts.keys().copied().collect();
    if keys.is_empty() {
        return Vec::new();
    }
    let shapes = part_bodies::shapes(world, local, &bodies.label, &keys);
    let body = |k: usize| keys.binary_search(&bodies.label[k]).ok();
    // The prescribed DOFs of those bodies: supports, and hlsm's strain pins at each
    // body's lowest particle.
    let mut mine = Vec::new();
    for f in fixed {
        if let Some(k) = local.owned_of(f.particle).filter(|&k| body(k).is_some()) {
            mine.push((bodies.label[k], f.particle * bs + f.component.index(), k));
        }
    }
    if method.has_strain_dofs() {
        for &l in &keys {
            if let Some(k) = local.owned_of(l) {
                mine.push((l, l * bs + Dof::Exx.index(), k));
                mine.push((l, l * bs + Dof::Eyy.index(), k));
            }
        }
    }
    let mut rows = part_bodies::gather_points(world, local, mine);
    rows.dedup();
    // The bodies held whole: their owned members.
    let whole: Vec<bool> = (0..keys.len())
        .map(|b| pins::needs_whole(shapes[b].1, &parts[&keys[b]], bs))
        .collect();
    let members_of_whole = (0..local.owned)
        .filter(|&k| body(k).is_some_and(|b| whole[b]))
        .map(|k| (bodies.label[k], local.original[k], k))
        .collect();
    let by_body = |sites: Vec<(usize, usize, Point)>| {
        let mut of = vec![Vec::new(); keys.len()];
        for (l, key, at) in sites {
            of[keys.binary_search(&l).expect("a body the modes reach")].push((key, at));
        }
        of
    };
    let mut members = by_body(part_bodies::gather_points(world, local, members_of_whole));
    let mut rows = by_body(rows);
    // The spread bodies: the owned members.
    for k in 0..local.owned {
        if let Some(b) = body(k).filter(|&b| !whole[b]) {
            members[b].push((local.original[k], local.lattice.points[k]));
        }
    }
    let share = WorldShare { world };
    let mut out = Vec::new();
    for (b, (_, parts)) in parts.into_iter().enumerate() {
        let mut members = std::mem::take(&mut members[b]);
        members.sort_unstable_by_key(|m| m.0);
        let data = BodyData {
            members,
            count: shapes[b].1,
            shape: shapes[b].0,
            rows: std::mem::take(&mut rows[b]),
            parts,
        };
        out.extend(if whole[b] {
            pins::body_pins(data, method, &Alone)
        } else {
            pins::body_pins(data, method, &share)
        });
    }
    out
}

/// The body label of every particle the modes move, from its owner.
fn labels_of_modes<C: Communicator>(
    world: &C,
    local: &LocalLattice,
    bodies: &PartBodies,
    found: &Mechanisms,
) -> HashMap<usize, usize> {
    let bs = found.method().dofs_per_particle();
    let mut moved: Vec<usize> = found.modes().iter().flatten().map(|e| e.0 / bs).collect();
    moved.sort_unstable();
    moved.dedup();
    let mine: Vec<u64> = moved
        .iter()
        .filter_map(|&p| Some([p as u64, bodies.label[local.owned_of(p)?] as u64]))
        .flatten()
        .collect();
    let all = exchange::all_gather(world, &mine);
    all.chunks(2)
        .map(|r| (r[0] as usize, r[1] as usize))
        .collect()
}

/// The ranks of a communicator agreeing on a body's pins.
pub struct WorldShare<'c, C: Communicator> {
    /// Every rank.
    pub world: &'c C,
}

impl<C: Communicator> Share for WorldShare<'_, C> {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn sums(&self, xs: &[u64]) -> Vec<u64> {
        let mut total = vec![0u64; xs.len()];
        self.world
            .all_reduce_into(xs, &mut total[..], SystemOperation::sum());
        total
    }

    fn max(&self, x: f64) -> f64 {
        let mut top = 0.0;
        self.world
            .all_reduce_into(&x, &mut top, SystemOperation::max());
        top
    }

    fn least(&self, mine: Option<Candidate>) -> Option<(Candidate, usize)> {
        let row = match mine {
            Some((moved, far, d)) => [1, u64::from(moved), far.to_bits(), d as u64],
            None => [0; 4],
        };
        let all = exchange::all_gather(self.world, &row);
        all.chunks(4)
            .enumerate()
            .filter(|(_, r)| r[0] == 1)
            .map(|(rank, r)| ((r[1] == 1, f64::from_bits(r[2]), r[3] as usize), rank))
            .min_by(|a, b| pins::preference(&a.0, &b.0))
    }

    fn from(&self, owner: usize, mut values: Vec<f64>) -> Vec<f64> {
        let root = self.world.process_at_rank(owner as i32);
        root.broadcast_into(&mut values[..]);
        values
    }
}
