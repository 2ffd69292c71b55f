//! Per-particle results recovered from the solution: displacement, strain, stress and
//! (hlsm) the general DOFs.

use crate::lattice::Lattice;
use crate::methods::triangle::{Kinematics, Point, Triangle};
use crate::methods::{Dof, Method, Model};

/// Where a triangle's strain is evaluated for its particles (hlsm's strain varies over
/// the triangle; fem's and lsm's is constant, so every choice gives the same for them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Recovery {
    /// The enriched strain at the particle itself.
    Particle,
    /// The enriched strain at the triangle's centroid.
    #[default]
    Centroid,
    /// The linear part `B u` only (the enrichment left out).
    Linear,
    /// The mean of the enriched strain over the sub-spring points of the three pieces.
    Subsprings,
}

impl crate::names::Named for Recovery {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Recovery::Particle, "particle"),
        (Recovery::Centroid, "centroid"),
        (Recovery::Linear, "linear"),
        (Recovery::Subsprings, "subsprings"),
    ];
}
crate::deserialize_named!(Recovery);

/// The strain `[exx, eyy, exy]` a triangle gives its local vertex `v` under `recovery`,
/// from its particles' DOFs in block order.
pub fn triangle_strain(
    model: &Model,
    tri: &Triangle,
    local: &[f64],
    v: usize,
    recovery: Recovery,
) -> [f64; 3] {
    let at = |x: Point| model.strain_at(tri, local, x);
    match (recovery, model.method) {
        (Recovery::Particle, _) => at(tri.p[v]),
        (Recovery::Centroid, _) | (Recovery::Subsprings, Method::Fem | Method::Lsm) => {
            at(tri.at([1.0 / 3.0; 3]))
        }
        (Recovery::Linear, _) => {
            let bs = model.method.dofs_per_particle();
            let mut u = nalgebra::SVector::<f64, 6>::zeros();
            for w in 0..3 {
                for c in 0..2 {
                    u[2 * w + c] = local[bs * w + Dof::displacement(c).index()];
                }
            }
            let s = tri.b() * u;
            [s[0], s[1], s[2]]
        }
        (Recovery::Subsprings, Method::Hlsm(subs)) => {
            let (mut sum, mut count) = ([0.0; 3], 0.0);
            for x in (0..3).flat_map(|e| subs.points(tri, e)) {
                let s = at(x);
                (0..3).for_each(|c| sum[c] += s[c]);
                count += 1.0;
            }
            sum.map(|s| s / count)
        }
    }
}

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
    /// Where the triangles' strains were evaluated.
    pub recovery: Recovery,
}

/// Nodal strain = area-weighted mean over the adjacent triangles of each triangle's
/// strain evaluated as `recovery` says ([`triangle_strain`]); stress = D strain.
pub fn recover(lattice: &Lattice, model: &Model, dofs: &[f64], recovery: Recovery) -> Fields {
    recover_rows(lattice, model, dofs, recovery, 0..lattice.points.len())
}

/// [`recover`] for the particles `rows` only (the same values, in the same order of
/// summation): a rank's block of the result file.
pub fn recover_rows(
    lattice: &Lattice,
    model: &Model,
    dofs: &[f64],
    recovery: Recovery,
    rows: std::ops::Range<usize>,
) -> Fields {
    let bs = model.method.dofs_per_particle();
    let mut strain = vec![[0.0; 3]; rows.len()];
    let mut weight = vec![0.0; rows.len()];
    let mut local = vec![0.0; 3 * bs];
    for (t, verts) in lattice.triangles.iter().enumerate() {
        if !verts.iter().any(|p| rows.contains(p)) {
            continue;
        }
        let tri = lattice.triangle(t);
        for (v, &p) in verts.iter().enumerate() {
            local[v * bs..(v + 1) * bs].copy_from_slice(&dofs[p * bs..(p + 1) * bs]);
        }
        for (v, &p) in verts.iter().enumerate().filter(|(_, p)| rows.contains(p)) {
            let s = triangle_strain(model, &tri, &local, v, recovery);
            let k = p - rows.start;
            // The weighted mean kept as a mean, not a sum of area x strain: that
            // product underflowed on a body of 1e-88 (areas of 1e-180), whose stress
            // read 0.
            weight[k] += tri.area;
            let share = tri.area / weight[k];
            for c in 0..3 {
                strain[k][c] += share * (s[c] - strain[k][c]);
            }
        }
    }
    let stress = strain.iter().map(|&s| model.stress(s)).collect();
    let at = |p: usize, d: Dof| dofs[p * bs + d.index()];
    let displacement = rows
        .clone()
        .map(|p| [at(p, Dof::Ux), at(p, Dof::Uy)])
        .collect();
    let general_dofs = model
        .method
        .has_strain_dofs()
        .then(|| rows.map(|p| [at(p, Dof::Exx), at(p, Dof::Eyy)]).collect());
    Fields {
        displacement,
        strain,
        stress,
        general_dofs,
        recovery,
    }
}

