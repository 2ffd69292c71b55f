//! Lattices of a general body at a target size: the structures of the paper's section
//! 6.2 (Fig. 14). `a`: a quality Delaunay mesh; `c`: a regular triangular grid inside
//! with a Delaunay layer along the boundary; `b`, `d`: `a`, `c` with interior particles
//! moved at random (seeded) by up to a fraction of the size.

use super::Lattice;
use crate::geom::{dist, segment_distance, Point};
use crate::geometry::Domain;
use crate::show::written;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};

/// Lattice structure of Fig. 14.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Structure {
    /// Slightly irregular: a quality Delaunay mesh.
    A,
    /// `A` with particles moved at random.
    B,
    /// Regular triangular.
    C,
    /// `C` with particles moved at random.
    D,
}

impl crate::names::Named for Structure {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Structure::A, "a"),
        (Structure::B, "b"),
        (Structure::C, "c"),
        (Structure::D, "d"),
    ];
}
crate::deserialize_named!(Structure);

impl Structure {
    /// Whether particles are moved at random.
    pub fn disturbed(self) -> bool {
        matches!(self, Structure::B | Structure::D)
    }

    /// Whether the interior is a regular grid.
    pub fn regular(self) -> bool {
        matches!(self, Structure::C | Structure::D)
    }
}

/// What lattice to build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeSpec {
    /// Structure.
    pub structure: Structure,
    /// Target bond length.
    pub size: f64,
    /// Largest random move as a fraction of `size` (structures b, d).
    pub disturbance: f64,
    /// Seed of the random moves.
    pub seed: u64,
    /// Rotation of the rows (degrees, counter-clockwise from x; structures c, d).
    pub angle: f64,
}

/// A small deterministic generator (SplitMix64).
pub struct SplitMix(u64);

