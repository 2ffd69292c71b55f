//! The zones of the mechanism search around the units a rank measures, gathered from the
//! ranks that own their particles. A zone reaches [`RINGS`] rings of particles past a
//! broken unit, beyond a part's one layer of ghosts: `RINGS + 1` rounds ask the owners of
//! the zone's newest particles for the triangles at them (corners, the corners' owners,
//! points, intact pieces, and whether the corners' bodies are loose), and the zone is then
//! the whole lattice's, exactly ([`Zone::around`]). Every rank takes part in every round.

use super::mechanisms::{Zone, ZoneTriangle, RINGS};
use super::part_bodies::PartBodies;
use crate::partition::local::LocalLattice;
use crate::solve::exchange;
use mpi::traits::*;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Numbers per triangle answered: its number, corners, their owners, points (6), intact
/// pieces and loose corners (bit masks).
const RECORD: usize = 15;

/// What a rank tells the others about the triangles at its particles.
pub struct ZoneSource<'a> {
    local: &'a LocalLattice,
    /// The rank that owns each local particle.
    owners: Vec<usize>,
    /// The local triangles at owned particle `k`: `triangles[starts[k]..starts[k + 1]]`.
    starts: Vec<usize>,
    triangles: Vec<usize>,
}

/// The triangles gathered so far, by original number, and what is known of their corners.
#[derive(Default)]
struct Gathered {
    triangles: BTreeMap<usize, ZoneTriangle>,
    /// The triangles at each particle (all of them once the particle is asked about).
    at: HashMap<usize, Vec<usize>>,
    owner: HashMap<usize, usize>,
    loose: HashMap<usize, bool>,
}

impl<'a> ZoneSource<'a> {
    /// The source of `local`'s triangles. Every rank calls it.
    pub fn new<C: Communicator>(world: &C, local: &'a LocalLattice) -> Self {
        let owned_corners = || {
            let corners = local.lattice.triangles.iter().enumerate();
            corners
                .flat_map(|(t, c)| c.map(|k| (k, t)))
                .filter(|&(k, _)| k < local.owned)
        };
        let mut starts = vec![0; local.owned + 1];
        for (k, _) in owned_corners() {
            starts[k + 1] += 1;
        }
        for k in 0..local.owned {
            starts[k + 1] += starts[k];
        }
        let mut next = starts.clone();
        let mut triangles = vec![0; starts[local.owned]];
        for (k, t) in owned_corners() {
            triangles[next[k]] = t;
            next[k] += 1;
        }
        ZoneSource {
            local,
            owners: exchange::owners(world, local),
            starts,
            triangles,
        }
    }

    /// The part the triangles come from.
    pub fn local(&self) -> &'a LocalLattice {
        self.local
    }

    /// The zones around `seeds` (each a set of particles this rank holds, original
    /// numbers), with the part's `intact` pieces and `bodies` as they are now. Every rank
    /// calls it, with its own seeds or none.
    pub fn zones<C: Communicator>(
        &self,
        world: &C,
        intact: &[[bool; 3]],
        bodies: &PartBodies,
        seeds: &[Vec<usize>],
    ) -> Vec<Zone> {
        let local = self.local;
        let mut known = Gathered::default();
        for &p in seeds.iter().flatten() {
            let k = local.local_of(p).expect("a seed's particles are local");
            known.owner.insert(p, self.owners[k]);
            known.loose.insert(p, bodies.is_loose(k));
        }
        let mut zones: Vec<BTreeSet<usize>> =
            seeds.iter().map(|s| s.iter().copied().collect()).collect();
        let mut asked = BTreeSet::new();
        for round in 0..=RINGS {
            let mut ask = vec![Vec::new(); world.size() as usize];
            let new: BTreeSet<usize> = zones.iter().flatten().copied().collect();
            for p in new.into_iter().filter(|&p| asked.insert(p)) {
                ask[known.owner[&p]].push(p as u64);
            }
            for record in self.answer(world, &ask, intact, bodies).chunks(RECORD) {
                known.add(record);
            }
            if round < RINGS {
                for zone in &mut zones {
                    let ring: Vec<usize> = zone
                        .iter()
                        .flat_map(|p| known.at.get(p).into_iter().flatten())
                        .flat_map(|t| known.triangles[t].corners)
                        .collect();
                    zone.extend(ring);
                }
            }
        }
        let none: &[usize] = &[];
        seeds
            .iter()
            .map(|seed| {
                Zone::around(
                    seed,
                    |p| known.at.get(&p).map_or(none, |v| &v[..]),
                    |t| known.triangles[&t].clone(),
                    |p| known.loose[&p],
                )
            })
            .collect()
    }

    /// Sends each rank `r` the particles `ask[r]` it owns and returns the records of the
    /// triangles at them, as their owners answer.
    fn answer<C: Communicator>(
        &self,
        world: &C,
        ask: &[Vec<u64>],
        intact: &[[bool; 3]],
        bodies: &PartBodies,
    ) -> Vec<u64> {
        let local = self.local;
        let (asked, counts) = exchange::exchange(world, ask);
        let mut asked = asked.into_iter();
        let back: Vec<Vec<u64>> = counts
            .iter()
            .map(|&c| {
                let mut records = Vec::new();
                for p in asked.by_ref().take(c) {
                    let k = local.owned_of(p as usize).expect("asked of its owner");
                    for &t in &self.triangles[self.starts[k]..self.starts[k + 1]] {
                        records.extend(self.record(t, intact, bodies));
                    }
                }
                records
            })
            .collect();
        exchange::exchange(world, &back).0
    }

    /// The record of local triangle `t`.
    fn record(&self, t: usize, intact: &[[bool; 3]], bodies: &PartBodies) -> [u64; RECORD] {
        let local = self.local;
        let corners = local.lattice.triangles[t];
        let mask = |f: &dyn Fn(usize) -> bool| (0..3).fold(0u64, |m, i| m | (u64::from(f(i)) << i));
        let mut r = [0u64; RECORD];
        r[0] = local.original_triangle[t] as u64;
        for (i, &k) in corners.iter().enumerate() {
            r[1 + i] = local.original[k] as u64;
            r[4 + i] = self.owners[k] as u64;
            let [x, y] = local.lattice.points[k];
            r[7 + 2 * i] = x.to_bits();
            r[8 + 2 * i] = y.to_bits();
        }
        r[13] = mask(&|i| intact[t][i]);
        r[14] = mask(&|i| bodies.is_loose(corners[i]));
        r
    }
}

impl Gathered {
    /// Takes in one triangle's record.
    fn add(&mut self, r: &[u64]) {
        let number = r[0] as usize;
        if self.triangles.contains_key(&number) {
            return;
        }
        let corners = [r[1], r[2], r[3]].map(|c| c as usize);
        let bit = |m: u64, i: usize| (m >> i) & 1 == 1;
        for (i, &c) in corners.iter().enumerate() {
            self.at.entry(c).or_default().push(number);
            self.owner.insert(c, r[4 + i] as usize);
            self.loose.insert(c, bit(r[14], i));
        }
        let point = |i: usize| [f64::from_bits(r[7 + 2 * i]), f64::from_bits(r[8 + 2 * i])];
        self.triangles.insert(
            number,
            ZoneTriangle {
                number,
                corners,
                points: [point(0), point(1), point(2)],
                intact: [0, 1, 2].map(|i| bit(r[13], i)),
            },
        );
    }
}
