//! Particles and triangles: the lattice every method shares. Bonds are the triangles'
//! edges; a bond piece is an (edge, triangle) pair, addressed as `3 * triangle + edge`.

pub mod generate;
pub mod gmsh;
pub mod regular;

use crate::geom::{dist, signed_area, Point, Triangle};

/// A triangulated body: particles and counter-clockwise triangles.
#[derive(Clone, Debug, Default)]
pub struct Lattice {
    /// Particle coordinates.
    pub points: Vec<Point>,
    /// Counter-clockwise particle triples.
    pub triangles: Vec<[usize; 3]>,
}

/// Compressed neighbour lists: the neighbours of particle `i` are
/// `adjncy[xadj[i]..xadj[i + 1]]`, sorted, without `i` itself.
#[derive(Clone, Debug)]
pub struct Adjacency {
    /// Offsets, `n + 1` entries.
    pub xadj: Vec<usize>,
    /// Neighbour indices.
    pub adjncy: Vec<usize>,
}

impl Adjacency {
    /// The neighbours of particle `i`.
    pub fn neighbours(&self, i: usize) -> &[usize] {
        &self.adjncy[self.xadj[i]..self.xadj[i + 1]]
    }
}

impl Lattice {
    /// The geometry of triangle `t`.
    pub fn triangle(&self, t: usize) -> Triangle {
        let [a, b, c] = self.triangles[t];
        Triangle::new([self.points[a], self.points[b], self.points[c]])
    }

    /// Total area.
    pub fn area(&self) -> f64 {
        self.area_and_squares().0
    }

    /// Number of bond pieces (three per triangle).
    pub fn bond_pieces(&self) -> usize {
        3 * self.triangles.len()
    }

    /// `alpha2D = sum over bond pieces of l^2 / A`, eq. (27) with the piece counting of
    /// docs/formulation.md (a bond shared by two triangles counts twice).
    pub fn alpha2d(&self) -> f64 {
        let (area, squares) = self.area_and_squares();
        squares / area
    }

    /// The total area and the sum of the bond pieces' squared lengths, in one pass (the
    /// same sums, in the same order, as [`Lattice::area`] and [`Lattice::alpha2d`]).
    fn area_and_squares(&self) -> (f64, f64) {
        let (mut area, mut squares) = (0.0, 0.0);
        for &[a, b, c] in &self.triangles {
            let p = [self.points[a], self.points[b], self.points[c]];
            area += signed_area(p);
            squares += (0..3)
                .map(|e| {
                    let (i, j) = (e, (e + 1) % 3);
                    let (dx, dy) = (p[j][0] - p[i][0], p[j][1] - p[i][1]);
                    dx * dx + dy * dy
                })
                .sum::<f64>();
        }
        (area, squares)
    }

    /// What tells this lattice from another: its sizes and a hash of its coordinates
    /// and triangles.
    pub fn id(&self) -> LatticeId {
        let mut h = crate::fnv::Fnv::default();
        for p in &self.points {
            h.bytes(&p[0].to_le_bytes());
            h.bytes(&p[1].to_le_bytes());
        }
        for t in &self.triangles {
            t.iter().for_each(|&v| h.bytes(&(v as u64).to_le_bytes()));
        }
        LatticeId {
            particles: self.points.len(),
            triangles: self.triangles.len(),
            fingerprint: h.0,
        }
    }

    /// Mean length of the bonds (each edge once).
    pub fn mean_bond_length(&self) -> f64 {
        let edges = self.edges();
        let total: f64 = edges
            .iter()
            .map(|&(a, b, _)| dist(self.points[a], self.points[b]))
            .sum();
        total / edges.len() as f64
    }

