//! Constant-strain triangle (CST) finite element with the continuum matrix D.

use super::triangle::{Kinematics, Triangle};
use nalgebra::{Matrix3, SMatrix};

/// CST stiffness (6x6 over `[u1 v1 u2 v2 u3 v3]`): `A Be^T D Be`, unit thickness,
/// `D` acting on engineering shear (so `Be` has twice B's shear row).
pub fn cst_matrix(tri: &Triangle, d: &Matrix3<f64>) -> SMatrix<f64, 6, 6> {
    let mut be = tri.b();
    for c in 0..6 {
        be[(2, c)] *= 2.0;
    }
    be.transpose() * d * be * tri.area
}
