//! One rank's part of the lattice: the particles it owns, every triangle that touches one
//! of them, and the ghost particles those triangles reach (one layer). Everything a rank
//! computes for its own particles (matrix rows, loads, recovered strains, forces on a
//! boundary) needs only this part; the whole lattice can then be freed.

use super::Distribution;
use crate::lattice::Lattice;
use crate::petsc::Int;

/// A rank's particles and triangles in a local numbering: its owned particles first, in
/// solver order, then its ghosts, in solver order.
#[derive(Clone, Debug)]
pub struct LocalLattice {
    /// The local particles and triangles (local numbering).
    pub lattice: Lattice,
    /// Original number of each local particle.
    pub original: Vec<usize>,
    /// Solver (PETSc block) number of each local particle.
    pub new: Vec<usize>,
    /// The first `owned` local particles are this rank's.
    pub owned: usize,
    /// Original number of each local triangle (local triangles keep the original order).
    pub original_triangle: Vec<usize>,
    /// The local triangles whose lowest solver-numbered particle this rank owns: each
    /// triangle is in one rank's list, for what sums over the triangles (the body's
    /// error, the spectra's shapes); in the order of that particle.
    pub counted: Vec<usize>,
    /// `(original, local)` of every local particle, sorted.
    by_original: Vec<(usize, usize)>,
}

impl LocalLattice {
    /// The part of `lattice` that `rank` holds under `dist`.
    pub fn extract(lattice: &Lattice, dist: &Distribution, rank: usize) -> Self {
        let mine = dist.owned(rank);
        let is_mine = |p: usize| mine.contains(&dist.new_of_old[p]);
        let original_triangle: Vec<usize> = (0..lattice.triangles.len())
            .filter(|&t| lattice.triangles[t].iter().any(|&p| is_mine(p)))
            .collect();
        let mut ghosts: Vec<usize> = original_triangle
            .iter()
            .flat_map(|&t| lattice.triangles[t])
            .map(|p| dist.new_of_old[p])
            .filter(|n| !mine.contains(n))
            .collect();
        ghosts.sort_unstable();
        ghosts.dedup();
        let new: Vec<usize> = mine.clone().chain(ghosts).collect();
        let original: Vec<usize> = new.iter().map(|&n| dist.old_of_new[n]).collect();
        let triangles: Vec<[usize; 3]> = {
            // A whole-lattice index for this pass only (the whole lattice is here anyway).
            let mut local_of = vec![usize::MAX; lattice.points.len()];
            original
                .iter()
                .enumerate()
                .for_each(|(k, &o)| local_of[o] = k);
            original_triangle
                .iter()
                .map(|&t| lattice.triangles[t].map(|p| local_of[p]))
                .collect()
        };
        let mut by_original: Vec<(usize, usize)> =
            original.iter().enumerate().map(|(k, &o)| (o, k)).collect();
        by_original.sort_unstable();
        let owned = mine.len();
        // In the order of their lowest particle's row, whatever the numbering.
        let lowest = |t: usize| triangles[t].iter().map(|&k| new[k]).min().unwrap_or(0);
        let mut counted: Vec<usize> = (0..triangles.len())
            .filter(|&t| lowest(t) >= mine.start)
            .collect();
        counted.sort_by_key(|&t| (lowest(t), t));
        LocalLattice {
            lattice: Lattice {
                points: original.iter().map(|&o| lattice.points[o]).collect(),
                triangles,
            },
            original,
            new,
            owned,
            original_triangle,
            counted,
            by_original,
        }
    }

    /// The local number of original particle `p`, if this rank holds it.
    pub fn local_of(&self, p: usize) -> Option<usize> {
        lookup(&self.by_original, p)
    }

    /// The local number of original particle `p`, if this rank owns it.
    pub fn owned_of(&self, p: usize) -> Option<usize> {
        self.local_of(p).filter(|&k| k < self.owned)
    }

    /// The local number of original triangle `t`, if this rank holds it.
    pub fn triangle_of(&self, t: usize) -> Option<usize> {
        self.original_triangle.binary_search(&t).ok()
    }