#[cfg(test)]
impl Fields {
    /// The fields of particles `rows` alone.
    pub fn rows(&self, rows: std::ops::Range<usize>) -> Fields {
        Fields {
            displacement: self.displacement[rows.clone()].to_vec(),
            strain: self.strain[rows.clone()].to_vec(),
            stress: self.stress[rows.clone()].to_vec(),
            general_dofs: self.general_dofs.as_ref().map(|g| g[rows].to_vec()),
            recovery: self.recovery,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::regular;
    use crate::methods::material::{Material, Plane};
    use crate::methods::Method;

    /// fem in plane strain (E = 10, nu = 0.25) on `l`.
    fn fem_on(l: &Lattice) -> Model {
        let mat = Material {
            e: 10.0,
            nu: 0.25,
            plane: Plane::Strain,
        };
        Model::new(Method::Fem, mat, l.alpha2d())
    }

    #[test]
    fn a_linear_field_gives_its_uniform_strain_and_stress() {
        let l = regular::rectangle(4.0, 2.0, 0.5).unwrap();
        let m = fem_on(&l);
        let dofs: Vec<f64> = l
            .points
            .iter()
            .flat_map(|p| [0.01 * p[0] + 0.02 * p[1], -0.03 * p[1]])
            .collect();
        let f = recover(&l, &m, &dofs, Recovery::Particle);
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

    #[test]
    fn a_tiny_body_under_a_tiny_field_recovers_its_strain() {
        // A body of 4e-90 under displacements of 1e-280: area x strain underflowed, and
        // the stress read 0.
        let l = regular::rectangle(4e-90, 2e-90, 0.5e-90).unwrap();
        let m = fem_on(&l);
        let dofs: Vec<f64> = l
            .points
            .iter()
            .flat_map(|p| [1e-190 * p[0], -3e-190 * p[1]])
            .collect();
        let f = recover(&l, &m, &dofs, Recovery::Particle);
        for p in 0..l.points.len() {
            assert!(
                (f.strain[p][0] / 1e-190 - 1.0).abs() < 1e-12,
                "{:?}",
                f.strain[p]
            );
            assert!(
                (f.strain[p][1] / -3e-190 - 1.0).abs() < 1e-12,
                "{:?}",
                f.strain[p]
            );
        }
    }

    #[test]
    fn a_block_of_rows_has_the_whole_recovery_bit_for_bit() {
        use crate::methods::hlsm::{Layout, SubSprings};
        let l = regular::rectangle(4.0, 2.0, 0.5).unwrap();
        let mat = Material {
            e: 10.0,
            nu: 0.25,
            plane: Plane::Stress,
        };
        let hlsm = Method::Hlsm(SubSprings {
            layout: Layout::D,
            count: 2,
        });
        let m = Model::new(hlsm, mat, l.alpha2d());
        let n = l.points.len();
        // A field with curvature, so neighbouring particles differ.
        let dofs: Vec<f64> = l
            .points
            .iter()
            .flat_map(|p| [p[0] * p[1], p[0].sin(), 0.1 * p[1], -0.2 * p[0]])
            .collect();
        let whole = recover(&l, &m, &dofs, Recovery::Centroid);
        for rows in [0..n / 3, n / 3..n / 2, n / 2..n, 5..5] {
            let part = recover_rows(&l, &m, &dofs, Recovery::Centroid, rows.clone());
            let cut = whole.rows(rows.clone());
            assert_eq!(part.displacement, cut.displacement, "{rows:?}");
            assert_eq!(part.strain, cut.strain, "{rows:?}");
            assert_eq!(part.stress, cut.stress, "{rows:?}");
            assert_eq!(part.general_dofs, cut.general_dofs, "{rows:?}");
        }
        assert_ne!(whole.strain[0], whole.strain[n - 1]);
    }

    #[test]
    fn hlsm_strain_by_recovery_at_the_particle_the_centroid_and_linear() {
        use crate::methods::hlsm::{Layout, SubSprings};
        let tri = Triangle::new([[0.0, 0.0], [1.2, 0.1], [0.3, 0.9]]);
        let mat = Material {
            e: 1.0,
            nu: 0.2,
            plane: Plane::Stress,
        };
        let m = Model::new(
            Method::Hlsm(SubSprings {
                layout: Layout::D,
                count: 2,
            }),
            mat,
            3.0,
        );
        // u v exx eyy per particle: a linear field plus enrichment DOFs.
        let local = [
            0.0, 0.0, 0.3, -0.1, 0.012, 0.001, 0.2, 0.05, 0.003, 0.009, -0.4, 0.3,
        ];
        let s = |r, v| triangle_strain(&m, &tri, &local, v, r);
        let c = tri.at([1.0 / 3.0; 3]);
        assert_eq!(s(Recovery::Centroid, 0), m.strain_at(&tri, &local, c));
        assert_eq!(
            s(Recovery::Particle, 1),
            m.strain_at(&tri, &local, tri.p[1])
        );
        assert_ne!(s(Recovery::Particle, 1), s(Recovery::Centroid, 1));
        // The strain is linear over the triangle and layout d's points are symmetric
        // about the centroid: their mean is the centroid's strain.
        for k in 0..3 {
            assert!((s(Recovery::Subsprings, 0)[k] - s(Recovery::Centroid, 0)[k]).abs() < 1e-15);
        }
        // The linear part: hlsm with every enrichment DOF zeroed.
        let mut plain = local;
        for p in 0..3 {
            plain[4 * p + 2] = 0.0;
            plain[4 * p + 3] = 0.0;
        }
        let linear = m.strain_at(&tri, &plain, c);
        for (got, want) in s(Recovery::Linear, 2).iter().zip(linear) {
            assert!((got - want).abs() < 1e-15);
        }
        assert_ne!(s(Recovery::Linear, 2), s(Recovery::Centroid, 2));
    }
}
