//! Linear DLSM bond piece, eq. (8): the piece's spring reads its triangle's strain.

use super::material::Springs;
use super::triangle::{Kinematics, Triangle};
use nalgebra::{Matrix2, SMatrix};

/// Piece matrix (6x6 over the triangle's `[u1 v1 u2 v2 u3 v3]`) of local edge `edge`:
/// `(T B)^T diag(kn, ks) (T B)`.
pub fn piece_matrix(tri: &Triangle, edge: usize, springs: Springs) -> SMatrix<f64, 6, 6> {
    let tb = tri.t(edge) * tri.b();
    tb.transpose() * Matrix2::new(springs.kn, 0.0, 0.0, springs.ks) * tb
}
