//! Whether a scene's supports hold every connected body against its three rigid
//! motions: checked before any solve, so a singular system is refused as bad input.

use super::Scene;
use crate::geom::{dist, FixedPoint, Point};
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

/// A body's centroid and radius (the largest distance of a particle from it), which
/// centre and scale the rigid motions the supports must stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// The centroid of the body's particles.
    pub centre: Point,
    /// The largest distance of a particle from it.
    pub radius: f64,
}

/// The centroid of `count` particles whose coordinates sum to `sum` (fixed-point units
/// of `fixed`): the same whatever the order of the terms.
pub fn centroid(fixed: &FixedPoint, sum: [i128; 2], count: u64) -> Point {
    let n = count.max(1) as f64;
    [fixed.value(sum[0]) / n, fixed.value(sum[1]) / n]
}

/// Whether the `supports` (a particle's point and the component fixed there) of a body
/// of `shape` stop its three rigid motions.
pub fn holds(shape: Shape, supports: impl Iterator<Item = (Point, Dof)>) -> bool {
    // Each fixed component removes the rigid motion (tx, ty, rotation) it sees:
    // x: [1, 0, -y], y: [0, 1, x], in coordinates centred and scaled per body.
    let (c, r) = (shape.centre, shape.radius.max(f64::MIN_POSITIVE));
    let mut gram = Matrix3::<f64>::zeros();
    for (p, component) in supports {
        let (x, y) = ((p[0] - c[0]) / r, (p[1] - c[1]) / r);
        let row = match component {
            Dof::Ux => nalgebra::Vector3::new(1.0, 0.0, -y),
            Dof::Uy => nalgebra::Vector3::new(0.0, 1.0, x),
            Dof::Exx | Dof::Eyy => continue,
        };
        gram += row * row.transpose();
    }
    gram.symmetric_eigenvalues().min() > 1e-10 * gram.trace().max(1.0)
}

/// The bodies (of `count`, labelled per particle in `body`) whose `fixed` displacement
/// components leave a rigid motion free, in increasing order. The centroids are summed
/// in fixed point ([`FixedPoint`], scaled to the largest coordinate), as a rank's part
/// sums them (`fracture::part_bodies`), so that both give the same verdicts.
pub fn unheld(
    points: &[Point],
    body: &[usize],
    count: usize,
    fixed: impl Iterator<Item = (usize, Dof)>,
) -> Vec<usize> {
    let scale = FixedPoint::for_extent(extent(points));
    let mut sums = vec![([0i128; 2], 0u64); count];
    for (p, &b) in points.iter().zip(body) {
        sums[b].0[0] += scale.of(p[0]);
        sums[b].0[1] += scale.of(p[1]);
        sums[b].1 += 1;
    }
    let centre: Vec<Point> = sums.iter().map(|&(s, n)| centroid(&scale, s, n)).collect();
    let mut radius = vec![0.0f64; count];
    for (p, &b) in points.iter().zip(body) {
        radius[b] = radius[b].max(dist(*p, centre[b]));
    }
    let mut supports: Vec<Vec<(Point, Dof)>> = vec![Vec::new(); count];
    for (particle, component) in fixed {
        supports[body[particle]].push((points[particle], component));
    }
    (0..count)
        .filter(|&b| {
            let shape = Shape {
                centre: centre[b],
                radius: radius[b],
            };
            !holds(shape, supports[b].iter().copied())
        })
        .collect()
}

/// The largest magnitude of a coordinate of `points`.
pub fn extent(points: &[Point]) -> f64 {
    points
        .iter()
        .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()))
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
