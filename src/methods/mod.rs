//! The three discretisations on one lattice, as pure per-triangle kernels:
//! `fem` (CST), `lsm` (linear DLSM) and `hlsm` (high-order LSM).

pub mod calibration;
pub mod fem;
pub mod hlsm;
pub mod lsm;
pub mod material;
pub mod spectrum;
pub mod triangle;

use hlsm::SubSprings;
use material::{Material, Springs};
use nalgebra::{DMatrix, Matrix3};
use triangle::{Kinematics, Point, Triangle};

/// The three discretisations, without their parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// CST finite elements.
    Fem,
    /// Linear distinct lattice spring model.
    Lsm,
    /// High-order lattice spring model.
    Hlsm,
}

impl crate::names::Named for Kind {
    const NAMES: &'static [(Self, &'static str)] =
        &[(Kind::Fem, "fem"), (Kind::Lsm, "lsm"), (Kind::Hlsm, "hlsm")];
}

/// What `--method` (or a scene's `defaults.method`) selects: one method or all three.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodChoice {
    /// One method.
    One(Kind),
    /// fem, lsm and hlsm, in that order.
    All,
    /// The one predicted to reach a target error cheapest (with `--target-error`).
    Auto,
}

impl crate::names::Named for MethodChoice {
    const NAMES: &'static [(Self, &'static str)] = &[
        (MethodChoice::One(Kind::Fem), "fem"),
        (MethodChoice::One(Kind::Lsm), "lsm"),
        (MethodChoice::One(Kind::Hlsm), "hlsm"),
        (MethodChoice::All, "all"),
        (MethodChoice::Auto, "auto"),
    ];
}
crate::deserialize_named!(MethodChoice);

impl MethodChoice {
    /// The selected methods, in order (`auto` chooses among all three).
    pub fn kinds(self) -> Vec<Kind> {
        match self {
            MethodChoice::One(k) => vec![k],
            MethodChoice::All | MethodChoice::Auto => vec![Kind::Fem, Kind::Lsm, Kind::Hlsm],
        }
    }
}

/// One degree of freedom of a particle, in block order: displacements, then (hlsm) the
/// general strain DOFs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dof {
    /// Displacement along x.
    Ux,
    /// Displacement along y.
    Uy,
    /// hlsm's general DOF `exx`.
    Exx,
    /// hlsm's general DOF `eyy`.
    Eyy,
}

impl Dof {
    /// The two displacement DOFs.
    pub const DISPLACEMENT: [Dof; 2] = [Dof::Ux, Dof::Uy];
    /// All four, the hlsm block.
    pub const ALL: [Dof; 4] = [Dof::Ux, Dof::Uy, Dof::Exx, Dof::Eyy];

    /// Position inside the particle's block.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The displacement DOF along axis 0 (x) or 1 (y).
    pub fn displacement(axis: usize) -> Dof {
        Dof::DISPLACEMENT[axis]
    }

    /// The general strain DOF along axis 0 (`exx`) or 1 (`eyy`).
    pub fn strain(axis: usize) -> Dof {
        [Dof::Exx, Dof::Eyy][axis]
    }
}

/// Which model a run solves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// CST finite elements.
    Fem,
    /// Linear distinct lattice spring model.
    Lsm,
    /// High-order lattice spring model.
    Hlsm(SubSprings),
}

impl Method {
    /// The method of `kind`; `subs` applies to hlsm.
    pub fn new(kind: Kind, subs: SubSprings) -> Self {
        match kind {
            Kind::Fem => Method::Fem,
            Kind::Lsm => Method::Lsm,
            Kind::Hlsm => Method::Hlsm(subs),
        }
    }

    /// Which of the three.
    pub fn kind(&self) -> Kind {
        match self {
            Method::Fem => Kind::Fem,
            Method::Lsm => Kind::Lsm,
            Method::Hlsm(_) => Kind::Hlsm,
        }
    }

    /// `fem`, `lsm` or `hlsm`.
    pub fn name(&self) -> &'static str {
        crate::names::Named::name(self.kind())
    }

    /// A particle's DOFs, in block order.
    pub fn dofs(&self) -> &'static [Dof] {
        match self {
            Method::Hlsm(_) => &Dof::ALL,
            _ => &Dof::DISPLACEMENT,
        }
    }

    /// DOFs per particle, which is also the matrix block size.
    pub fn dofs_per_particle(&self) -> usize {
        self.dofs().len()
    }

    /// Whether the method is made of springs (lsm, hlsm; fem is not).
    pub fn has_springs(&self) -> bool {
        *self != Method::Fem
    }

    /// Whether particles carry the general strain DOFs (hlsm).
    pub fn has_strain_dofs(&self) -> bool {
        self.dofs().contains(&Dof::Exx)
    }
}

/// A method with its material data: all a triangle kernel needs.
#[derive(Clone, Debug)]
pub struct Model {
    /// The discretisation.
    pub method: Method,
    /// The material.
    pub material: Material,
    /// Lattice constant of eq. (27).
    pub alpha2d: f64,
    /// Spring parameters from `material` and `alpha2d`.
    pub springs: Springs,
    /// How each triangle's piece springs are chosen (lsm, hlsm).
    pub calibration: calibration::Calibration,
    d: Matrix3<f64>,
}

impl Model {
    /// Builds the model; `alpha2d` is the lattice's `sum l^2 / A` over bond pieces.
    pub fn new(method: Method, material: Material, alpha2d: f64) -> Self {
        Model {
            method,
            material,
            alpha2d,
            springs: material.springs(alpha2d),
            calibration: calibration::Calibration::Lattice,
            d: material.d_matrix(),
        }
    }

