//! Spring calibration: the paper's lattice-wide `kn, ks` (from alpha, eq. 27), or per
//! triangle, fitting its three pieces' six springs so that the triangle's energy under
//! every uniform strain equals the continuum's.
//!
//! A piece on edge e with springs `kn_e, ks_e` stores `1/2 eps^T (kn_e a_e a_e^T + ks_e
//! b_e b_e^T) eps` for a uniform tensor-shear strain `eps`, where `a_e, b_e` are the rows
//! of the bond transform `T_e`; the continuum stores `1/2 eps^T (A D_t) eps` with `D_t`
//! acting on tensor shear. Matching the six entries of the symmetric 3 x 3 gives six
//! linear equations in the six springs. Where they have one solution, lsm's triangle
//! matrix `B^T (sum_e T_e^T K_e T_e) B = A B^T D_t B` is the CST matrix.

use super::material::Springs;
use super::triangle::{Kinematics, Triangle};
use nalgebra::{Matrix3, SMatrix, SVector};

/// How a triangle's piece springs are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Calibration {
    /// The paper's: `kn, ks` from the lattice-wide alpha, the same for every piece.
    #[default]
    Lattice,
    /// Per triangle: the springs whose energy equals the continuum's (least squares
    /// where no exact fit exists).
    Triangle,
}

impl crate::names::Named for Calibration {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Calibration::Lattice, "lattice"),
        (Calibration::Triangle, "triangle"),
    ];
}
crate::deserialize_named!(Calibration);

/// Below this ratio of the smallest to the largest singular value the fit is not exact:
/// the direction is dropped (least squares of least norm). A triangle within a hair of
/// a right one (30.0001 degrees on a Delaunay lattice) would otherwise fit "exactly"
/// with springs 1e4 times the lattice's, of both signs, and round-off of 1e-12.
pub const RANK_TOL: f64 = 1e-3;

/// A triangle's fitted springs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// Springs of the pieces on local edges 0, 1, 2.
    pub springs: [Springs; 3],
    /// Whether the six equations have one exact solution.
    pub exact: bool,
    /// `|sum_e T_e^T K_e T_e - A D_t| / |A D_t|` (Frobenius): 0 for an exact fit.
    pub residual: f64,
}

impl Fit {
    /// Whether any spring is negative.
    pub fn negative(&self) -> bool {
        self.springs.iter().any(|s| s.kn < 0.0 || s.ks < 0.0)
    }
}

/// The six independent entries of a symmetric 3 x 3 energy matrix on tensor shear,
/// weighted so that their Euclidean norm is the Frobenius norm of the same matrix in
/// Mandel coordinates `[exx, eyy, sqrt 2 exy]`, which does not change when the
/// triangle turns (so neither does a least-squares fit nor its residual).
fn entries(m: &Matrix3<f64>) -> SVector<f64, 6> {
    let r = std::f64::consts::SQRT_2;
    SVector::<f64, 6>::from([
        m[(0, 0)],
        m[(1, 1)],
        0.5 * m[(2, 2)],
        r * m[(0, 1)],
        m[(0, 2)],
        m[(1, 2)],
    ])
}

/// The energy matrix `sum_e T_e^T K_e T_e` of `tri` with `springs`.
pub fn energy_matrix(tri: &Triangle, springs: &[Springs; 3]) -> Matrix3<f64> {
    (0..3)
        .map(|e| {
            let t = tri.t(e);
            t.transpose() * nalgebra::Matrix2::new(springs[e].kn, 0.0, 0.0, springs[e].ks) * t
        })
        .sum()
}

/// Fits `tri`'s springs to the continuum matrix `d_t` (tensor shear): the exact
/// solution, or the least-squares one of least norm.
pub fn fit(tri: &Triangle, d_t: &Matrix3<f64>) -> Fit {
    // Columns per unit spring, scaled by 1 / l_e^2 (each grows with its edge's length
    // squared), so that the rank test sees the angles, not the edge lengths.
    let mut g = SMatrix::<f64, 6, 6>::zeros();
    let scale = [0, 1, 2].map(|e| tri.edge_vector(e).norm_squared());
    for (e, l2) in scale.iter().enumerate() {
        let t = tri.t(e);
        let (a, b) = (t.row(0).transpose(), t.row(1).transpose());
        g.set_column(2 * e, &(entries(&(a * a.transpose())) / *l2));
        g.set_column(2 * e + 1, &(entries(&(b * b.transpose())) / *l2));
    }
    let target = entries(&(d_t * tri.area));
    let svd = g.svd(true, true);
    let smax = svd.singular_values.max();
    let exact = svd.singular_values.min() > RANK_TOL * smax;
    let k = svd
        .solve(&target, RANK_TOL * smax)
        .expect("u and v were computed");
    let springs = [0, 1, 2].map(|e| Springs {
        kn: k[2 * e] / scale[e],
        ks: k[2 * e + 1] / scale[e],
    });
    let residual = (entries(&energy_matrix(tri, &springs)) - target).norm() / target.norm();
    Fit {
        springs,
        exact,
        residual,
    }
}

