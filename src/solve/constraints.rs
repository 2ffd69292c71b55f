//! Prescribed DOFs: the scene's supports, the check that they stop rigid motion, and
//! the pins that remove the high-order model's linear-dependence null vectors.

use crate::methods::Method;
use crate::scenes::Scene;
use nalgebra::Matrix3;

/// A prescribed DOF: `component` of particle `particle`'s block (original numbering).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prescribed {
    /// Particle (original numbering).
    pub particle: usize,
    /// Component inside the particle's block: 0 u, 1 v, (hlsm) 2 exx, 3 eyy.
    pub component: usize,
    /// Value.
    pub value: f64,
}

/// Fails unless every connected body is held against its three rigid motions.
pub fn check_rigid_motion(scene: &Scene) -> Result<(), String> {
    let (body, count) = scene.lattice.bodies();
    let pts = &scene.lattice.points;
    let mut centre = vec![[0.0f64; 3]; count];
    for (i, &b) in body.iter().enumerate() {
        centre[b][0] += pts[i][0];
        centre[b][1] += pts[i][1];
        centre[b][2] += 1.0;
    }
    let mut radius = vec![0.0f64; count];
    for (i, &b) in body.iter().enumerate() {
        let c = centre[b];
        let d = crate::lattice::dist(pts[i], [c[0] / c[2], c[1] / c[2]]);
        radius[b] = radius[b].max(d);
    }
    // Each fixed component removes the rigid motion (tx, ty, rotation) it sees:
    // x: [1, 0, -y], y: [0, 1, x], in coordinates centred and scaled per body.
    let mut gram = vec![Matrix3::<f64>::zeros(); count];
    for f in &scene.fixed {
        let b = body[f.particle];
        let c = centre[b];
        let r = radius[b].max(f64::MIN_POSITIVE);
        let x = (pts[f.particle][0] - c[0] / c[2]) / r;
        let y = (pts[f.particle][1] - c[1] / c[2]) / r;
        let row = if f.component == 0 {
            nalgebra::Vector3::new(1.0, 0.0, -y)
        } else {
            nalgebra::Vector3::new(0.0, 1.0, x)
        };
        gram[b] += row * row.transpose();
    }
    for (b, g) in gram.iter().enumerate() {
        let smallest = g.symmetric_eigenvalues().min();
        if smallest <= 1e-10 * g.trace().max(1.0) {
            let first = body.iter().position(|&x| x == b).unwrap_or(0);
            return Err(format!(
                "the body containing particle {first} at {:?} is not constrained against rigid motion (fix at least two x/y components that stop translation and rotation)",
                pts[first]
            ));
        }
    }
    Ok(())
}

/// All prescribed DOFs of `scene` for `method`: the supports, and for hlsm `exx = eyy = 0`
/// at the first particle of each connected body (FORMULATION.md trap 1).
pub fn prescribed(scene: &Scene, method: Method) -> Vec<Prescribed> {
    let mut out: Vec<Prescribed> = scene
        .fixed
        .iter()
        .map(|f| Prescribed {
            particle: f.particle,
            component: f.component,
            value: f.value,
        })
        .collect();
    if let Method::Hlsm(_) = method {
        let (body, count) = scene.lattice.bodies();
        let mut pinned = vec![false; count];
        for (i, &b) in body.iter().enumerate() {
            if !pinned[b] {
                pinned[b] = true;
                for component in [2, 3] {
                    out.push(Prescribed {
                        particle: i,
                        component,
                        value: 0.0,
                    });
                }
            }
        }
    }
    // A DOF named twice keeps its last value.
    out.reverse();
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| seen.insert((p.particle, p.component)));
    out.reverse();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::hlsm::{Layout, SubSprings};
    use crate::scenes::file::Overrides;
    use crate::scenes::{self, Fixed, Scene};

    fn beam() -> Scene {
        let o = Overrides {
            lattice_size: Some(2.0),
            ..Default::default()
        };
        scenes::open("beam").unwrap().build(&o).unwrap()
    }

    #[test]
    fn the_beam_is_held_and_a_roller_only_beam_is_not() {
        let mut s = beam();
        assert!(check_rigid_motion(&s).is_ok());
        // Only vertical supports: free to slide in x.
        s.fixed.retain(|f| f.component == 1);
        assert!(check_rigid_motion(&s).is_err());
        // A single pinned point: free to rotate.
        s.fixed = vec![
            Fixed {
                particle: 0,
                component: 0,
                value: 0.0,
            },
            Fixed {
                particle: 0,
                component: 1,
                value: 0.0,
            },
        ];
        assert!(check_rigid_motion(&s).is_err());
    }

    #[test]
    fn hlsm_pins_two_strain_dofs_per_body() {
        let s = beam();
        let h = Method::Hlsm(SubSprings {
            layout: Layout::D,
            count: 2,
        });
        assert_eq!(prescribed(&s, Method::Fem).len(), 3);
        let p = prescribed(&s, h);
        assert_eq!(p.len(), 5);
        assert_eq!(p.iter().filter(|p| p.component >= 2).count(), 2);
    }
}
