//! Per-particle results recovered from the solution: displacement, strain, stress and
//! (hlsm) the general DOFs.

use crate::lattice::Lattice;
use crate::methods::{Dof, Model};

/// A quantity a probe samples or a closed form gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Displacement along x.
    Ux,
    /// Displacement along y.
    Uy,
    /// Strain xx.
    Exx,
    /// Strain yy.
    Eyy,
    /// Tensor shear strain xy.
    Exy,
    /// Stress xx.
    Sxx,
    /// Stress yy.
    Syy,
    /// Shear stress xy.
    Sxy,
    /// Normal traction `n.sigma.n` on a supported boundary part, from the reaction
    /// forces of its particles (probes `on` a part only).
    Traction,
}

impl crate::names::Named for Quantity {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Quantity::Ux, "ux"),
        (Quantity::Uy, "uy"),
        (Quantity::Exx, "exx"),
        (Quantity::Eyy, "eyy"),
        (Quantity::Exy, "exy"),
        (Quantity::Sxx, "sxx"),
        (Quantity::Syy, "syy"),
        (Quantity::Sxy, "sxy"),
        (Quantity::Traction, "traction"),
    ];
}
crate::deserialize_named!(Quantity);

/// Which field a quantity reads, and which component of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    /// `[ux, uy][axis]`.
    Displacement(usize),
    /// `[exx, eyy, exy][c]`.
    Strain(usize),
    /// `[sxx, syy, sxy][c]`.
    Stress(usize),
    /// The normal traction of a boundary, from forces.
    Traction,
}

impl Quantity {
    /// The field and component.
    pub fn component(self) -> Component {
        match self {
            Quantity::Ux => Component::Displacement(0),
            Quantity::Uy => Component::Displacement(1),
            Quantity::Exx => Component::Strain(0),
            Quantity::Eyy => Component::Strain(1),
            Quantity::Exy => Component::Strain(2),
            Quantity::Sxx => Component::Stress(0),
            Quantity::Syy => Component::Stress(1),
            Quantity::Sxy => Component::Stress(2),
            Quantity::Traction => Component::Traction,
        }
    }
}

/// Particle fields, original particle numbering.
#[derive(Clone, Debug)]
pub struct Fields {
    /// `[ux, uy]`.
    pub displacement: Vec<[f64; 2]>,
    /// `[exx, eyy, exy]`, tensor shear.
    pub strain: Vec<[f64; 3]>,
    /// `[sxx, syy, sxy]` from the continuum matrix.
    pub stress: Vec<[f64; 3]>,
    /// `[exx, eyy]` general DOFs (hlsm only).
    pub general_dofs: Option<Vec<[f64; 2]>>,
}

/// Nodal strain = area-weighted mean over the adjacent triangles of each triangle's
/// strain evaluated at the particle (the enriched field for hlsm); stress = D strain.
pub fn recover(lattice: &Lattice, model: &Model, dofs: &[f64]) -> Fields {
    let bs = model.method.dofs_per_particle();
    let n = lattice.points.len();
    let mut strain = vec![[0.0; 3]; n];
    let mut weight = vec![0.0; n];
    let mut local = vec![0.0; 3 * bs];
    for (t, verts) in lattice.triangles.iter().enumerate() {
        let tri = lattice.triangle(t);
        for (v, &p) in verts.iter().enumerate() {
            local[v * bs..(v + 1) * bs].copy_from_slice(&dofs[p * bs..(p + 1) * bs]);
        }
        for (v, &p) in verts.iter().enumerate() {
            let s = model.strain_at(&tri, &local, tri.p[v]);
            for c in 0..3 {
                strain[p][c] += tri.area * s[c];
            }
            weight[p] += tri.area;
        }
    }
    for (s, w) in strain.iter_mut().zip(&weight) {
        if *w > 0.0 {
            s.iter_mut().for_each(|c| *c /= w);
        }
    }
    let stress = strain.iter().map(|&s| model.stress(s)).collect();
    let at = |p: usize, d: Dof| dofs[p * bs + d.index()];
    let displacement = (0..n).map(|p| [at(p, Dof::Ux), at(p, Dof::Uy)]).collect();
    let general_dofs = model
        .method
        .has_strain_dofs()
        .then(|| (0..n).map(|p| [at(p, Dof::Exx), at(p, Dof::Eyy)]).collect());
    Fields {
        displacement,
        strain,
        stress,
        general_dofs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::regular;
    use crate::methods::material::{Material, Plane};
    use crate::methods::Method;

    #[test]
    fn a_linear_field_gives_its_uniform_strain_and_stress() {
        let l = regular::rectangle(4.0, 2.0, 0.5).unwrap();
        let m = Model::new(
            Method::Fem,
            Material {
                e: 10.0,
                nu: 0.25,
                plane: Plane::Strain,
            },
            l.alpha2d(),
        );
        let dofs: Vec<f64> = l
            .points
            .iter()
            .flat_map(|p| [0.01 * p[0] + 0.02 * p[1], -0.03 * p[1]])
            .collect();
        let f = recover(&l, &m, &dofs);
        let expect_strain = [0.01, -0.03, 0.01];
        let expect_stress = m.stress(expect_strain);
        for p in 0..l.points.len() {
            for c in 0..3 {
                assert!((f.strain[p][c] - expect_strain[c]).abs() < 1e-14);
                assert!((f.stress[p][c] - expect_stress[c]).abs() < 1e-12);
            }
        }
        assert!(f.general_dofs.is_none());
    }
}