impl SplitMix {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        SplitMix(seed)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `p` turned by `angle` radians about the origin.
fn rotate(p: Point, angle: f64) -> Point {
    let (s, c) = angle.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// Builds the lattice of `domain`; `required` points (loads, supports) become particles.
/// It is built with the body's lowest corner (of its bounding box) at the origin and moved
/// back, so that where the body sits does not change which way a tie between diagonals
/// falls (a square at 1e6 got other triangles than at 0). With `spec.angle`, the lattice
/// of the domain turned by `-angle` about that corner is built and turned back, so its
/// rows run at `angle` to x.
pub fn generate(
    domain: &Domain,
    spec: &LatticeSpec,
    required: &[Point],
) -> Result<Lattice, String> {
    let b = domain.bbox();
    let corner = [b[0], b[1]];
    let lattice = if corner == [0.0, 0.0] {
        generate_at_origin(domain, spec, required)?
    } else {
        let to = |p: Point| [p[0] - corner[0], p[1] - corner[1]];
        let back = |p: Point| [p[0] + corner[0], p[1] + corner[1]];
        generate_mapped(domain, required, to, back, |d, r| {
            generate_at_origin(d, spec, r)
        })?
    };
    if let Some((t, angle)) = super::worst_triangle(&lattice).filter(|w| w.1 <= 0.5) {
        let corners = lattice.triangles[t].map(|k| crate::show::point(lattice.points[k]));
        return Err(format!(
            "the lattice has a degenerate triangle (minimum angle {angle:.2} deg) with corners {}: the boundary has detail there finer than lattice size {} resolves (a hole, gap or sliver much smaller than the size: a smaller size, or leave the detail out)",
            corners.join(", "),
            crate::show::short(spec.size)
        ));
    }
    Ok(lattice)
}

/// [`generate`] of a body whose lowest corner is at the origin.
fn generate_at_origin(
    domain: &Domain,
    spec: &LatticeSpec,
    required: &[Point],
) -> Result<Lattice, String> {
    if spec.angle == 0.0 {
        return generate_aligned(domain, spec, required);
    }
    let a = spec.angle.to_radians();
    generate_mapped(
        domain,
        required,
        |p| rotate(p, -a),
        |p| rotate(p, a),
        |d, r| generate_aligned(d, spec, r),
    )
}

/// The lattice `build` makes of `domain` mapped by `to` (a rigid motion), mapped `back`,
/// with the required points exactly where they were asked for (not a rounding away).
fn generate_mapped(
    domain: &Domain,
    required: &[Point],
    to: impl Fn(Point) -> Point,
    back: impl Fn(Point) -> Point,
    build: impl FnOnce(&Domain, &[Point]) -> Result<Lattice, String>,
) -> Result<Lattice, String> {
    let mut moved = domain.clone();
    for l in std::iter::once(&mut moved.outer).chain(moved.holes.iter_mut()) {
        l.points.iter_mut().for_each(|p| *p = to(*p));
    }
    let req: Vec<Point> = required.iter().map(|&p| to(p)).collect();
    let mut lattice = build(&moved, &req)?;
    lattice.points.iter_mut().for_each(|p| *p = back(*p));
    let tol = 1e-9 * domain.scale();
    for (&r, &t) in required.iter().zip(&req) {
        if let Some(k) = lattice.points.iter().position(|q| dist(to(*q), t) <= tol) {
            lattice.points[k] = r;
        }
    }
    Ok(lattice)
}

fn generate_aligned(
    domain: &Domain,
    spec: &LatticeSpec,
    required: &[Point],
) -> Result<Lattice, String> {
    let size = spec.size;
    if !(size > 0.0 && size.is_finite()) {
        return Err(format!(
            "lattice size {} must be a finite number > 0",
            written(size)
        ));
    }
    let b = domain.bbox();
    if size > (b[2] - b[0]).min(b[3] - b[1]) {
        return Err(format!(
            "lattice size {} is larger than the body ({} x {})",
            written(size),
            written(b[2] - b[0]),
            written(b[3] - b[1])
        ));
    }
    let tol = 1e-9 * domain.scale();
    let mut domain = domain.clone();
    let interior_required = domain.insert_boundary_points(required, tol);
    let boundary = subdivide(&domain, size);
    let mut points: Vec<Point> = boundary.iter().flatten().copied().collect();
    points.extend(&interior_required);
    if spec.structure.regular() {
        points.extend(grid_points(&domain, &boundary, size, &interior_required));
    }
    let mut lattice = triangulate(&points, &boundary, spec.structure, size)?;
    sort_for_locality(&mut lattice, size);
    if spec.structure.disturbed() {
        let fixed: Vec<Point> = required.to_vec();
        disturb(&mut lattice, spec, &fixed, tol);
    }
    Ok(lattice)
}

/// Boundary vertices per loop: every segment split evenly into pieces at most `size` long.
fn subdivide(domain: &Domain, size: f64) -> Vec<Vec<Point>> {
    domain
        .loops()
        .map(|l| {
            let mut out = Vec::new();
            for i in 0..l.points.len() {
                let (a, b) = l.segment(i);
                let n = ((dist(a, b) / size - 1e-9).ceil() as usize).max(1);
                for k in 0..n {
                    let t = k as f64 / n as f64;
                    out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                }
            }
            out
        })
        .collect()
}

/// Equilateral grid points inside the body, at least half a size from the boundary and
/// from required interior points.
fn grid_points(
    domain: &Domain,
    boundary: &[Vec<Point>],
    size: f64,
    required: &[Point],
) -> Vec<Point> {
    let b = domain.bbox();
    let dy = size * 3f64.sqrt() / 2.0;
    let segments: Vec<(Point, Point)> = boundary
        .iter()
        .flat_map(|l| (0..l.len()).map(move |i| (l[i], l[(i + 1) % l.len()])))
        .collect();
    // Segments bucketed by cell (cell size = size) for the distance test.
    let cell = |p: Point| {
        (
            ((p[0] - b[0]) / size).floor() as i64,
            ((p[1] - b[1]) / size).floor() as i64,
        )
    };
    let mut buckets: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (k, &(p, q)) in segments.iter().enumerate() {
        buckets
            .entry(cell([(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0]))
            .or_default()
            .push(k);
    }
    let near_boundary = |p: Point| {
        let (ci, cj) = cell(p);
        (ci - 1..=ci + 1).any(|i| {
            (cj - 1..=cj + 1).any(|j| {
                buckets.get(&(i, j)).is_some_and(|ks| {
                    ks.iter()
                        .any(|&k| segment_distance(p, segments[k].0, segments[k].1) < 0.5 * size)
                })
            })
        })
    };
    let mut out = Vec::new();
    let rows = ((b[3] - b[1]) / dy).ceil() as usize;
    for j in 0..=rows {
        let y = b[1] + j as f64 * dy;
        // Crossings of this row with the boundary give the inside intervals.
        let mut xs: Vec<f64> = segments
            .iter()
            .filter(|(p, q)| (p[1] <= y) != (q[1] <= y))
            .map(|(p, q)| p[0] + (y - p[1]) / (q[1] - p[1]) * (q[0] - p[0]))
            .collect();
        xs.sort_by(f64::total_cmp);
        let shift = if j % 2 == 1 { 0.5 * size } else { 0.0 };
        for w in xs.chunks(2) {
            if w.len() < 2 {
                continue;
            }
            let first = ((w[0] - b[0] - shift) / size).ceil() as i64;
            let last = ((w[1] - b[0] - shift) / size).floor() as i64;
            for i in first..=last {
                let p = [b[0] + shift + i as f64 * size, y];
                if !near_boundary(p) && required.iter().all(|&r| dist(p, r) >= 0.5 * size) {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// Constrained Delaunay triangulation of `points` with the boundary loops as
/// constraints; faces outside the body dropped. Structure `a` is refined to quality.
fn triangulate(
    points: &[Point],
    boundary: &[Vec<Point>],
    structure: Structure,
    size: f64,
) -> Result<Lattice, String> {
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
    let mut handles = Vec::with_capacity(points.len());
    for p in points {
        handles.push(
            cdt.insert(Point2::new(p[0], p[1]))
                .map_err(|e| unplaceable(*p, e))?,
        );
    }
    let mut start = 0;
    for l in boundary {
        for i in 0..l.len() {
            let (a, b) = (handles[start + i], handles[start + (i + 1) % l.len()]);
            if a != b {
                cdt.add_constraint(a, b);
            }
        }
        start += l.len();
    }
    let params = RefinementParameters::<f64>::new().exclude_outer_faces(true);
    let params = if structure.regular() {
        params
            .with_angle_limit(AngleLimit::from_deg(0.0))
            .with_max_additional_vertices(0)
    } else {
        let area = 3f64.sqrt() / 4.0 * size * size;
        params
            .with_angle_limit(AngleLimit::from_deg(30.0))
            .with_max_allowed_area(area)
            .with_max_additional_vertices(20 * points.len() + 1000)
    };
    let result = cdt.refine(params);
    let excluded: std::collections::HashSet<_> = result.excluded_faces.iter().copied().collect();
    let mut index = vec![usize::MAX; cdt.num_vertices()];
    let mut lattice = Lattice::default();
    for face in cdt.inner_faces() {
        if excluded.contains(&face.fix()) {
            continue;
        }
        let mut tri = [0usize; 3];
        for (k, v) in face.vertices().iter().enumerate() {
            let i = v.fix().index();
            if index[i] == usize::MAX {
                index[i] = lattice.points.len();
                let p = v.position();
                lattice.points.push([p.x, p.y]);
            }
            tri[k] = index[i];
        }
        lattice.triangles.push(tri);
    }
    for t in 0..lattice.triangles.len() {
        if lattice.triangle(t).area < 0.0 {
            lattice.triangles[t].swap(1, 2);
        }
    }
    if lattice.triangles.is_empty() {
        return Err("the body has no triangles at this lattice size".into());
    }
    Ok(lattice)
}

/// Why the triangulation refused point `p`, in the body's terms.
fn unplaceable(p: Point, e: spade::InsertionError) -> String {
    use spade::InsertionError::*;
    match e {
        TooSmall | TooLarge => format!(
            "cannot triangulate point {}: a coordinate must be 0 or of magnitude {:e} to {:e} (the Delaunay triangulation's exact arithmetic): give the body in another unit of length",
            crate::show::point(p),
            spade::MIN_ALLOWED_VALUE,
            spade::MAX_ALLOWED_VALUE
        ),
        NAN => format!("cannot triangulate point {p:?}: a coordinate is not a number"),
    }
}

/// Renumbers particles row by row (rows one size high), for a narrow matrix profile.
pub fn sort_for_locality(lattice: &mut Lattice, size: f64) {
    let n = lattice.points.len();
    let mut order: Vec<usize> = (0..n).collect();
    let key = |p: Point| ((p[1] / size).floor() as i64, p[0]);
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(lattice.points[a]), key(lattice.points[b]));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    let mut new_of_old = vec![0; n];
    for (new, &old) in order.iter().enumerate() {
        new_of_old[old] = new;
    }
    lattice.points = order.iter().map(|&o| lattice.points[o]).collect();
    for t in &mut lattice.triangles {
        *t = t.map(|p| new_of_old[p]);
    }
    lattice
        .triangles
        .sort_unstable_by_key(|t| *t.iter().min().expect("3 vertices"));
}

/// Moves interior particles by up to `disturbance * size` in a random direction; a move
/// that would make an adjacent triangle inverted or sliver-thin (an angle below 5
/// degrees) is drawn again, up to 20 times, else the particle stays.
fn disturb(lattice: &mut Lattice, spec: &LatticeSpec, fixed: &[Point], tol: f64) {
    let on_boundary: std::collections::HashSet<usize> =
        lattice.boundary_edges().into_iter().flatten().collect();
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); lattice.points.len()];
    for (t, tri) in lattice.triangles.iter().enumerate() {
        for &p in tri {
            incident[p].push(t);
        }
    }
    let mut rng = SplitMix::new(spec.seed);
    let radius = spec.disturbance * spec.size;
    for (p, incident) in incident.iter().enumerate() {
        if on_boundary.contains(&p) || fixed.iter().any(|&f| dist(f, lattice.points[p]) <= tol) {
            continue;
        }
        let home = lattice.points[p];
        for _ in 0..20 {
            let (r, a) = (
                radius * rng.next_f64().sqrt(),
                2.0 * std::f64::consts::PI * rng.next_f64(),
            );
            lattice.points[p] = [home[0] + r * a.cos(), home[1] + r * a.sin()];
            if incident
                .iter()
                .all(|&t| super::min_angle_deg(&lattice.triangle(t)) >= 5.0)
            {
                break;
            }
            lattice.points[p] = home;
        }
    }
}

#[cfg(test)]
mod tests;