    /// The triangles' edges `(a, b)` (from vertex k to k + 1, or with `undirected` as
    /// `(min, max)`) grouped by `a` in compressed rows, each row's `b`s sorted: a
    /// counting sort, linear in the triangles (a lattice has a few bonds per particle).
    fn edge_rows(&self, undirected: bool) -> (Vec<usize>, Vec<usize>) {
        let n = self.points.len();
        let pairs = || {
            self.triangles.iter().flat_map(move |t| {
                (0..3).map(move |e| {
                    let (a, b) = (t[e], t[(e + 1) % 3]);
                    if undirected {
                        (a.min(b), a.max(b))
                    } else {
                        (a, b)
                    }
                })
            })
        };
        let mut start = vec![0; n + 1];
        pairs().for_each(|(a, _)| start[a + 1] += 1);
        for p in 0..n {
            start[p + 1] += start[p];
        }
        let mut next = start[..n].to_vec();
        let mut heads = vec![0; start[n]];
        for (a, b) in pairs() {
            heads[next[a]] = b;
            next[a] += 1;
        }
        for a in 0..n {
            heads[start[a]..start[a + 1]].sort_unstable();
        }
        (start, heads)
    }

    /// Every edge once as `(a, b, triangles sharing it)` with `a < b`, sorted.
    pub fn edges(&self) -> Vec<(usize, usize, u8)> {
        let (start, heads) = self.edge_rows(true);
        let mut out: Vec<(usize, usize, u8)> = Vec::with_capacity(heads.len() / 2 + 1);
        for a in 0..self.points.len() {
            for &b in &heads[start[a]..start[a + 1]] {
                match out.last_mut() {
                    Some(last) if last.0 == a && last.1 == b => last.2 += 1,
                    _ => out.push((a, b, 1)),
                }
            }
        }
        out
    }

    /// Particle neighbour lists (particles sharing a bond), filled straight into the
    /// compressed arrays from the undirected edge rows: particle `a`'s row holds its
    /// higher neighbours, sorted (with repeats for edges of two triangles), so visiting
    /// the rows in order gives every particle its lower neighbours first, in order, then
    /// its higher ones, in order.
    pub fn adjacency(&self) -> Adjacency {
        let n = self.points.len();
        let (start, heads) = self.edge_rows(true);
        let upper = |a: usize| {
            let row = &heads[start[a]..start[a + 1]];
            row.iter()
                .enumerate()
                .filter(move |&(k, b)| k == 0 || row[k - 1] != *b)
                .map(|(_, &b)| b)
        };
        let mut xadj = vec![0; n + 1];
        for a in 0..n {
            for b in upper(a) {
                xadj[a + 1] += 1;
                xadj[b + 1] += 1;
            }
        }
        for p in 0..n {
            xadj[p + 1] += xadj[p];
        }
        let mut next = xadj[..n].to_vec();
        let mut adjncy = vec![0; xadj[n]];
        for a in 0..n {
            for b in upper(a) {
                adjncy[next[a]] = b;
                next[a] += 1;
                adjncy[next[b]] = a;
                next[b] += 1;
            }
        }
        Adjacency { xadj, adjncy }
    }

    /// Connected bodies: a body id per particle and the number of bodies. Particles in
    /// no triangle form bodies of their own.
    pub fn bodies(&self) -> (Vec<usize>, usize) {
        self.bodies_of(|_| true)
    }

