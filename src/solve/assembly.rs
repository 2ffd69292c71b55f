//! Distributed assembly: each rank adds, for every triangle of its part, the rows of the
//! triangle's matrix that belong to its own particles into one AIJ matrix preallocated
//! exactly from the particle graph. No rank sets another's rows, so no entry crosses
//! ranks and every row is summed in the same order in every run (entries sent to their
//! owner were added in the order they arrived: two runs on 4 ranks differed in the last
//! digits). A triangle shared by parts is computed by each of them. Bond pieces stay
//! addressable (`active`), so breaking some and reassembling reuses the same nonzero
//! pattern. The matrices go in scaled by the method's [`DofScale`].

use super::scaling::DofScale;
use crate::methods::Model;
use crate::partition::local::LocalLattice;
use crate::petsc::{Int, Matrix};
use nalgebra::DMatrix;

/// The triangles one rank assembles and the matrix preallocation of its rows.
pub struct Assembly {
    /// Every local triangle, in the order of its lowest owned particle's row.
    pub triangles: Vec<usize>,
    /// Which of each triangle's three bond pieces are intact.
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
        let triangles = local.by_owned_row();
        Assembly {
            active: vec![[true; 3]; triangles.len()],
            triangles,
            diag,
            offdiag,
            scale,
        }
    }

    /// Adds this rank's rows of every triangle's matrix (intact pieces only) into `mat`.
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
            add_own_rows(mat, &k, lattice.triangles[t], local)?;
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
            add_own_rows(mat, &k, lattice.triangles[t], local)?;
            *active = flags;
        }
        mat.assemble()
    }
}

/// Adds the block rows of the triangle matrix `k` (of `corners`, local particles) that
/// belong to this rank's particles: all of `k` for a triangle inside the part.
fn add_own_rows(
    mat: &mut Matrix<'_>,
    k: &DMatrix<f64>,
    corners: [usize; 3],
    local: &LocalLattice,
) -> crate::petsc::Result<()> {
    let blocks = corners.map(|p| local.new[p] as Int);
    let own: Vec<usize> = (0..3).filter(|&c| corners[c] < local.owned).collect();
    if own.len() == 3 {
        return mat.add_blocked(&blocks, &blocks, k.as_slice());
    }
    let values = own_rows(k, &own, mat.block_size());
    let rows: Vec<Int> = own.iter().map(|&c| blocks[c]).collect();
    mat.add_blocked(&rows, &blocks, &values)
}

/// The block rows `own` of the symmetric matrix `k` (blocks of `bs`), row-major, read
/// as PETSc reads all of `k` for a triangle inside the part: k's column-major storage
/// (row i is column i, equal to the last bit or not), so a triangle adds the same
/// values however the ranks cut it.
fn own_rows(k: &DMatrix<f64>, own: &[usize], bs: usize) -> Vec<f64> {
    let n = k.nrows();
    own.iter()
        .flat_map(|&c| k.as_slice()[c * bs * n..(c + 1) * bs * n].iter().copied())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::own_rows;
    use nalgebra::DMatrix;

    #[test]
    fn own_rows_are_the_block_rows_of_what_a_whole_triangle_adds() {
        // 3 blocks of 2, not symmetric, to see which way it is read: (i, j) = 10 i + j.
        let k = DMatrix::from_fn(6, 6, |i, j| (10 * i + j) as f64);
        assert_eq!(own_rows(&k, &[0, 1, 2], 2), k.as_slice());
        let rows = own_rows(&k, &[0, 2], 2);
        let want: Vec<f64> = [0, 1, 4, 5]
            .iter()
            .flat_map(|&i| (0..6).map(move |j| (10 * j + i) as f64))
            .collect();
        assert_eq!(rows, want);
        assert_eq!(own_rows(&k, &[1], 2).len(), 2 * 6);
    }
}
