//! One rank's share of the failure units, found from its part of the lattice alone: the
//! units it measures and the unit of every bond piece of its triangles, numbered as
//! [`Units::new`](super::units::Units::new) numbers the whole lattice's. A bond is measured by the owner of the
//! first end of its lowest piece (every triangle of a bond holds both its ends, so that
//! rank's part holds them all), an element by the owner of its first corner.
//!
//! The whole lattice numbers a bond when its first piece comes up in the order of the
//! triangles and their edges, so the units are its bonds in the order of their lowest
//! pieces `3 * triangle + edge`: each rank ranks the lowest pieces of the bonds it
//! measures among every rank's ([`exchange::rank_keys`]), and asks the owners of the ends
//! of its other bonds for theirs.

use super::units::{demand, Mark, UnitKind};
use super::Broken;
use crate::geom::Point;
use crate::lattice::Figures;
use crate::methods::{Method, Model};
use crate::partition::local::LocalLattice;
use crate::solve::exchange;
use mpi::traits::*;

/// A unit no rank measures (an answer from a rank that does not measure the bond).
const NONE: u64 = u64::MAX;

/// This rank's failure units.
#[derive(Clone, Debug, PartialEq)]
pub struct PartUnits {
    /// Bonds or elements.
    pub kind: UnitKind,
    /// The limit of the demand ([`Units::limit`](super::units::Units::limit)).
    pub limit: f64,
    /// Units in the whole lattice.
    pub count: usize,
    /// The units this rank measures, ascending.
    pub measured: Vec<usize>,
    /// Measured unit `i`'s pieces are `pieces[starts[i]..starts[i + 1]]`.
    starts: Vec<usize>,
    /// The measured units' pieces, as `3 * local triangle + edge`, each unit's ascending.
    pieces: Vec<usize>,
    /// Per local triangle: the unit of each of its three pieces.
    pub of_piece: Vec<[usize; 3]>,
}

/// A piece's first and second ends (local particles) in `lattice`.
fn ends(lattice: &crate::lattice::Lattice, piece: usize) -> (usize, usize) {
    let tri = lattice.triangles[piece / 3];
    (tri[piece % 3], tri[(piece % 3 + 1) % 3])
}

impl PartUnits {
    /// The units of `method` on the part `local` of a lattice of these `figures`, with
    /// the demand's `limit` ([`Units::new`](super::units::Units::new)'s). Every rank
    /// calls it.
    pub fn new<C: Communicator>(
        world: &C,
        local: &LocalLattice,
        figures: &Figures,
        method: Method,
        limit: f64,
    ) -> Self {
        match method {
            Method::Fem => Self::elements(local, figures.triangles, limit),
            _ => Self::bonds(world, local, figures, limit),
        }
    }

    /// One unit per triangle: the original triangle number.
    fn elements(local: &LocalLattice, triangles: usize, limit: f64) -> Self {
        let lattice = &local.lattice;
        let mine: Vec<usize> = (0..lattice.triangles.len())
            .filter(|&t| lattice.triangles[t][0] < local.owned)
            .collect();
        PartUnits {
            kind: UnitKind::Element,
            limit,
            count: triangles,
            measured: mine.iter().map(|&t| local.original_triangle[t]).collect(),
            starts: (0..=mine.len()).map(|i| 3 * i).collect(),
            pieces: mine
                .iter()
                .flat_map(|&t| [3 * t, 3 * t + 1, 3 * t + 2])
                .collect(),
            of_piece: local.original_triangle.iter().map(|&t| [t; 3]).collect(),
        }
    }