    /// The bodies the triangles for which `live` holds make (numbered by their lowest
    /// particle); particles in no live triangle form bodies of their own.
    pub fn bodies_of(&self, live: impl Fn(usize) -> bool) -> (Vec<usize>, usize) {
        let n = self.points.len();
        let mut parent: Vec<usize> = (0..n).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for t in self
            .triangles
            .iter()
            .enumerate()
            .filter(|&(k, _)| live(k))
            .map(|(_, t)| t)
        {
            for e in 1..3 {
                let (a, b) = (root(&mut parent, t[0]), root(&mut parent, t[e]));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let mut id = vec![usize::MAX; n];
        let mut count = 0;
        let mut body = vec![0; n];
        for (i, b) in body.iter_mut().enumerate() {
            let r = root(&mut parent, i);
            if id[r] == usize::MAX {
                id[r] = count;
                count += 1;
            }
            *b = id[r];
        }
        (body, count)
    }

    /// The particle at `p` (within `tol`), if any.
    pub fn find_point(&self, p: Point, tol: f64) -> Option<usize> {
        self.points.iter().position(|q| dist(*q, p) <= tol)
    }

    /// Boundary edges oriented as in their triangle (the body lies on their left).
    pub fn boundary_edges(&self) -> Vec<[usize; 2]> {
        let (start, heads) = self.edge_rows(false);
        let row = |a: usize| &heads[start[a]..start[a + 1]];
        (0..self.points.len())
            .flat_map(|a| {
                row(a)
                    .iter()
                    .filter(move |&&b| row(b).binary_search(&a).is_err())
                    .map(move |&b| [a, b])
            })
            .collect()
    }
}

/// A lattice's [`Lattice::id`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeId {
    /// Particles.
    pub particles: usize,
    /// Triangles.
    pub triangles: usize,
    /// FNV-1a of the coordinates' and the triangles' bytes.
    pub fingerprint: u64,
}

/// What a solve needs of the whole lattice, measured before a rank keeps only its part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    /// Particles.
    pub particles: usize,
    /// Triangles.
    pub triangles: usize,
    /// `alpha2D` of the whole lattice ([`Lattice::alpha2d`]).
    pub alpha2d: f64,
    /// Total area.
    pub area: f64,
    /// Mean bond length ([`Lattice::mean_bond_length`]).
    pub mean_bond: f64,
    /// Bonds (triangle edges, each counted once).
    pub bonds: usize,
}

impl Figures {
    /// The figures of `lattice`, whose particle graph is `adjacency` (the mean bond
    /// length from its rows: the same sum in the same order as
    /// [`Lattice::mean_bond_length`]).
    pub fn of(lattice: &Lattice, adjacency: &Adjacency) -> Self {
        let (area, squares) = lattice.area_and_squares();
        let mut total = 0.0;
        for a in 0..lattice.points.len() {
            for &b in adjacency.neighbours(a).iter().filter(|&&b| b > a) {
                total += dist(lattice.points[a], lattice.points[b]);
            }
        }
        Figures {
            particles: lattice.points.len(),
            triangles: lattice.triangles.len(),
            alpha2d: squares / area,
            area,
            mean_bond: total / (adjacency.adjncy.len() / 2) as f64,
            bonds: adjacency.adjncy.len() / 2,
        }
    }

    /// Bond pieces (three per triangle).
    pub fn bond_pieces(&self) -> usize {
        3 * self.triangles
    }
}

/// Mesh quality figures.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Quality {
    /// Particles.
    pub particles: usize,
    /// Triangles.
    pub triangles: usize,
    /// Smallest triangle angle (degrees).
    pub min_angle_deg: f64,
    /// Largest aspect ratio, circumradius / (2 inradius): 1 for equilateral triangles.
    pub max_aspect_ratio: f64,
}

/// The edge lengths of the triangle with corners `p`, edge `k` from corner `k` to `k + 1`.
fn edge_lengths(p: [Point; 3]) -> [f64; 3] {
    [0, 1, 2].map(|e| dist(p[e], p[(e + 1) % 3]))
}

/// The largest cosine of a triangle's angles (that of its smallest angle), from the law
/// of cosines on its edge lengths `l`.
fn largest_cosine(l: [f64; 3]) -> f64 {
    (0..3)
        .map(|k| {
            let (a, b, c) = (l[k], l[(k + 1) % 3], l[(k + 2) % 3]);
            ((b * b + c * c - a * a) / (2.0 * b * c)).clamp(-1.0, 1.0)
        })
        .fold(-1.0, f64::max)
}

/// Circumradius over twice the inradius from the edge lengths `l` and the area.
fn aspect_of(l: [f64; 3], area: f64) -> f64 {
    let s = (l[0] + l[1] + l[2]) / 2.0;
    l[0] * l[1] * l[2] * s / (8.0 * area * area)
}

