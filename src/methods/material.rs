//! Elastic material, plane assumption, continuum matrix and spring parameters (25)-(27).

use nalgebra::Matrix3;

/// 2D reduction of 3D elasticity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    /// Plane stress (thin plate), sigma_zz = 0.
    Stress,
    /// Plane strain (long body), eps_zz = 0.
    Strain,
}

impl crate::names::Named for Plane {
    const NAMES: &'static [(Self, &'static str)] =
        &[(Plane::Stress, "stress"), (Plane::Strain, "strain")];
}
crate::deserialize_named!(Plane);

/// Isotropic linear elastic material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Young's modulus.
    pub e: f64,
    /// Poisson's ratio.
    pub nu: f64,
    /// Plane stress or plane strain.
    pub plane: Plane,
}

/// Normal and shear stiffness of one bond piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Springs {
    /// Normal stiffness `kn`.
    pub kn: f64,
    /// Shear stiffness `ks` (negative for nu > 1/3 plane stress, nu > 1/4 plane strain).
    pub ks: f64,
}

impl Material {
    /// Checks `E > 0` and `-1 < nu < 1/2`; the error names the offending key.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.e > 0.0 && self.e.is_finite()) {
            return Err(format!("E = {} must be a finite number > 0", self.e));
        }
        if !(self.nu > -1.0 && self.nu < 0.5) {
            return Err(format!("nu = {} must lie in (-1, 0.5)", self.nu));
        }
        Ok(())
    }

    /// Continuum constitutive matrix acting on `[exx, eyy, gamma_xy]` (engineering shear).
    pub fn d_matrix(&self) -> Matrix3<f64> {
        let (e, nu) = (self.e, self.nu);
        match self.plane {
            Plane::Stress => {
                let c = e / (1.0 - nu * nu);
                Matrix3::new(
                    c,
                    c * nu,
                    0.0,
                    c * nu,
                    c,
                    0.0,
                    0.0,
                    0.0,
                    c * (1.0 - nu) / 2.0,
                )
            }
            Plane::Strain => {
                let c = e / ((1.0 + nu) * (1.0 - 2.0 * nu));
                Matrix3::new(
                    c * (1.0 - nu),
                    c * nu,
                    0.0,
                    c * nu,
                    c * (1.0 - nu),
                    0.0,
                    0.0,
                    0.0,
                    c * (1.0 - 2.0 * nu) / 2.0,
                )
            }
        }
    }

    /// The same matrix acting on the tensor-shear strain `[exx, eyy, exy]`.
    pub fn d_matrix_tensor_shear(&self) -> Matrix3<f64> {
        let m = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 2.0));
        m * self.d_matrix() * m
    }

    /// Spring parameters of eqs. (25) (plane stress) and (26) (plane strain).
    pub fn springs(&self, alpha2d: f64) -> Springs {
        let (e, nu, a) = (self.e, self.nu, alpha2d);
        match self.plane {
            Plane::Stress => Springs {
                kn: 2.0 * e / (a * (1.0 - nu)),
                ks: 2.0 * e * (1.0 - 3.0 * nu) / (a * (1.0 - nu * nu)),
            },
            Plane::Strain => {
                let q = a * (1.0 + nu) * (1.0 - 2.0 * nu);
                Springs {
                    kn: 2.0 * e / q,
                    ks: 2.0 * e * (1.0 - 4.0 * nu) / q,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn springs_reproduce_appendix_b7_omega() {
        // Omega = alpha/8 [[3kn+ks, kn-ks, 0], [kn-ks, 3kn+ks, 0], [0, 0, kn+ks]] must equal D.
        for plane in [Plane::Stress, Plane::Strain] {
            for nu in [-0.3, 0.0, 0.2, 0.3, 0.45] {
                let m = Material { e: 7.0, nu, plane };
                let alpha = 3.7;
                let s = m.springs(alpha);
                let omega = Matrix3::new(
                    3.0 * s.kn + s.ks,
                    s.kn - s.ks,
                    0.0,
                    s.kn - s.ks,
                    3.0 * s.kn + s.ks,
                    0.0,
                    0.0,
                    0.0,
                    s.kn + s.ks,
                ) * (alpha / 8.0);
                assert!((omega - m.d_matrix()).norm() < 1e-12 * m.d_matrix().norm());
            }
        }
    }

    #[test]
    fn shear_spring_changes_sign_at_the_documented_nu() {
        let s = |plane, nu| Material { e: 1.0, nu, plane }.springs(1.0).ks;
        assert!(s(Plane::Stress, 0.33) > 0.0 && s(Plane::Stress, 0.34) < 0.0);
        assert!(s(Plane::Strain, 0.24) > 0.0 && s(Plane::Strain, 0.26) < 0.0);
    }

    #[test]
    fn validate_rejects_out_of_range() {
        let m = |e, nu| {
            Material {
                e,
                nu,
                plane: Plane::Stress,
            }
            .validate()
        };
        assert!(m(1.0, 0.2).is_ok());
        assert!(m(1.0, 0.5).is_err());
        assert!(m(1.0, -1.0).is_err());
        assert!(m(0.0, 0.2).is_err());
        assert!(m(f64::NAN, 0.2).is_err());
    }
}