    /// Every local triangle (each touches an owned particle), in the order of its lowest
    /// owned particle's row, then of the triangle: the order in which this rank adds its
    /// rows of the triangles' matrices.
    pub fn by_owned_row(&self) -> Vec<usize> {
        let lowest = |t: usize| {
            self.lattice.triangles[t]
                .into_iter()
                .filter(|&k| k < self.owned)
                .min()
                .expect("a local triangle touches an owned particle")
        };
        let mut order: Vec<usize> = (0..self.lattice.triangles.len()).collect();
        order.sort_by_key(|&t| (lowest(t), t));
        order
    }

    /// The solver number of the first owned particle.
    pub fn first_new(&self) -> usize {
        self.new.first().copied().unwrap_or(0)
    }

    /// Blocks per owned block row inside and outside this rank's columns (the exact
    /// preallocation): the particle itself and its neighbours, all of which share a
    /// triangle with it and so are local.
    pub fn preallocation(&self) -> (Vec<Int>, Vec<Int>) {
        let adjacency = self.lattice.adjacency();
        (0..self.owned)
            .map(|k| {
                let row = adjacency.neighbours(k);
                let inside = row.iter().filter(|&&q| q < self.owned).count();
                (1 + inside as Int, (row.len() - inside) as Int)
            })
            .unzip()
    }
}

fn lookup(by_original: &[(usize, usize)], p: usize) -> Option<usize> {
    by_original
        .binary_search_by_key(&p, |&(o, _)| o)
        .ok()
        .map(|i| by_original[i].1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::regular;
    use crate::partition::metis_parts;

    #[test]
    fn the_parts_cover_the_lattice_once_and_match_the_whole_graph() {
        let l = regular::rectangle(12.0, 4.0, 1.0).unwrap();
        let adjacency = l.adjacency();
        let parts = metis_parts(&adjacency, 3).unwrap();
        let d = Distribution::from_parts(&parts, 3);
        let mut counted = vec![0; l.triangles.len()];
        let mut rows = vec![[0usize; 3]; l.triangles.len()];
        let mut owned = vec![0; l.points.len()];
        for r in 0..3 {
            let local = LocalLattice::extract(&l, &d, r);
            assert_eq!(local.owned, d.owned(r).len());
            assert_eq!(local.first_new(), d.owned(r).start);
            // Owned first in solver order, then ghosts in solver order, none twice.
            assert!(local
                .new
                .windows(2)
                .take(local.owned - 1)
                .all(|w| w[1] == w[0] + 1));
            assert!(local.new[local.owned..].windows(2).all(|w| w[0] < w[1]));
            for (k, &o) in local.original.iter().enumerate() {
                assert_eq!(local.lattice.points[k], l.points[o]);
                assert_eq!(d.new_of_old[o], local.new[k]);
                assert_eq!(local.local_of(o), Some(k));
                assert_eq!(local.owned_of(o), (k < local.owned).then_some(k));
            }
            for (t, &g) in local.original_triangle.iter().enumerate() {
                let back = local.lattice.triangles[t].map(|k| local.original[k]);
                assert_eq!(back, l.triangles[g]);
            }
            for &t in &local.counted {
                counted[local.original_triangle[t]] += 1;
            }
            // Every local triangle once, and each of a triangle's rows added by one rank.
            let order = local.by_owned_row();
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert!(sorted.iter().copied().eq(0..local.lattice.triangles.len()));
            for &t in &order {
                for (c, &k) in local.lattice.triangles[t].iter().enumerate() {
                    rows[local.original_triangle[t]][c] += usize::from(k < local.owned);
                }
            }
            (0..local.owned).for_each(|k| owned[local.original[k]] += 1);
            // Every owned particle has all its triangles and neighbours here.
            let (diag, offdiag) = local.preallocation();
            for k in 0..local.owned {
                let o = local.original[k];
                let row = adjacency.neighbours(o);
                let inside = row
                    .iter()
                    .filter(|&&q| d.owner(d.new_of_old[q]) == r)
                    .count();
                assert_eq!(diag[k], 1 + inside as Int);
                assert_eq!(offdiag[k], (row.len() - inside) as Int);
                let around = l.triangles.iter().filter(|t| t.contains(&o)).count();
                let here = local
                    .lattice
                    .triangles
                    .iter()
                    .filter(|t| t.contains(&k))
                    .count();
                assert_eq!(here, around);
            }
        }
        assert!(counted.iter().all(|&c| c == 1), "{counted:?}");
        assert!(rows.iter().all(|&r| r == [1, 1, 1]), "{rows:?}");
        assert!(owned.iter().all(|&c| c == 1));
    }
}