/// Smallest angle of a triangle in degrees (0 if it is inverted or degenerate).
pub fn min_angle_deg(tri: &Triangle) -> f64 {
    if tri.area <= 0.0 {
        return 0.0;
    }
    largest_cosine(edge_lengths(tri.p)).acos().to_degrees()
}

/// Circumradius over twice the inradius (1 for equilateral, infinite if degenerate).
pub fn aspect_ratio(tri: &Triangle) -> f64 {
    if tri.area <= 0.0 {
        return f64::INFINITY;
    }
    aspect_of(edge_lengths(tri.p), tri.area)
}

/// A triangle's edge lengths and area, unless it has no or negative area.
fn measured(lattice: &Lattice, [a, b, c]: [usize; 3]) -> Option<([f64; 3], f64)> {
    let p = [lattice.points[a], lattice.points[b], lattice.points[c]];
    let area = signed_area(p);
    (area > 0.0).then(|| (edge_lengths(p), area))
}

/// Quality figures of a lattice: one pass, each triangle's edges measured once, and the
/// smallest angle taken as the largest cosine (one `acos` for the lattice).
pub fn quality(lattice: &Lattice) -> Quality {
    let (mut cosine, mut max_ratio, mut degenerate) = (-1.0f64, 1.0f64, false);
    for &t in &lattice.triangles {
        let Some((l, area)) = measured(lattice, t) else {
            degenerate = true;
            continue;
        };
        cosine = cosine.max(largest_cosine(l));
        max_ratio = max_ratio.max(aspect_of(l, area));
    }
    let (min_angle, max_ratio) = match (degenerate, lattice.triangles.is_empty()) {
        (true, _) => (0.0, f64::INFINITY),
        (false, true) => (180.0, 1.0),
        (false, false) => (cosine.acos().to_degrees(), max_ratio),
    };
    Quality {
        particles: lattice.points.len(),
        triangles: lattice.triangles.len(),
        min_angle_deg: min_angle,
        max_aspect_ratio: max_ratio,
    }
}

