//! Distributed assembly: each rank adds the matrices of the triangles it owns into one
//! AIJ matrix preallocated exactly from the particle graph. Bond pieces stay addressable
//! (`active`), so breaking some and reassembling reuses the same nonzero pattern. The
//! matrices go in scaled by the method's [`DofScale`].

use super::scaling::DofScale;
use crate::methods::Model;
use crate::partition::local::LocalLattice;
use crate::petsc::{Int, Matrix};

/// The triangles one rank assembles and the matrix preallocation of its rows.
pub struct Assembly {
    /// The local triangles assembled here ([`LocalLattice::assembled`]).
    pub triangles: Vec<usize>,
    /// Which of each assembled triangle's three bond pieces are intact.
    pub active: Vec<[bool; 3]>,
    /// Blocks per owned block row inside this rank's column range.
    pub diag: Vec<Int>,
    /// Blocks per owned block row outside it.
    pub offdiag: Vec<Int>,
    /// The change of variables the matrix is assembled in.
    pub scale: DofScale,
}

impl Assembly {
    /// The share of the rank holding `local`, assembled in the variables of `scale`.
    pub fn new(local: &LocalLattice, scale: DofScale) -> Self {
        let (diag, offdiag) = local.preallocation();
        // The particle graph behind the counts is gone: its memory goes back to the
        // system before the matrix takes its own.
        crate::petsc::return_free_heap();
        Assembly {
            triangles: local.assembled.clone(),
            active: vec![[true; 3]; local.assembled.len()],
            diag,
            offdiag,
            scale,
        }
    }

    /// Adds every assembled triangle's matrix (intact pieces only) into `mat`.
    pub fn add_to(
        &self,
        mat: &mut Matrix<'_>,
        model: &Model,
        local: &LocalLattice,
    ) -> crate::petsc::Result<()> {
        let lattice = &local.lattice;
        for (&t, &active) in self.triangles.iter().zip(&self.active) {
            let mut k = model.triangle_matrix(&lattice.triangle(t), active);
            self.scale.matrix(&mut k);
            let blocks = lattice.triangles[t].map(|p| local.new[p] as Int);
            // k is symmetric, so its column-major storage is the row-major array PETSc reads.
            mat.add_blocked(&blocks, &blocks, k.as_slice())?;
        }
        Ok(())
    }

    /// Brings `mat`, assembled with the pieces [`Assembly::active`], to the pieces
    /// `now(t)` of each assembled triangle `t`: each changed triangle adds its new matrix
    /// minus its old one. Collective (every rank finishes the assembly, changed or not).
    pub fn update(
        &mut self,
        mat: &mut Matrix<'_>,
        model: &Model,
        local: &LocalLattice,
        now: impl Fn(usize) -> [bool; 3],
    ) -> crate::petsc::Result<()> {
        let lattice = &local.lattice;
        for (&t, active) in self.triangles.iter().zip(self.active.iter_mut()) {
            let flags = now(t);
            if flags == *active {
                continue;
            }
            let tri = lattice.triangle(t);
            let mut k = model.triangle_matrix(&tri, flags) - model.triangle_matrix(&tri, *active);
            self.scale.matrix(&mut k);
            let blocks = lattice.triangles[t].map(|p| local.new[p] as Int);
            mat.add_blocked(&blocks, &blocks, k.as_slice())?;
            *active = flags;
        }
        mat.assemble()
    }
}
