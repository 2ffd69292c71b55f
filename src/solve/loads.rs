//! Right-hand side: point forces, and edge tractions as consistent nodal forces.

use crate::geom::{dist, Point};
use crate::methods::{Dof, Method};
use crate::partition::local::LocalLattice;
use crate::scenes::Scene;

/// Gauss-Legendre points and weights on [0, 1] (exact for degree 5).
const GAUSS3: [(f64, f64); 3] = [
    (0.112_701_665_379_258_3, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.887_298_334_620_741_7, 5.0 / 18.0),
];

/// Nodal forces per particle block (original numbering), in `method`'s block layout.
/// A traction `t(x)` on an edge a-b does the work `int t . u ds` with the method's own
/// displacement on the edge: `N_a, N_b` on the displacement DOFs and, for hlsm,
/// `N_i (x - x_i)` on `exx_i` and `N_i (y - y_i)` on `eyy_i`. A uniform traction gives
/// `t L / 2` per end and `+-t_x L (x_b - x_a) / 6` on `exx_a`, `exx_b`.
pub fn nodal_forces(scene: &Scene, method: Method) -> Vec<f64> {
    let pts = &scene.lattice.points;
    let mut f = vec![0.0; pts.len() * method.dofs_per_particle()];
    add_nodal_forces(scene, method, &mut f, Some, |p| Some(pts[p]));
    f
}

/// Whether the loads on the particles `local` owns do work: a force or traction on a DOF
/// that `prescribed` leaves free, or a prescribed displacement other than 0. Without any
/// on every rank the solution is 0.
pub fn do_work_here(
    scene: &Scene,
    local: &LocalLattice,
    method: Method,
    prescribed: &[super::constraints::Prescribed],
) -> bool {
    let bs = method.dofs_per_particle();
    let mut fixed = std::collections::HashSet::new();
    for p in prescribed {
        if let Some(k) = local.owned_of(p.particle) {
            if p.value != 0.0 {
                return true;
            }
            fixed.insert(k * bs + p.component.index());
        }
    }
    let forces = owned_forces(scene, local, method);
    forces
        .iter()
        .enumerate()
        .any(|(i, &f)| f != 0.0 && !fixed.contains(&i))
}

/// [`nodal_forces`] of the particles `local` owns (per owned local block), from its part
/// of the lattice alone: an edge with an owned end lies in a triangle touching it, so
/// both its ends are local. The same sums in the same order as [`nodal_forces`].
pub fn owned_forces(scene: &Scene, local: &LocalLattice, method: Method) -> Vec<f64> {
    let mut f = vec![0.0; local.owned * method.dofs_per_particle()];
    add_nodal_forces(
        scene,
        method,
        &mut f,
        |p| local.owned_of(p),
        |p| local.local_of(p).map(|k| local.lattice.points[k]),
    );
    f
}