    /// One unit per bond.
    fn bonds<C: Communicator>(
        world: &C,
        local: &LocalLattice,
        figures: &Figures,
        limit: f64,
    ) -> Self {
        let lattice = &local.lattice;
        let original = &local.original;
        // Every piece by its bond's ends (original numbers), then its triangle and edge:
        // a bond's pieces together, its lowest first (local triangles keep the original
        // order).
        let mut pieces: Vec<((usize, usize), usize)> = lattice
            .triangles
            .iter()
            .enumerate()
            .flat_map(|(t, tri)| {
                (0..3).map(move |e| {
                    let (a, b) = (original[tri[e]], original[tri[(e + 1) % 3]]);
                    ((a.min(b), a.max(b)), 3 * t + e)
                })
            })
            .collect();
        pieces.sort_unstable();
        let bonds: Vec<&[((usize, usize), usize)]> = pieces.chunk_by(|x, y| x.0 == y.0).collect();
        let corner = |piece: usize| ends(lattice, piece).0;
        let key = |piece: usize| 3 * local.original_triangle[piece / 3] + piece % 3;
        let measured_here: Vec<usize> = (0..bonds.len())
            .filter(|&b| corner(bonds[b][0].1) < local.owned)
            .collect();
        let keys: Vec<usize> = measured_here.iter().map(|&b| key(bonds[b][0].1)).collect();
        let ids = exchange::rank_keys(world, 3 * figures.triangles, &keys);
        let mut id_of = vec![usize::MAX; bonds.len()];
        for (&b, &id) in measured_here.iter().zip(&ids) {
            id_of[b] = id;
        }
        // The other bonds' numbers from the owners of their ends, one of whom measures
        // them: questions are the ends' original numbers.
        let owner = exchange::owners(world, local);
        let rank = world.rank() as usize;
        let mut questions: Vec<Vec<u64>> = vec![Vec::new(); world.size() as usize];
        let mut asked: Vec<Vec<usize>> = vec![Vec::new(); questions.len()];
        for (b, bond) in bonds.iter().enumerate() {
            if id_of[b] != usize::MAX {
                continue;
            }
            let (p, q) = ends(lattice, bond[0].1);
            let mut ranks = vec![owner[p], owner[q]];
            ranks.dedup();
            for r in ranks.into_iter().filter(|&r| r != rank) {
                let (a, c) = bond[0].0;
                questions[r].extend([a as u64, c as u64]);
                asked[r].push(b);
            }
        }
        let mine: Vec<((usize, usize), usize)> = measured_here
            .iter()
            .zip(&ids)
            .map(|(&b, &id)| (bonds[b][0].0, id))
            .collect();
        let answers = exchange::ask(world, &questions, 2, |q| {
            let pair = (q[0] as usize, q[1] as usize);
            mine.binary_search_by_key(&pair, |m| m.0)
                .map_or(NONE, |i| mine[i].1 as u64)
        });
        for (bs, got) in asked.iter().zip(&answers) {
            for (&b, &id) in bs.iter().zip(got) {
                if id != NONE {
                    id_of[b] = id as usize;
                }
            }
        }
        let mut of_piece = vec![[usize::MAX; 3]; lattice.triangles.len()];
        for (b, bond) in bonds.iter().enumerate() {
            assert_ne!(
                id_of[b],
                usize::MAX,
                "the owner of an end measures the bond"
            );
            for &(_, piece) in bond.iter() {
                of_piece[piece / 3][piece % 3] = id_of[b];
            }
        }
        // `measured_here` is in the order of the ends' original numbers; the units go in
        // their own order.
        let mut order: Vec<usize> = (0..measured_here.len()).collect();
        order.sort_unstable_by_key(|&i| ids[i]);
        let mut starts = vec![0];
        let mut flat = Vec::new();
        for &i in &order {
            flat.extend(bonds[measured_here[i]].iter().map(|x| x.1));
            starts.push(flat.len());
        }
        PartUnits {
            kind: UnitKind::Bond,
            limit,
            count: figures.bonds,
            measured: order.iter().map(|&i| ids[i]).collect(),
            starts,
            pieces: flat,
            of_piece,
        }
    }

    /// Measured unit `i`'s pieces, as `3 * local triangle + edge`, ascending.
    pub fn pieces(&self, i: usize) -> &[usize] {
        &self.pieces[self.starts[i]..self.starts[i + 1]]
    }

    /// The owned particle of the part `lattice` that measures measured unit `i`: the
    /// first end of a bond's lowest piece, an element's first corner.
    pub fn measured_at(&self, lattice: &crate::lattice::Lattice, i: usize) -> usize {
        ends(lattice, self.pieces(i)[0]).0
    }

    /// Where measured unit `i` is drawn in the part `lattice`: a bond's midpoint, an
    /// element's centroid.
    pub fn at(&self, lattice: &crate::lattice::Lattice, i: usize) -> Point {
        let piece = self.pieces(i)[0];
        match self.kind {
            UnitKind::Bond => {
                let (p, q) = ends(lattice, piece);
                let (p, q) = (lattice.points[p], lattice.points[q]);
                [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0]
            }
            UnitKind::Element => lattice.triangle(piece / 3).at([1.0 / 3.0; 3]),
        }
    }

