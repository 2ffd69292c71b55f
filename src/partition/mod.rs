//! Splitting the particle graph over MPI ranks (METIS) and the renumbering that gives
//! every rank a contiguous range of particles.

use crate::lattice::Adjacency;

/// Part of each particle, from METIS k-way partitioning of the particle graph.
pub fn metis_parts(adjacency: &Adjacency, nparts: usize) -> Result<Vec<usize>, String> {
    let n = adjacency.xadj.len() - 1;
    if nparts <= 1 || n == 0 {
        return Ok(vec![0; n]);
    }
    if n < nparts {
        return Err(format!("{n} particles cannot be split over {nparts} ranks"));
    }
    let xadj: Vec<metis::Idx> = adjacency.xadj.iter().map(|&v| v as metis::Idx).collect();
    let adjncy: Vec<metis::Idx> = adjacency.adjncy.iter().map(|&v| v as metis::Idx).collect();
    let mut part = vec![0 as metis::Idx; n];
    metis::Graph::new(1, nparts as metis::Idx, &xadj, &adjncy)
        .map_err(|e| format!("METIS rejected the particle graph: {e}"))?
        .set_option(metis::option::Seed(1))
        .part_kway(&mut part)
        .map_err(|e| format!("METIS partitioning failed: {e}"))?;
    Ok(part.into_iter().map(|p| p as usize).collect())
}

/// Which rank owns which particles, and the renumbering that makes ownership contiguous.
#[derive(Clone, Debug)]
pub struct Distribution {
    /// New (solver) number of each original particle.
    pub new_of_old: Vec<usize>,
    /// Original number of each new particle.
    pub old_of_new: Vec<usize>,
    /// Rank `r` owns new particles `offsets[r]..offsets[r + 1]`.
    pub offsets: Vec<usize>,
}

impl Distribution {
    /// Orders particles by part, keeping their original order inside a part.
    pub fn from_parts(parts: &[usize], nparts: usize) -> Self {
        let mut old_of_new: Vec<usize> = (0..parts.len()).collect();
        old_of_new.sort_by_key(|&i| (parts[i], i));
        let mut new_of_old = vec![0; parts.len()];
        for (new, &old) in old_of_new.iter().enumerate() {
            new_of_old[old] = new;
        }
        let mut offsets = vec![0; nparts + 1];
        for &p in parts {
            offsets[p + 1] += 1;
        }
        for r in 0..nparts {
            offsets[r + 1] += offsets[r];
        }
        Distribution {
            new_of_old,
            old_of_new,
            offsets,
        }
    }

    /// Rank owning new particle `p`.
    pub fn owner(&self, p: usize) -> usize {
        self.offsets.partition_point(|&o| o <= p) - 1
    }

    /// New particles owned by `rank`.
    pub fn owned(&self, rank: usize) -> std::ops::Range<usize> {
        self.offsets[rank]..self.offsets[rank + 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::regular;

    #[test]
    fn renumbering_is_a_permutation_with_contiguous_ownership() {
        let l = regular::rectangle(20.0, 4.0, 1.0).unwrap();
        let parts = metis_parts(&l.adjacency(), 3).unwrap();
        let d = Distribution::from_parts(&parts, 3);
        let n = l.points.len();
        assert_eq!(d.offsets[3], n);
        for (old, &part) in parts.iter().enumerate() {
            let new = d.new_of_old[old];
            assert_eq!(d.old_of_new[new], old);
            assert_eq!(d.owner(new), part);
        }
        for r in 0..3 {
            let size = d.owned(r).len() as f64;
            assert!(
                (size - n as f64 / 3.0).abs() < 0.1 * n as f64,
                "unbalanced part {r}"
            );
        }
    }
}