/// Adds the nodal forces into `f` at the blocks `slot(p)` of the particles that have one;
/// `point(p)` is where particle `p` is (held for both ends of every edge with a slot).
fn add_nodal_forces(
    scene: &Scene,
    method: Method,
    f: &mut [f64],
    slot: impl Fn(usize) -> Option<usize>,
    point: impl Fn(usize) -> Option<Point>,
) {
    let bs = method.dofs_per_particle();
    let mut add = |p: usize, d: Dof, value: f64| {
        if let Some(k) = slot(p) {
            f[bs * k + d.index()] += value;
        }
    };
    for pf in &scene.forces {
        add(pf.particle, Dof::Ux, pf.force[0]);
        add(pf.particle, Dof::Uy, pf.force[1]);
    }
    for tr in &scene.tractions {
        for &[a, b] in &tr.edges {
            let (Some(pa), Some(pb)) = (point(a), point(b)) else {
                // A traction edge is a triangle's: with a slot at one end, both are here.
                assert!(
                    slot(a).is_none() && slot(b).is_none(),
                    "edge {a}-{b} is cut"
                );
                continue;
            };
            let len = dist(pa, pb);
            let normal = [(pb[1] - pa[1]) / len, -(pb[0] - pa[0]) / len];
            for (s, w) in GAUSS3 {
                let x = [pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])];
                let t = tr.load.at(x, normal);
                for c in 0..2 {
                    let work = t[c] * w * len;
                    let (u, e) = (Dof::displacement(c), Dof::strain(c));
                    add(a, u, work * (1.0 - s));
                    add(b, u, work * s);
                    if method.has_strain_dofs() {
                        add(a, e, work * (1.0 - s) * (x[c] - pa[c]));
                        add(b, e, work * s * (x[c] - pb[c]));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;
    use crate::methods::material::{Material, Plane};
    use crate::scenes::closed_forms::{ClosedForm, Form};
    use crate::scenes::{Traction, TractionLoad};

    fn hlsm() -> Method {
        Method::Hlsm(crate::methods::hlsm::SubSprings {
            layout: crate::methods::hlsm::Layout::D,
            count: 2,
        })
    }

    /// Two triangles on `points`, with `load` on the edges `edges`.
    fn scene(points: Vec<[f64; 2]>, edges: Vec<[usize; 2]>, load: TractionLoad) -> Scene {
        let lattice = Lattice {
            points,
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        let mut s = Scene::new(
            "t",
            lattice,
            Material {
                e: 1.0,
                nu: 0.0,
                plane: Plane::Stress,
            },
        );
        s.tractions = vec![Traction { edges, load }];
        s
    }

    fn strip(load: TractionLoad) -> Scene {
        scene(
            vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]],
            vec![[0, 1]],
            load,
        )
    }

    #[test]
    fn uniform_traction_gives_half_the_edge_force_to_each_end() {
        let f = nodal_forces(&strip(TractionLoad::Uniform([3.0, -1.0])), Method::Fem);
        for (got, want) in f[0..4].iter().zip([3.0, -1.0, 3.0, -1.0]) {
            assert!((got - want).abs() < 1e-14);
        }
        assert!(f[4..].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn uniform_traction_work_on_strain_dofs_is_the_closed_form() {
        // Edge (0,0)-(2,0): t_x L (x_b - x_a) / 6 = 3 * 2 * 2 / 6.
        let f = nodal_forces(&strip(TractionLoad::Uniform([3.0, -1.0])), hlsm());
        assert!((f[2] - 2.0).abs() < 1e-14 && (f[6] + 2.0).abs() < 1e-14);
        assert!(f[3].abs() < 1e-15 && f[7].abs() < 1e-15);
    }

    #[test]
    fn a_closed_form_traction_uses_the_outward_normal() {
        // The cantilever's shear on x = 48 (outward normal +x) sums to the end force.
        let c = ClosedForm::from(Form::Cantilever {
            length: 48.0,
            height: 12.0,
            force_y: -1000.0,
        });
        let s = scene(
            vec![[47.0, -6.0], [48.0, -6.0], [48.0, 0.0], [48.0, 6.0]],
            vec![[1, 2], [2, 3]],
            TractionLoad::Exact(c),
        );
        let f = nodal_forces(&s, Method::Fem);
        let fy: f64 = (0..4).map(|p| f[2 * p + 1]).sum();
        let fx: f64 = (0..4).map(|p| f[2 * p]).sum();
        assert!((fy + 1000.0).abs() < 1e-9, "{fy}");
        assert!(fx.abs() < 1e-9);
        // Consistent loads of the parabola on two linear edges, by hand: 5/8 of the force
        // at the middle node, 3/16 at each end.
        assert!((f[5] + 625.0).abs() < 1e-9, "{}", f[5]);
        assert!((f[3] + 187.5).abs() < 1e-9 && (f[7] + 187.5).abs() < 1e-9);
    }
}