    /// The demand over its limit of each measured unit (broken ones: `-inf`) under the
    /// solution `dofs` (per particle block of the part `lattice`).
    pub fn ratios(
        &self,
        lattice: &crate::lattice::Lattice,
        model: &Model,
        dofs: &[f64],
        broken: &Broken,
    ) -> Vec<f64> {
        self.measured
            .iter()
            .enumerate()
            .map(|(i, &u)| {
                if broken.contains(&u) {
                    f64::NEG_INFINITY
                } else {
                    demand(self.kind, lattice, model, dofs, self.pieces(i)) / self.limit
                }
            })
            .collect()
    }

    /// The intact flags of the part's triangles with the `broken` units' pieces removed.
    pub fn intact(&self, broken: &Broken) -> Vec<[bool; 3]> {
        self.of_piece
            .iter()
            .map(|t| t.map(|u| !broken.contains(&u)))
            .collect()
    }
}

/// One broken unit as every rank knows it.
#[derive(Clone, Debug, PartialEq)]
pub struct BrokenUnit {
    /// Its pieces, as `3 * triangle + edge` of the whole lattice, ascending.
    pub pieces: Vec<usize>,
    /// Where it is drawn.
    pub at: Point,
    /// How a crack drawing shows it.
    pub mark: Mark,
}

/// The broken units, the same on every rank: the rank that measures a unit tells the
/// others its pieces and point at the first solve (or restore) after it breaks, so no
/// rank needs the whole lattice's units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BrokenUnits {
    units: std::collections::BTreeMap<usize, BrokenUnit>,
}

/// The numbers that carry one broken unit between ranks: its number, its count of
/// pieces, three pieces, the point's two coordinates and its mark's six (as bits).
const WIRE: usize = 13;

impl BrokenUnits {
    /// Learns the units `broken` (each a unit of `part`'s lattice) that it does not know
    /// yet from the ranks that measure them. Every rank calls it with the same units.
    pub fn learn<C: Communicator>(
        &mut self,
        world: &C,
        part: &PartUnits,
        local: &LocalLattice,
        broken: impl Iterator<Item = usize>,
    ) {
        let new: Vec<usize> = broken.filter(|u| !self.units.contains_key(u)).collect();
        let mut mine: Vec<u64> = Vec::new();
        for &u in &new {
            if let Ok(i) = part.measured.binary_search(&u) {
                let pieces = part.pieces(i);
                assert!(pieces.len() <= 3, "a unit of at most three pieces");
                let mut wire = [u64::MAX; WIRE];
                wire[0] = u as u64;
                wire[1] = pieces.len() as u64;
                for (w, &p) in wire[2..5].iter_mut().zip(pieces) {
                    *w = (3 * local.original_triangle[p / 3] + p % 3) as u64;
                }
                let at = part.at(&local.lattice, i);
                wire[5] = at[0].to_bits();
                wire[6] = at[1].to_bits();
                let mark = Mark::of(part.kind, &local.lattice, pieces[0]);
                for (w, v) in wire[7..].iter_mut().zip(mark.numbers()) {
                    *w = v.to_bits();
                }
                mine.extend(wire);
            }
        }
        let all = exchange::all_gather(world, &mine);
        for w in all.chunks(WIRE) {
            let pieces = w[2..2 + w[1] as usize]
                .iter()
                .map(|&p| p as usize)
                .collect();
            let at = [f64::from_bits(w[5]), f64::from_bits(w[6])];
            let numbers = std::array::from_fn(|k| f64::from_bits(w[7 + k]));
            let mark = Mark::from_numbers(part.kind, numbers);
            self.units
                .insert(w[0] as usize, BrokenUnit { pieces, at, mark });
        }
        assert!(
            new.iter().all(|u| self.units.contains_key(u)),
            "a rank measures every unit"
        );
    }

    /// Broken unit `u` (learnt).
    pub fn get(&self, u: usize) -> &BrokenUnit {
        &self.units[&u]
    }

    /// The intact flags (1 intact, 0 broken; three per triangle) of the triangles `rows`
    /// of the whole lattice with the pieces of the units `broken` (learnt) removed.
    pub fn intact_rows(&self, rows: std::ops::Range<usize>, broken: &[usize]) -> Vec<u8> {
        let mut intact = vec![1; 3 * rows.len()];
        for &u in broken {
            for &p in &self.get(u).pieces {
                if rows.contains(&(p / 3)) {
                    intact[p - 3 * rows.start] = 0;
                }
            }
        }
        intact
    }
}
