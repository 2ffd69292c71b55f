//! Right-hand side: point forces and uniform edge tractions as consistent nodal forces.

use crate::lattice::dist;
use crate::scenes::Scene;

/// Nodal forces per particle block (original numbering), `bs` entries per particle.
/// A uniform traction `t` on an edge a-b of length L gives `t L / 2` at each end; with
/// the high-order field (`bs == 4`) it also does work on the strain DOFs:
/// `+-t_x L (x_b - x_a) / 6` on `exx_a` / `exx_b`, likewise `t_y` with y on `eyy`.
pub fn nodal_forces(scene: &Scene, bs: usize) -> Vec<f64> {
    let pts = &scene.lattice.points;
    let mut f = vec![0.0; pts.len() * bs];
    for pf in &scene.forces {
        f[bs * pf.particle] += pf.force[0];
        f[bs * pf.particle + 1] += pf.force[1];
    }
    for tr in &scene.tractions {
        for &[a, b] in &tr.edges {
            let len = dist(pts[a], pts[b]);
            for c in 0..2 {
                f[bs * a + c] += tr.traction[c] * len / 2.0;
                f[bs * b + c] += tr.traction[c] * len / 2.0;
                if bs == 4 {
                    let w = tr.traction[c] * len * (pts[b][c] - pts[a][c]) / 6.0;
                    f[bs * a + 2 + c] += w;
                    f[bs * b + 2 + c] -= w;
                }
            }
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;
    use crate::methods::material::{Material, Plane};
    use crate::scenes::{Headline, Scene, Traction};

    fn strip() -> Scene {
        Scene {
            name: "t".into(),
            lattice: Lattice {
                points: vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]],
                triangles: vec![[0, 1, 2], [0, 2, 3]],
            },
            material: Material {
                e: 1.0,
                nu: 0.0,
                plane: Plane::Stress,
            },
            fixed: vec![],
            forces: vec![],
            tractions: vec![Traction {
                edges: vec![[0, 1]],
                traction: [3.0, -1.0],
            }],
            headline: Headline {
                name: "x".into(),
                particle: 0,
                component: 0,
                reference: 0.0,
            },
        }
    }

    #[test]
    fn traction_gives_half_the_edge_force_to_each_end() {
        let f = nodal_forces(&strip(), 2);
        assert_eq!(&f[0..4], &[3.0, -1.0, 3.0, -1.0]);
    }

    #[test]
    fn traction_work_on_strain_dofs_is_the_integral_of_the_enriched_shape() {
        // Edge from (0,0) to (2,0): int_0^L t_x N_a (x - x_a) dx = t_x L^2 / 6 = 3 * 4 / 6.
        let f = nodal_forces(&strip(), 4);
        assert!((f[2] - 2.0).abs() < 1e-15 && (f[6] + 2.0).abs() < 1e-15);
        // y does not change along the edge: no work on eyy.
        assert_eq!(f[3], 0.0);
        // Quadrature check of the same integral with a 3-point Gauss rule.
        let (l, tx) = (2.0, 3.0);
        let g = [
            (0.5 - 0.3872983346207417, 5.0 / 18.0),
            (0.5, 8.0 / 18.0),
            (0.5 + 0.3872983346207417, 5.0 / 18.0),
        ];
        let q: f64 = g
            .iter()
            .map(|&(s, w)| w * tx * (1.0 - s) * (s * l) * l)
            .sum();
        assert!((q - f[2]).abs() < 1e-13);
    }
}
