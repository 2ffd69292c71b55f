//! Distributed assembly: each rank adds the matrices of the triangles it owns into one
//! AIJ matrix preallocated exactly from the particle graph. Bond pieces stay addressable
//! (`active`), so breaking some and reassembling reuses the same nonzero pattern. The
//! matrices go in scaled by the method's [`DofScale`].

use super::scaling::DofScale;
use crate::lattice::{Adjacency, Lattice};
use crate::methods::Model;
use crate::partition::Distribution;
use crate::petsc::{Int, Matrix};

/// The triangles one rank assembles and the matrix preallocation of its rows.
pub struct Assembly {
    /// Owned triangles (a triangle belongs to the owner of its lowest new particle).
    pub triangles: Vec<usize>,
    /// Which of each owned triangle's three bond pieces are intact.
    pub active: Vec<[bool; 3]>,
    /// Blocks per owned block row inside this rank's column range.
    pub diag: Vec<Int>,
    /// Blocks per owned block row outside it.
    pub offdiag: Vec<Int>,
    /// The change of variables the matrix is assembled in.
    pub scale: DofScale,
}

impl Assembly {
    /// The share of `rank`, assembled in the variables of `scale`.
    pub fn new(
        lattice: &Lattice,
        adjacency: &Adjacency,
        dist: &Distribution,
        rank: usize,
        scale: DofScale,
    ) -> Self {
        let triangles: Vec<usize> = (0..lattice.triangles.len())
            .filter(|&t| {
                let lowest = lattice.triangles[t]
                    .iter()
                    .map(|&p| dist.new_of_old[p])
                    .min();
                dist.owner(lowest.expect("three vertices")) == rank
            })
            .collect();
        let owned = dist.owned(rank);
        let mut diag = Vec::with_capacity(owned.len());
        let mut offdiag = Vec::with_capacity(owned.len());
        for new in owned.clone() {
            let old = dist.old_of_new[new];
            let inside = adjacency
                .neighbours(old)
                .iter()
                .filter(|&&q| owned.contains(&dist.new_of_old[q]))
                .count();
            diag.push(1 + inside as Int);
            offdiag.push((adjacency.neighbours(old).len() - inside) as Int);
        }
        let active = vec![[true; 3]; triangles.len()];
        Assembly {
            triangles,
            active,
            diag,
            offdiag,
            scale,
        }
    }

    /// Adds every owned triangle's matrix (intact pieces only) into `mat`.
    pub fn add_to(
        &self,
        mat: &mut Matrix<'_>,
        model: &Model,
        lattice: &Lattice,
        dist: &Distribution,
    ) -> crate::petsc::Result<()> {
        for (&t, &active) in self.triangles.iter().zip(&self.active) {
            let mut k = model.triangle_matrix(&lattice.triangle(t), active);
            self.scale.matrix(&mut k);
            let blocks = lattice.triangles[t].map(|p| dist.new_of_old[p] as Int);
            // k is symmetric, so its column-major storage is the row-major array PETSc reads.
            mat.add_blocked(&blocks, &blocks, k.as_slice())?;
        }
        Ok(())
    }
}