/// The triangle with the smallest angle and that angle (degrees; 0 for one of no or
/// negative area), if there is any triangle.
pub fn worst_triangle(lattice: &Lattice) -> Option<(usize, f64)> {
    let mut worst: Option<(usize, f64)> = None;
    for (t, &tri) in lattice.triangles.iter().enumerate() {
        let cosine = measured(lattice, tri).map_or(1.0, |(l, _)| largest_cosine(l));
        if worst.is_none_or(|w| cosine > w.1) {
            worst = Some((t, cosine));
        }
    }
    worst.map(|(t, c)| (t, c.min(1.0).acos().to_degrees()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_squares() -> Lattice {
        // Two unit squares side by side, plus a separate triangle.
        Lattice {
            points: vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [2.0, 0.0],
                [0.0, 1.0],
                [1.0, 1.0],
                [2.0, 1.0],
                [5.0, 0.0],
                [6.0, 0.0],
                [5.0, 1.0],
            ],
            triangles: vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [6, 7, 8]],
        }
    }

    #[test]
    fn counts_edges_bodies_and_boundary() {
        let l = two_squares();
        let edges = l.edges();
        assert_eq!(edges.len(), 9 + 3);
        assert_eq!(edges.iter().filter(|e| e.2 == 2).count(), 3);
        assert_eq!(l.boundary_edges().len(), 6 + 3);
        let (body, n) = l.bodies();
        assert_eq!(n, 2);
        assert_eq!(body[0], body[5]);
        assert_ne!(body[0], body[7]);
        assert_eq!(l.adjacency().neighbours(4), &[0, 1, 3, 5]);
    }

    #[test]
    fn edges_and_boundary_edges_match_a_sort_of_all_half_edges() {
        let l = regular::rectangle(6.0, 3.0, 0.7).unwrap();
        let mut directed: Vec<(usize, usize)> = l
            .triangles
            .iter()
            .flat_map(|t| (0..3).map(move |e| (t[e], t[(e + 1) % 3])))
            .collect();
        directed.sort_unstable();
        let boundary: Vec<[usize; 2]> = directed
            .iter()
            .filter(|&&(a, b)| directed.binary_search(&(b, a)).is_err())
            .map(|&(a, b)| [a, b])
            .collect();
        assert_eq!(l.boundary_edges(), boundary);
        let mut undirected: Vec<(usize, usize)> = directed
            .iter()
            .map(|&(a, b)| (a.min(b), a.max(b)))
            .collect();
        undirected.sort_unstable();
        let mut edges: Vec<(usize, usize, u8)> = Vec::new();
        for (a, b) in undirected {
            match edges.last_mut() {
                Some(last) if (last.0, last.1) == (a, b) => last.2 += 1,
                _ => edges.push((a, b, 1)),
            }
        }
        assert_eq!(l.edges(), edges);
        assert!(edges.iter().any(|e| e.2 == 1) && edges.iter().any(|e| e.2 == 2));
    }

    #[test]
    fn adjacency_lists_every_bond_both_ways_sorted() {
        let l = regular::rectangle(6.0, 3.0, 0.7).unwrap();
        let a = l.adjacency();
        let mut lists = vec![Vec::new(); l.points.len()];
        for (p, q, _) in l.edges() {
            lists[p].push(q);
            lists[q].push(p);
        }
        for (p, list) in lists.iter_mut().enumerate() {
            list.sort_unstable();
            assert_eq!(a.neighbours(p), &list[..], "particle {p}");
        }
        assert_eq!(a.adjncy.len(), 2 * l.edges().len());
    }

    #[test]
    fn quality_of_equilateral_and_right_triangles() {
        let eq = Triangle::new([[0.0, 0.0], [1.0, 0.0], [0.5, 0.75f64.sqrt()]]);
        assert!((min_angle_deg(&eq) - 60.0).abs() < 1e-9);
        assert!((aspect_ratio(&eq) - 1.0).abs() < 1e-12);
        let right = Triangle::new([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        assert!((min_angle_deg(&right) - 45.0).abs() < 1e-9);
        // R = sqrt(2)/2, r = 1 - sqrt(2)/2.
        let expect = (0.5f64.sqrt()) / (2.0 * (1.0 - 0.5f64.sqrt()));
        assert!((aspect_ratio(&right) - expect).abs() < 1e-12);
        let inverted = Triangle::new([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]);
        assert_eq!(min_angle_deg(&inverted), 0.0);
    }

    #[test]
    fn quality_is_the_worst_triangle_of_the_lattice() {
        // A skewed lattice: the worst triangle is the one with the moved corner.
        let mut l = regular::rectangle(4.0, 3.0, 1.0).expect("lattice");
        let moved = l.points.len() / 2;
        l.points[moved][0] += 0.3;
        l.points[moved][1] -= 0.2;
        let q = quality(&l);
        let each = |t: usize| (min_angle_deg(&l.triangle(t)), aspect_ratio(&l.triangle(t)));
        let angle = (0..l.triangles.len())
            .map(|t| each(t).0)
            .fold(180.0, f64::min);
        let ratio = (0..l.triangles.len())
            .map(|t| each(t).1)
            .fold(1.0, f64::max);
        assert!(
            angle < 40.0,
            "the moved particle spoils a triangle: {angle}"
        );
        assert!(
            (q.min_angle_deg - angle).abs() < 1e-9,
            "{} {angle}",
            q.min_angle_deg
        );
        assert!((q.max_aspect_ratio - ratio).abs() < 1e-12 * ratio);
        // An inverted triangle makes the lattice degenerate.
        l.triangles[0].swap(1, 2);
        let q = quality(&l);
        assert_eq!((q.min_angle_deg, q.max_aspect_ratio), (0.0, f64::INFINITY));
    }

    #[test]
    fn alpha2d_counts_bond_pieces() {
        // Unit square split into two right triangles: pieces 1+1+2 per triangle, A = 1.
        let l = Lattice {
            points: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        assert!((l.alpha2d() - 8.0).abs() < 1e-14);
        assert_eq!(l.bond_pieces(), 6);
    }
}
