//! Plain plane geometry, the bottom layer: points, distances, segment tests and one
//! linear triangle (area, shape functions and their gradients, edges). Everything above
//! (methods, bodies, lattices, probes) builds on these.

/// The largest magnitude of an input number (a scene's, a Gmsh node's coordinate): the
/// products and sums of the formulas stay finite.
pub const MAX_MAGNITUDE: f64 = 1e100;

use nalgebra::Vector2;

/// A point in the plane.
pub type Point = [f64; 2];

/// A counter-clockwise triangle with its precomputed shape-function gradients.
#[derive(Clone, Debug)]
pub struct Triangle {
    /// Vertex coordinates, counter-clockwise.
    pub p: [Point; 3],
    /// Signed area (positive for counter-clockwise vertices).
    pub area: f64,
    /// `dN_i/dx`.
    pub dndx: [f64; 3],
    /// `dN_i/dy`.
    pub dndy: [f64; 3],
}

impl Triangle {
    /// Builds the triangle; the caller guarantees counter-clockwise, non-degenerate vertices.
    pub fn new(p: [Point; 3]) -> Self {
        let area = signed_area(p);
        let mut dndx = [0.0; 3];
        let mut dndy = [0.0; 3];
        for i in 0..3 {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            dndx[i] = (p[j][1] - p[k][1]) / (2.0 * area);
            dndy[i] = (p[k][0] - p[j][0]) / (2.0 * area);
        }
        Triangle {
            p,
            area,
            dndx,
            dndy,
        }
    }

    /// Linear shape functions `N_i(x)`.
    pub fn shape(&self, x: Point) -> [f64; 3] {
        let mut n = [0.0; 3];
        for (i, ni) in n.iter_mut().enumerate() {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            let (pj, pk) = (self.p[j], self.p[k]);
            *ni = ((pj[0] - x[0]) * (pk[1] - x[1]) - (pk[0] - x[0]) * (pj[1] - x[1]))
                / (2.0 * self.area);
        }
        n
    }

    /// The point with barycentric weights `w` on the vertices.
    pub fn at(&self, w: [f64; 3]) -> Point {
        let mut x = [0.0; 2];
        for (wi, pi) in w.iter().zip(&self.p) {
            x[0] += wi * pi[0];
            x[1] += wi * pi[1];
        }
        x
    }

    /// Vertices `(i, j, k)` of local edge `e`: the edge runs i -> j, k is opposite.
    pub fn edge_vertices(e: usize) -> (usize, usize, usize) {
        (e, (e + 1) % 3, (e + 2) % 3)
    }

    /// Bond vector of local edge `e`.
    pub fn edge_vector(&self, e: usize) -> Vector2<f64> {
        let (i, j, _) = Self::edge_vertices(e);
        Vector2::new(self.p[j][0] - self.p[i][0], self.p[j][1] - self.p[i][1])
    }
}

/// The area of the triangle with corners `p`, negative if they run clockwise.
pub fn signed_area(p: [Point; 3]) -> f64 {
    0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
}

/// Euclidean distance.
pub fn dist(a: Point, b: Point) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Distance from `p` to the segment `a-b`.
pub fn segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * dx, a[1] + t * dy])
}

/// Twice the signed area of `o, a, b` (positive when counter-clockwise).
pub fn cross(o: Point, a: Point, b: Point) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether the closed segments `a-b` and `c-d` cross other than at a shared end.
pub fn segments_cross(a: Point, b: Point, c: Point, d: Point) -> bool {
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    (d1 * d2 < 0.0) && (d3 * d4 < 0.0)
}

/// Bounding box `[xmin, ymin, xmax, ymax]` of `points` (inverted infinities when empty).
pub fn bbox<'a>(points: impl IntoIterator<Item = &'a Point>) -> [f64; 4] {
    points.into_iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

/// Whether every coordinate of `p` is finite.
pub fn finite(p: Point) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_functions_are_a_partition_of_unity_and_nodal() {
        let t = Triangle::new([[0.3, -0.2], [2.1, 0.4], [0.9, 1.7]]);
        for i in 0..3 {
            let n = t.shape(t.p[i]);
            for (j, nj) in n.iter().enumerate() {
                assert!((nj - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        let n = t.shape([1.0, 0.5]);
        assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn segment_distance_and_crossing() {
        assert!((segment_distance([0.5, 2.0], [0.0, 0.0], [1.0, 0.0]) - 2.0).abs() < 1e-15);
        assert!((segment_distance([3.0, 4.0], [0.0, 0.0], [0.0, 0.0]) - 5.0).abs() < 1e-15);
        assert!(segments_cross(
            [0.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [1.0, 0.0]
        ));
        assert!(!segments_cross(
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 0.0],
            [2.0, 1.0]
        ));
    }
}

/// Sums of coordinates that no order of the terms changes (over the ranks, a body's
/// centroid is summed in another order for every rank count): each term is rounded to a
/// multiple of `2^-k`, with `k` chosen so that the largest magnitude summed stays below
/// `2^62`, and the multiples are added as integers, exactly (`2^64` terms fit an `i128`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedPoint {
    /// `2^k`.
    scale: f64,
}

impl FixedPoint {
    /// For terms of magnitude at most `extent`.
    pub fn for_extent(extent: f64) -> Self {
        let e = if extent > 0.0 && extent.is_finite() {
            // 2^k stays finite.
            (extent.log2().floor() as i32 + 1).max(62 - 1023)
        } else {
            0
        };
        FixedPoint {
            scale: 2f64.powi(62 - e),
        }
    }

    /// `x` in units of `2^-k`.
    pub fn of(&self, x: f64) -> i128 {
        (x * self.scale).round() as i128
    }

    /// A sum of [`FixedPoint::of`]s as a number.
    pub fn value(&self, sum: i128) -> f64 {
        sum as f64 / self.scale
    }
}

#[cfg(test)]
mod fixed_point_tests {
    use super::FixedPoint;

    #[test]
    fn fixed_point_sums_do_not_depend_on_the_order_and_keep_fifteen_digits() {
        let xs: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919 % 1000) as f64 * 0.1371).sin() * 37.5 + 0.1)
            .collect();
        let f = FixedPoint::for_extent(xs.iter().fold(0.0, |m, x| m.max(x.abs())));
        let forward: i128 = xs.iter().map(|&x| f.of(x)).sum();
        let backward: i128 = xs.iter().rev().map(|&x| f.of(x)).sum();
        // Float sums in two orders differ in their last bits; the fixed-point ones do not.
        let (a, b): (f64, f64) = (xs.iter().sum(), xs.iter().rev().sum());
        assert_eq!(forward, backward);
        assert!(
            (f.value(forward) - a).abs() <= 1e-12 * a.abs().max(1.0),
            "{a}"
        );
        assert!(
            (f.value(backward) - b).abs() <= 1e-12 * b.abs().max(1.0),
            "{b}"
        );
        // The largest magnitude itself is below 2^62 units, and a single term comes back.
        assert!(f.of(37.6).abs() < 1i128 << 62);
        assert_eq!(f.value(f.of(-12.25)), -12.25);
        let none = FixedPoint::for_extent(0.0);
        assert_eq!(none.value(none.of(0.0)), 0.0);
    }
}
