//! High-order LSM bond piece, eqs. (9)-(24): 4 DOFs per particle `[u v exx eyy]`, each
//! piece split into N sub springs placed by a layout of Table 1.

use super::material::Springs;
use super::triangle::{Kinematics, Triangle};
use super::Dof;
use nalgebra::{Matrix2, SMatrix};

/// Sub-spring layout of Table 1 (weights on edge start, edge end, opposite vertex).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Both sub springs at the bond's midpoint.
    A,
    /// At the quarter points of the bond.
    B,
    /// Both inside the triangle at (0.4, 0.4, 0.2).
    C,
    /// Inside the triangle, spread along the bond (recommended).
    D,
}

impl crate::names::Named for Layout {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Layout::A, "a"),
        (Layout::B, "b"),
        (Layout::C, "c"),
        (Layout::D, "d"),
    ];
}
crate::deserialize_named!(Layout);

impl Layout {
    /// Table 1: barycentric weights of sub springs I and II.
    pub fn weights(self) -> [[f64; 3]; 2] {
        match self {
            Layout::A => [[0.5, 0.5, 0.0], [0.5, 0.5, 0.0]],
            Layout::B => [[0.75, 0.25, 0.0], [0.25, 0.75, 0.0]],
            Layout::C => [[0.4, 0.4, 0.2], [0.4, 0.4, 0.2]],
            Layout::D => [[0.55, 0.3, 0.15], [0.3, 0.55, 0.15]],
        }
    }
}

/// How a bond piece is split into sub springs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubSprings {
    /// Where the sub springs sit.
    pub layout: Layout,
    /// How many (N >= 1).
    pub count: usize,
}

impl SubSprings {
    /// Barycentric weights (on edge start, edge end, opposite vertex) of sub spring `j`.
    /// For N = 2 these are Table 1's I and II; N > 2 spaces the springs evenly from I to
    /// II; N = 1 puts the one spring halfway between them.
    pub fn weights(&self, j: usize) -> [f64; 3] {
        let [w1, w2] = self.layout.weights();
        let t = if self.count == 1 {
            0.5
        } else {
            j as f64 / (self.count - 1) as f64
        };
        [0, 1, 2].map(|c| w1[c] + t * (w2[c] - w1[c]))
    }

    /// Where the sub springs of local edge `edge` of `tri` sit.
    pub fn points<'a>(
        &'a self,
        tri: &'a Triangle,
        edge: usize,
    ) -> impl Iterator<Item = [f64; 2]> + 'a {
        let (i, j, o) = Triangle::edge_vertices(edge);
        (0..self.count).map(move |s| {
            let w = self.weights(s);
            let mut bary = [0.0; 3];
            bary[i] = w[0];
            bary[j] = w[1];
            bary[o] = w[2];
            tri.at(bary)
        })
    }
}

/// Local DOF of the 12x12 piece matrix for vertex `v` and DOF `d`: per-particle blocks
/// `[u v exx eyy]`.
fn dof(v: usize, d: Dof) -> usize {
    4 * v + d.index()
}

/// Piece matrix (12x12 over the triangle's `[u v exx eyy]` per vertex) of local edge
/// `edge`: `sum_j (1/N) G_j^T diag(kn, ks) G_j`, `G_j = [T B, T Bhat(x_j)]`.
pub fn piece_matrix(
    tri: &Triangle,
    edge: usize,
    springs: Springs,
    subs: SubSprings,
) -> SMatrix<f64, 12, 12> {
    let t = tri.t(edge);
    let tb = t * tri.b();
    let k = Matrix2::new(springs.kn, 0.0, 0.0, springs.ks) / subs.count as f64;
    let mut out = SMatrix::<f64, 12, 12>::zeros();
    for x in subs.points(tri, edge) {
        let tbh = t * tri.bhat(x);
        let mut g = SMatrix::<f64, 2, 12>::zeros();
        for v in 0..3 {
            for (c, (u, e)) in [(Dof::Ux, Dof::Exx), (Dof::Uy, Dof::Eyy)]
                .into_iter()
                .enumerate()
            {
                g.set_column(dof(v, u), &tb.column(2 * v + c));
                g.set_column(dof(v, e), &tbh.column(2 * v + c));
            }
        }
        out += g.transpose() * k * g;
    }
    out
}
