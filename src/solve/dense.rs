//! Serial dense assembly and solve of small lattices: the reference the distributed
//! path is tested against, and a tool to inspect spectra. Not for large problems.

use crate::lattice::Lattice;
use crate::methods::Model;
use nalgebra::{DMatrix, DVector};

/// Global stiffness (particle blocks in original numbering), all bond pieces intact.
pub fn stiffness(lattice: &Lattice, model: &Model) -> DMatrix<f64> {
    stiffness_with(lattice, model, |_| [true; 3])
}

/// Global stiffness with the bond pieces `active` per triangle.
pub fn stiffness_with(
    lattice: &Lattice,
    model: &Model,
    active: impl Fn(usize) -> [bool; 3],
) -> DMatrix<f64> {
    let bs = model.method.dofs_per_particle();
    let n = lattice.points.len() * bs;
    let mut k = DMatrix::zeros(n, n);
    for (t, verts) in lattice.triangles.iter().enumerate() {
        let kt = model.triangle_matrix(&lattice.triangle(t), active(t));
        for (a, &pa) in verts.iter().enumerate() {
            for (b, &pb) in verts.iter().enumerate() {
                for i in 0..bs {
                    for j in 0..bs {
                        k[(pa * bs + i, pb * bs + j)] += kt[(a * bs + i, b * bs + j)];
                    }
                }
            }
        }
    }
    k
}

/// Solves `K u = f` with `u[dof] = value` for each prescribed `(dof, value)`, by
/// eliminating those DOFs. `None` if the reduced matrix is singular.
pub fn solve(
    k: &DMatrix<f64>,
    f: &DVector<f64>,
    prescribed: &[(usize, f64)],
) -> Option<DVector<f64>> {
    let n = k.nrows();
    let mut u = DVector::zeros(n);
    let mut fixed = vec![false; n];
    for &(d, v) in prescribed {
        fixed[d] = true;
        u[d] = v;
    }
    let free: Vec<usize> = (0..n).filter(|&d| !fixed[d]).collect();
    let rhs = f - k * &u;
    let kff = DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])]);
    let ff = DVector::from_fn(free.len(), |i, _| rhs[free[i]]);
    let uf = kff.lu().solve(&ff)?;
    for (i, &d) in free.iter().enumerate() {
        u[d] = uf[i];
    }
    Some(u)
}

/// Eigenvalues of a symmetric matrix, ascending.
pub fn eigenvalues(k: &DMatrix<f64>) -> Vec<f64> {
    let mut ev: Vec<f64> = k.symmetric_eigenvalues().iter().copied().collect();
    ev.sort_by(f64::total_cmp);
    ev
}

/// Number of eigenvalues below `1e-10` times the largest in magnitude.
pub fn zero_eigenvalues(k: &DMatrix<f64>) -> usize {
    let ev = eigenvalues(k);
    let max = ev.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    ev.iter().filter(|v| v.abs() < 1e-10 * max).count()
}

#[cfg(test)]
mod tests;