/// How many of a lattice's triangles fit exactly, only by least squares, or with a
/// negative spring, and the worst residual.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitCounts {
    /// Exact fits.
    pub exact: usize,
    /// Least-squares fits.
    pub least_squares: usize,
    /// Fits with a negative kn or ks.
    pub negative: usize,
    /// The largest relative residual.
    pub worst_residual: f64,
}

impl FitCounts {
    /// Counts the fits of `triangles`.
    pub fn of(triangles: impl Iterator<Item = Triangle>, d_t: &Matrix3<f64>) -> Self {
        let mut c = FitCounts::default();
        for t in triangles {
            let f = fit(&t, d_t);
            if f.exact {
                c.exact += 1;
            } else {
                c.least_squares += 1;
            }
            c.negative += usize::from(f.negative());
            c.worst_residual = c.worst_residual.max(f.residual);
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::material::{Material, Plane};

    fn d_t() -> Matrix3<f64> {
        Material {
            e: 1.0,
            nu: 0.2,
            plane: Plane::Stress,
        }
        .d_matrix_tensor_shear()
    }

    #[test]
    fn an_equilateral_triangle_gets_the_lattice_springs() {
        let s = 3f64.sqrt();
        let tri = Triangle::new([[0.0, 0.0], [2.0, 0.0], [1.0, s]]);
        let f = fit(&tri, &d_t());
        assert!(f.exact && f.residual < 1e-12);
        // alpha of an equilateral lattice: sum l^2 / A over a triangle's three pieces.
        let alpha = 3.0 * 4.0 / tri.area;
        let lattice = Material {
            e: 1.0,
            nu: 0.2,
            plane: Plane::Stress,
        }
        .springs(alpha);
        for s in f.springs {
            assert!(
                (s.kn - lattice.kn).abs() < 1e-12 * lattice.kn,
                "{s:?} {lattice:?}"
            );
            assert!(
                (s.ks - lattice.ks).abs() < 1e-12 * lattice.kn,
                "{s:?} {lattice:?}"
            );
        }
    }

    #[test]
    fn a_general_triangle_fits_and_a_right_triangle_does_not() {
        let general = Triangle::new([[0.0, 0.0], [2.3, 0.4], [0.7, 1.9]]);
        let f = fit(&general, &d_t());
        assert!(f.exact && f.residual < 1e-12, "{f:?}");
        // The half cell of a regular lattice cut by a boundary across its rows.
        let half = Triangle::new([[0.0, 0.0], [0.5, 0.0], [0.0, 3f64.sqrt() / 2.0]]);
        let f = fit(&half, &d_t());
        assert!(!f.exact, "{f:?}");
        // 13 % in the Mandel-Frobenius norm (8 % in others: the size of a miss depends on
        // how it is measured; that it misses does not).
        assert!(f.residual > 0.05 && f.residual < 0.15, "{f:?}");
        // 30-120-30, boundary particles on every other row: fits exactly.
        let obtuse = Triangle::new([[0.0, 0.0], [0.5, 3f64.sqrt() / 2.0], [0.0, 3f64.sqrt()]]);
        let f = fit(&obtuse, &d_t());
        assert!(f.exact && f.residual < 1e-12, "{f:?}");
        assert!(f.negative(), "with a negative spring: {f:?}");
    }

    #[test]
    fn a_fit_turns_with_its_triangle() {
        let turned = |deg: f64| {
            let (s, c) = deg.to_radians().sin_cos();
            let p = [[0.0, 0.0], [0.5, 0.0], [0.0, 3f64.sqrt() / 2.0]]
                .map(|[x, y]| [c * x - s * y, s * x + c * y]);
            fit(&Triangle::new(p), &d_t())
        };
        let base = turned(0.0);
        for deg in [17.0, 40.0, 90.0] {
            let f = turned(deg);
            assert!(
                (f.residual - base.residual).abs() < 1e-12,
                "{deg}: {f:?} {base:?}"
            );
            for (a, b) in f.springs.iter().zip(&base.springs) {
                assert!(
                    (a.kn - b.kn).abs() < 1e-12 && (a.ks - b.ks).abs() < 1e-12,
                    "{deg}"
                );
            }
        }
        // An obtuse, unequal triangle fits exactly, whatever its edge lengths.
        let thin = fit(
            &Triangle::new([[0.0, 0.0], [3.0, 0.0], [1.2, 0.75]]),
            &d_t(),
        );
        assert!(thin.exact && thin.residual < 1e-12, "{thin:?}");
    }
}