    /// The same model with `calibration`.
    pub fn calibrated(mut self, calibration: calibration::Calibration) -> Self {
        self.calibration = calibration;
        self
    }

    /// The springs of the pieces on `tri`'s local edges 0, 1, 2.
    pub fn piece_springs(&self, tri: &Triangle) -> [Springs; 3] {
        match self.calibration {
            calibration::Calibration::Lattice => [self.springs; 3],
            calibration::Calibration::Triangle => {
                calibration::fit(tri, &self.material.d_matrix_tensor_shear()).springs
            }
        }
    }

    /// Size of a triangle's matrix: 3 particles times the DOFs per particle.
    pub fn triangle_dofs(&self) -> usize {
        3 * self.method.dofs_per_particle()
    }

    /// Stiffness of one triangle with the given bond pieces active (`fem` ignores the
    /// mask unless all pieces are inactive), ordered per particle block.
    pub fn triangle_matrix(&self, tri: &Triangle, active: [bool; 3]) -> DMatrix<f64> {
        let n = self.triangle_dofs();
        match self.method {
            Method::Fem if active.iter().any(|&a| a) => {
                DMatrix::from_column_slice(n, n, fem::cst_matrix(tri, &self.d).as_slice())
            }
            Method::Fem => DMatrix::zeros(n, n),
            Method::Lsm => {
                let springs = self.piece_springs(tri);
                let mut k = nalgebra::SMatrix::<f64, 6, 6>::zeros();
                for e in (0..3).filter(|&e| active[e]) {
                    k += lsm::piece_matrix(tri, e, springs[e]);
                }
                DMatrix::from_column_slice(n, n, k.as_slice())
            }
            Method::Hlsm(subs) => {
                let springs = self.piece_springs(tri);
                let mut k = nalgebra::SMatrix::<f64, 12, 12>::zeros();
                for e in (0..3).filter(|&e| active[e]) {
                    k += hlsm::piece_matrix(tri, e, springs[e], subs);
                }
                DMatrix::from_column_slice(n, n, k.as_slice())
            }
        }
    }

    /// Strain `[exx, eyy, exy]` (tensor shear) of the triangle at `x`, from its particles'
    /// DOFs in block order (`u v` or `u v exx eyy` per particle).
    pub fn strain_at(&self, tri: &Triangle, dofs: &[f64], x: Point) -> [f64; 3] {
        let bs = self.method.dofs_per_particle();
        let mut u = nalgebra::SVector::<f64, 6>::zeros();
        let mut uhat = nalgebra::SVector::<f64, 6>::zeros();
        for v in 0..3 {
            for c in 0..2 {
                u[2 * v + c] = dofs[bs * v + Dof::displacement(c).index()];
                if self.method.has_strain_dofs() {
                    uhat[2 * v + c] = dofs[bs * v + Dof::strain(c).index()];
                }
            }
        }
        let mut s = tri.b() * u;
        if self.method.has_strain_dofs() {
            s += tri.bhat(x) * uhat;
        }
        [s[0], s[1], s[2]]
    }

    /// Displacement `[ux, uy]` of the triangle's field at `x`: linear, plus for hlsm the
    /// enrichment `sum N_i (x - x_i) exx_i`, `sum N_i (y - y_i) eyy_i` of eqs. (10)-(11).
    pub fn displacement_at(&self, tri: &Triangle, dofs: &[f64], x: Point) -> [f64; 2] {
        let bs = self.method.dofs_per_particle();
        let n = tri.shape(x);
        let mut u = [0.0; 2];
        for v in 0..3 {
            for c in 0..2 {
                u[c] += n[v] * dofs[bs * v + Dof::displacement(c).index()];
                if self.method.has_strain_dofs() {
                    u[c] += n[v] * (x[c] - tri.p[v][c]) * dofs[bs * v + Dof::strain(c).index()];
                }
            }
        }
        u
    }

    /// The largest normal deformation (elongation, length units; negative in compression)
    /// of the bond piece on local edge `edge`: `(T_e eps)_0` with the triangle's strain,
    /// for hlsm the largest over the piece's sub springs, `eps = B u + Bhat(x_j) uhat`.
    pub fn piece_elongation(&self, tri: &Triangle, edge: usize, dofs: &[f64]) -> f64 {
        let t = tri.t(edge);
        let normal = |x: Point| {
            let e = self.strain_at(tri, dofs, x);
            t[(0, 0)] * e[0] + t[(0, 1)] * e[1] + t[(0, 2)] * e[2]
        };
        match self.method {
            Method::Hlsm(subs) => subs.points(tri, edge).map(normal).fold(f64::MIN, f64::max),
            _ => normal(tri.at([1.0 / 3.0; 3])),
        }
    }

    /// Stress `[sxx, syy, sxy]` from a tensor-shear strain through the continuum D.
    pub fn stress(&self, strain: [f64; 3]) -> [f64; 3] {
        let s = self.d * nalgebra::Vector3::new(strain[0], strain[1], 2.0 * strain[2]);
        [s[0], s[1], s[2]]
    }
}

/// The largest principal value of a stress `[sxx, syy, sxy]`.
pub fn max_principal(s: [f64; 3]) -> f64 {
    let mean = 0.5 * (s[0] + s[1]);
    mean + (0.5 * (s[0] - s[1])).hypot(s[2])
}

#[cfg(test)]
mod tests;
