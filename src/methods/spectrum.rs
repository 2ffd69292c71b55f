//! Spectra of triangle matrices: zero-energy modes beyond the expected ones (rigid
//! motion, and for hlsm the two dependence vectors), negative eigenvalues, condition.

use super::triangle::Triangle;
use super::{Method, Model};
use nalgebra::DMatrix;
use serde::Serialize;

/// What the eigenvalues of one symmetric matrix say.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spectrum {
    /// Eigenvalues with `|lambda| < 1e-10 max |lambda|`.
    pub zero: usize,
    /// Eigenvalues below `-1e-10 max |lambda|`.
    pub negative: usize,
    /// `max |lambda| / min |lambda|` over the nonzero eigenvalues.
    pub condition: f64,
}

/// The spectrum of a symmetric matrix.
pub fn spectrum(k: &DMatrix<f64>) -> Spectrum {
    let ev = k.symmetric_eigenvalues();
    let max = ev.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-10 * max;
    let nonzero = ev.iter().filter(|v| v.abs() >= tol).map(|v| v.abs());
    let min = nonzero.fold(f64::INFINITY, f64::min);
    Spectrum {
        zero: ev.iter().filter(|v| v.abs() < tol).count(),
        negative: ev.iter().filter(|&&v| v < -tol).count(),
        condition: if min.is_finite() {
            max / min
        } else {
            f64::INFINITY
        },
    }
}

/// Zero-energy modes every triangle of `method` has: 3 rigid, plus 2 dependence for hlsm.
pub fn expected_zero_modes(method: Method) -> usize {
    if let Method::Hlsm(_) = method {
        5
    } else {
        3
    }
}

/// Spurious zero-energy modes of one triangle, on a generic (irregular) triangle: 1 for
/// hlsm layouts a and c and for one sub spring per piece, 0 otherwise.
pub fn spurious_per_triangle(model: &Model) -> usize {
    let tri = Triangle::new([[0.1, 0.0], [1.3, 0.2], [0.4, 0.9]]);
    spectrum(&model.triangle_matrix(&tri, [true; 3]))
        .zero
        .saturating_sub(expected_zero_modes(model.method))
}

/// The spurious modes a method's sub-spring layout leaves in a triangle, whatever the
/// material (counted with nu = 0.2, plane stress). With `ks = 0` (nu = 1/3 plane stress,
/// 1/4 plane strain) hlsm triangles have one more, whatever the layout.
pub fn layout_spurious_modes(method: Method) -> usize {
    let reference = super::material::Material {
        e: 1.0,
        nu: 0.2,
        plane: super::material::Plane::Stress,
    };
    spurious_per_triangle(&Model::new(method, reference, 3.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::hlsm::{Layout, SubSprings};
    use crate::methods::material::{Material, Plane};

    fn model(method: Method, nu: f64) -> Model {
        Model::new(
            method,
            Material {
                e: 1.0,
                nu,
                plane: Plane::Stress,
            },
            3.0,
        )
    }

    #[test]
    fn spurious_modes_per_layout_are_pinned() {
        let h = |layout, count| Method::Hlsm(SubSprings { layout, count });
        assert_eq!(spurious_per_triangle(&model(Method::Fem, 0.2)), 0);
        assert_eq!(spurious_per_triangle(&model(Method::Lsm, 0.2)), 0);
        assert_eq!(spurious_per_triangle(&model(h(Layout::A, 2), 0.2)), 1);
        assert_eq!(spurious_per_triangle(&model(h(Layout::B, 2), 0.2)), 0);
        assert_eq!(spurious_per_triangle(&model(h(Layout::C, 2), 0.2)), 1);
        assert_eq!(spurious_per_triangle(&model(h(Layout::D, 2), 0.2)), 0);
        assert_eq!(spurious_per_triangle(&model(h(Layout::D, 1), 0.2)), 1);
        // ks = 0 takes the shear springs away: one more mode for hlsm, none for lsm.
        assert_eq!(spurious_per_triangle(&model(h(Layout::D, 2), 1.0 / 3.0)), 1);
        assert_eq!(spurious_per_triangle(&model(Method::Lsm, 1.0 / 3.0)), 0);
        assert_eq!(layout_spurious_modes(h(Layout::D, 2)), 0);
        assert_eq!(layout_spurious_modes(h(Layout::C, 2)), 1);
        // ks = 0 takes the shear springs away: one more mode for hlsm, none for lsm.
        assert_eq!(spurious_per_triangle(&model(h(Layout::D, 2), 1.0 / 3.0)), 1);
        assert_eq!(spurious_per_triangle(&model(Method::Lsm, 1.0 / 3.0)), 0);
        assert_eq!(layout_spurious_modes(h(Layout::D, 2)), 0);
        assert_eq!(layout_spurious_modes(h(Layout::C, 2)), 1);
    }

    #[test]
    fn negative_shear_springs_make_irregular_triangles_indefinite() {
        let flat = Triangle::new([[0.0, 0.0], [1.0, 0.0], [0.5, 0.2]]);
        let s = |m: Method, nu| spectrum(&model(m, nu).triangle_matrix(&flat, [true; 3]));
        let h = Method::Hlsm(SubSprings {
            layout: Layout::D,
            count: 2,
        });
        assert_eq!(s(Method::Lsm, 0.2).negative, 0);
        assert_eq!(s(h, 0.2).negative, 0);
        // ks < 0: a flat triangle's springs no longer make a positive definite matrix.
        assert!(s(Method::Lsm, 0.45).negative > 0);
        assert!(s(h, 0.45).negative > 0);
        // fem stays semi-definite whatever nu.
        assert_eq!(s(Method::Fem, 0.45).negative, 0);
        assert!(s(Method::Fem, 0.2).condition.is_finite());
    }
}
