//! Whether a scene's supports hold every connected body against its three rigid
//! motions: checked before any solve, so a singular system is refused as bad input.

use super::Scene;
use crate::geom::{dist, Point};
use crate::methods::Dof;
use nalgebra::Matrix3;

/// Fails unless every connected body is held against its three rigid motions.
pub fn check_rigid_motion(scene: &Scene) -> Result<(), String> {
    let (body, count) = scene.lattice.bodies();
    let fixed = scene.fixed.iter().map(|f| (f.particle, f.component));
    match unheld(&scene.lattice.points, &body, count, fixed).first() {
        None => Ok(()),
        Some(&b) => {
            let first = body.iter().position(|&x| x == b).unwrap_or(0);
            Err(format!(
                "the body containing particle {first} at {:?} is not constrained against rigid motion (fix at least two x/y components that stop translation and rotation)",
                scene.lattice.points[first]
            ))
        }
    }
}

/// The bodies (of `count`, labelled per particle in `body`) whose `fixed` displacement
/// components leave a rigid motion free, in increasing order.
pub fn unheld(
    points: &[Point],
    body: &[usize],
    count: usize,
    fixed: impl Iterator<Item = (usize, Dof)>,
) -> Vec<usize> {
    let mut centre = vec![[0.0f64; 3]; count];
    for (i, &b) in body.iter().enumerate() {
        centre[b][0] += points[i][0];
        centre[b][1] += points[i][1];
        centre[b][2] += 1.0;
    }
    let mut radius = vec![0.0f64; count];
    for (i, &b) in body.iter().enumerate() {
        let c = centre[b];
        let d = dist(points[i], [c[0] / c[2], c[1] / c[2]]);
        radius[b] = radius[b].max(d);
    }
    // Each fixed component removes the rigid motion (tx, ty, rotation) it sees:
    // x: [1, 0, -y], y: [0, 1, x], in coordinates centred and scaled per body.
    let mut gram = vec![Matrix3::<f64>::zeros(); count];
    for (particle, component) in fixed {
        let b = body[particle];
        let c = centre[b];
        let r = radius[b].max(f64::MIN_POSITIVE);
        let x = (points[particle][0] - c[0] / c[2]) / r;
        let y = (points[particle][1] - c[1] / c[2]) / r;
        let row = match component {
            Dof::Ux => nalgebra::Vector3::new(1.0, 0.0, -y),
            Dof::Uy => nalgebra::Vector3::new(0.0, 1.0, x),
            Dof::Exx | Dof::Eyy => continue,
        };
        gram[b] += row * row.transpose();
    }
    gram.iter()
        .enumerate()
        .filter(|(_, g)| g.symmetric_eigenvalues().min() <= 1e-10 * g.trace().max(1.0))
        .map(|(b, _)| b)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::{coarse_beam as beam, Fixed};

    #[test]
    fn the_beam_is_held_and_a_roller_only_beam_is_not() {
        let mut s = beam();
        assert!(check_rigid_motion(&s).is_ok());
        // Only vertical supports: free to slide in x.
        s.fixed.retain(|f| f.component == Dof::Uy);
        assert!(check_rigid_motion(&s).is_err());
        // A single pinned point: free to rotate.
        s.fixed = vec![
            Fixed {
                particle: 0,
                component: Dof::Ux,
                value: 0.0,
            },
            Fixed {
                particle: 0,
                component: Dof::Uy,
                value: 0.0,
            },
        ];
        assert!(check_rigid_motion(&s).is_err());
    }
}
