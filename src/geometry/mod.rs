//! Bodies as closed boundary loops whose segments carry the names of boundary parts.
//! Curved boundaries are polylines resolved at the lattice size.

use crate::geom::{cross, dist, segment_distance, segments_cross, Point};

/// A closed boundary loop: `points[i] -> points[i + 1]` (cyclic) is segment `i`, named
/// `parts[i]`. The outer loop runs counter-clockwise, holes clockwise.
#[derive(Clone, Debug, PartialEq)]
pub struct Loop {
    /// Vertices.
    pub points: Vec<Point>,
    /// Boundary part of each segment.
    pub parts: Vec<String>,
}

impl Loop {
    /// The winding number of this loop around `p` (0 outside).
    pub fn winding(&self, p: Point) -> i32 {
        let mut winding = 0i32;
        for i in 0..self.points.len() {
            let (a, b) = self.segment(i);
            if a[1] <= p[1] {
                if b[1] > p[1] && cross(a, b, p) > 0.0 {
                    winding += 1;
                }
            } else if b[1] <= p[1] && cross(a, b, p) < 0.0 {
                winding -= 1;
            }
        }
        winding
    }

    /// Segment `i` as its two end points.
    pub fn segment(&self, i: usize) -> (Point, Point) {
        (self.points[i], self.points[(i + 1) % self.points.len()])
    }

    /// Twice the signed area (positive for counter-clockwise), about the first point (about
    /// the origin, a body far from it lost its area to round-off: 10 x 4 at 1e9 had none).
    pub fn signed_area2(&self) -> f64 {
        let Some(&o) = self.points.first() else {
            return 0.0;
        };
        (0..self.points.len())
            .map(|i| {
                let (a, b) = self.segment(i);
                let (a, b) = ([a[0] - o[0], a[1] - o[1]], [b[0] - o[0], b[1] - o[1]]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum()
    }
}

/// A body: one outer loop and any number of holes.
#[derive(Clone, Debug, PartialEq)]
pub struct Domain {
    /// Outer boundary, counter-clockwise.
    pub outer: Loop,
    /// Holes, clockwise.
    pub holes: Vec<Loop>,
}

impl Domain {
    /// Every loop, the outer first.
    pub fn loops(&self) -> impl Iterator<Item = &Loop> {
        std::iter::once(&self.outer).chain(self.holes.iter())
    }

    /// Bounding box `[xmin, ymin, xmax, ymax]`.
    pub fn bbox(&self) -> [f64; 4] {
        crate::geom::bbox(&self.outer.points)
    }

    /// A length scale: the bounding box's diagonal.
    pub fn scale(&self) -> f64 {
        let b = self.bbox();
        ((b[2] - b[0]).powi(2) + (b[3] - b[1]).powi(2)).sqrt()
    }

    /// Area (outer minus holes).
    pub fn area(&self) -> f64 {
        self.loops().map(|l| l.signed_area2() / 2.0).sum()
    }

    /// Whether `p` is inside the body (the boundary counts as inside within `tol`).
    pub fn contains(&self, p: Point, tol: f64) -> bool {
        self.distance_to_boundary(p) <= tol || self.winding(p) != 0
    }

    /// The winding number of the boundary around `p`.
    fn winding(&self, p: Point) -> i32 {
        self.loops().map(|l| l.winding(p)).sum()
    }

    /// Distance from `p` to the nearest boundary segment.
    pub fn distance_to_boundary(&self, p: Point) -> f64 {
        self.loops()
            .flat_map(|l| (0..l.points.len()).map(move |i| l.segment(i)))
            .map(|(a, b)| segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// The boundary part whose segment holds the whole edge `a-b` (within `tol`).
    pub fn part_of(&self, a: Point, b: Point, tol: f64) -> Option<&str> {
        let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        self.loops()
            .flat_map(|l| (0..l.points.len()).map(move |i| (l.segment(i), l.parts[i].as_str())))
            .find(|&((p, q), _)| {
                segment_distance(a, p, q) <= tol
                    && segment_distance(b, p, q) <= tol
                    && segment_distance(mid, p, q) <= tol
            })
            .map(|(_, name)| name)
    }

    /// Names of all boundary parts.
    pub fn part_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.loops().flat_map(|l| l.parts.iter().cloned()).collect();
        names.sort();
        names.dedup();
        names
    }

    /// Checks orientation, closure and that no two segments cross.
    pub fn validate(&self) -> Result<(), String> {
        if self.outer.points.len() < 3 {
            return Err("the outer boundary needs at least 3 points".into());
        }
        if let Some((k, h)) = self
            .holes
            .iter()
            .enumerate()
            .find(|(_, h)| h.points.len() < 3)
        {
            return Err(format!(
                "holes[{k}]: a hole needs at least 3 points (it has {})",
                h.points.len()
            ));
        }
        let segments: Vec<Segment> = self
            .loops()
            .enumerate()
            .flat_map(|(k, l)| {
                (0..l.points.len()).map(move |i| (k, l.segment(i).0, l.segment(i).1))
            })
            .collect();
        let tol = 1e-12 * self.scale();
        let corners: Vec<Point> = self
            .loops()
            .flat_map(|l| l.points.iter().copied())
            .collect();
        // A body below 1e-10 of its coordinates' magnitude keeps under 6 of their 16
        // digits: a 60 m beam at x = 1e99 had its corners fall together ("a point given
        // twice"); a 10 m square at 1e9 still builds its lattice exactly.
        let magnitude = corners.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        if self.scale() < 1e-10 * magnitude {
            return Err(format!(
                "the body's size {} is below the precision of its coordinates, of magnitude {}: move it nearer to the origin",
                crate::show::sig(self.scale(), 4),
                crate::show::written(magnitude)
            ));
        }
        let xs: Vec<(f64, f64)> = corners.iter().map(|p| (p[0], p[0])).collect();
        let twice = first_overlapping(&xs, tol, |i, j| {
            (dist(corners[i], corners[j]) <= tol).then_some(corners[i])
        });
        if let Some(p) = twice {
            return Err(format!(
                "the boundary touches itself at {p:?} (a point given twice): the parts it joins there would turn about it"
            ));
        }
        let loop_name = |k: usize| match k {
            0 => "the outer boundary".to_string(),
            k => format!("hole {}", k - 1),
        };
        if let Some(s) = segments.iter().find(|s| dist(s.1, s.2) <= tol) {
            return Err(format!(
                "{} has a zero-length segment at {:?}",
                loop_name(s.0),
                s.1
            ));
        }
        let spans: Vec<(f64, f64)> = segments
            .iter()
            .map(|s| (s.1[0].min(s.2[0]), s.1[0].max(s.2[0])))
            .collect();
        let met = first_overlapping(&spans, tol, |i, j| {
            let (s, t) = (&segments[i], &segments[j]);
            if let Some(p) = touching(s, t, tol) {
                let (first, second) = if s.0 <= t.0 { (s, t) } else { (t, s) };
                let remedy = match first.0 {
                    0 => "make a hole that reaches the outer boundary a notch of it",
                    _ => "make holes that meet one hole",
                };
                return Some(if s.0 == t.0 {
                    format!(
                        "{} touches itself at {p:?} (segments {:?}-{:?} and {:?}-{:?} meet there, not at a corner they share)",
                        loop_name(s.0), s.1, s.2, t.1, t.2
                    )
                } else {
                    format!(
                        "{} touches {} at {p:?} (on segment {:?}-{:?}): the body would be pinched there ({remedy})",
                        loop_name(second.0), loop_name(first.0), first.1, first.2
                    )
                });
            }
            segments_cross(s.1, s.2, t.1, t.2).then(|| {
                format!(
                    "the boundary intersects itself: segment {:?}-{:?} crosses {:?}-{:?}",
                    s.1, s.2, t.1, t.2
                )
            })
        });
        if let Some(e) = met {
            return Err(e);
        }
        if self.outer.signed_area2() <= 0.0 {
            return Err("the outer boundary must enclose a positive area".into());
        }
        for (k, h) in self.holes.iter().enumerate() {
            if h.points.iter().any(|&p| !inside(&self.outer, p)) {
                return Err(format!("hole {k} is not inside the outer boundary"));
            }
            for (j, other) in self.holes.iter().enumerate() {
                if j != k && h.points.iter().all(|&p| inside(other, p)) {
                    return Err(format!("hole {k} lies inside hole {j}: holes may not nest"));
                }
            }
        }
        Ok(())
    }

    /// Splits boundary segments at `points` that lie on them (within `tol`), so those
    /// points become boundary vertices. Returns the points that are not on the boundary.
    pub fn insert_boundary_points(&mut self, points: &[Point], tol: f64) -> Vec<Point> {
        let mut interior = Vec::new();
        for &p in points {
            let mut placed = false;
            for l in std::iter::once(&mut self.outer).chain(self.holes.iter_mut()) {
                if l.points.iter().any(|&q| dist(p, q) <= tol) {
                    placed = true;
                    break;
                }
                if let Some(i) = (0..l.points.len()).find(|&i| {
                    let (a, b) = l.segment(i);
                    segment_distance(p, a, b) <= tol
                }) {
                    l.points.insert(i + 1, p);
                    let name = l.parts[i].clone();
                    l.parts.insert(i + 1, name);
                    placed = true;
                    break;
                }
            }
            if !placed {
                interior.push(p);
            }
        }
        interior
    }
}

/// Whether `p` is inside the region a loop encloses, whatever its orientation.
fn inside(l: &Loop, p: Point) -> bool {
    l.winding(p) != 0
}

fn named(points: Vec<Point>, parts: &[&str]) -> Loop {
    Loop {
        points,
        parts: parts.iter().map(|s| s.to_string()).collect(),
    }
}

/// Points of the arc of radius `r` about `c` from angle `a0` to `a1` (radians), at most
/// `size` apart, both ends included.
fn arc(c: Point, r: f64, a0: f64, a1: f64, size: f64) -> Vec<Point> {
    let n = ((r * (a1 - a0).abs() / size).ceil() as usize).max(2);
    (0..=n)
        .map(|k| {
            let a = a0 + (a1 - a0) * k as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}

/// `[x0, x0 + w] x [y0, y0 + h]`; parts `bottom`, `right`, `top`, `left`.
pub fn rectangle(origin: Point, w: f64, h: f64) -> Domain {
    let [x, y] = origin;
    Domain {
        outer: named(
            vec![[x, y], [x + w, y], [x + w, y + h], [x, y + h]],
            &["bottom", "right", "top", "left"],
        ),
        holes: vec![],
    }
}

/// Quarter of a plate with a central hole: `[0, w] x [0, h]` minus the disc of radius
/// `r` at the origin; parts `bottom` (y = 0), `right`, `top`, `left` (x = 0), `hole`.
pub fn plate_with_hole(w: f64, h: f64, r: f64, size: f64) -> Domain {
    let mut points = vec![[r, 0.0], [w, 0.0], [w, h], [0.0, h]];
    let mut parts = vec!["bottom", "right", "top", "left"];
    let hole = arc([0.0, 0.0], r, std::f64::consts::FRAC_PI_2, 0.0, size);
    points.extend(hole[..hole.len() - 1].iter());
    parts.extend(std::iter::repeat_n("hole", hole.len() - 1));
    Domain {
        outer: named(points, &parts),
        holes: vec![],
    }
}

/// Quarter disc of radius `r` in the first quadrant; parts `bottom` (y = 0), `arc`,
/// `left` (x = 0).
pub fn quarter_disc(r: f64, size: f64) -> Domain {
    let rim = arc([0.0, 0.0], r, 0.0, std::f64::consts::FRAC_PI_2, size);
    let mut points = vec![[0.0, 0.0]];
    let mut parts = vec!["bottom"];
    points.extend(rim.iter());
    parts.extend(std::iter::repeat_n("arc", rim.len() - 1));
    parts.push("left");
    Domain {
        outer: named(points, &parts),
        holes: vec![],
    }
}

/// `[0, w] x [0, h]` whose bottom edge is split at `x = crack` into the free crack face
/// (`crack`, x < crack) and the `ligament`; the other parts `right`, `top`, `left`.
pub fn cracked_rectangle(w: f64, h: f64, crack: f64) -> Domain {
    Domain {
        outer: named(
            vec![[0.0, 0.0], [crack, 0.0], [w, 0.0], [w, h], [0.0, h]],
            &["crack", "ligament", "right", "top", "left"],
        ),
        holes: vec![],
    }
}

/// A general polygon with holes; outer segments named by `names` (default `edge{i}`),
/// hole `k`'s segments `hole{k}`. Orientation is fixed here.
pub fn polygon(
    outer: Vec<Point>,
    names: Option<Vec<String>>,
    holes: Vec<Vec<Point>>,
) -> Result<Domain, String> {
    let n = outer.len();
    let parts = match names {
        Some(names) if names.len() == n => names,
        Some(names) => return Err(format!("{} edge names for {} outer edges", names.len(), n)),
        None => (0..n).map(|i| format!("edge{i}")).collect(),
    };
    if let Some((i, name)) = parts
        .iter()
        .enumerate()
        .find(|(_, n)| n.is_empty() || n.trim() != n.as_str())
    {
        return Err(format!(
            "names[{i}]: '{name}': a part's name is a word without spaces at its ends (probes and loads name it with `on`)"
        ));
    }
    let hole_part = |name: &str| (0..holes.len()).find(|k| name == format!("hole{k}"));
    if let Some((name, k)) = parts.iter().find_map(|p| hole_part(p).map(|k| (p, k))) {
        return Err(format!(
            "names: '{name}' is the part of hole {k}'s boundary: an outer edge named so would join it; name the edge otherwise"
        ));
    }
    let mut outer = Loop {
        points: outer,
        parts,
    };
    if outer.signed_area2() < 0.0 {
        outer.points.reverse();
        outer.parts.reverse();
        outer.parts.rotate_left(1);
    }
    let holes = holes
        .into_iter()
        .enumerate()
        .map(|(k, pts)| {
            let mut l = Loop {
                parts: vec![format!("hole{k}"); pts.len()],
                points: pts,
            };
            if l.signed_area2() > 0.0 {
                l.points.reverse();
            }
            l
        })
        .collect();
    let d = Domain { outer, holes };
    d.validate()?;
    Ok(d)
}

/// The first `found(i, j)` that is something, over the pairs `i < j` of `spans` (`[lo,
/// hi]` intervals) that overlap within `tol`: a sweep over the sorted starts, so the pairs
/// that cannot meet (most of a boundary's segments) are never looked at.
fn first_overlapping<T>(
    spans: &[(f64, f64)],
    tol: f64,
    mut found: impl FnMut(usize, usize) -> Option<T>,
) -> Option<T> {
    let mut order: Vec<usize> = (0..spans.len()).collect();
    order.sort_by(|&a, &b| spans[a].0.total_cmp(&spans[b].0).then(a.cmp(&b)));
    for (k, &a) in order.iter().enumerate() {
        for &b in order[k + 1..]
            .iter()
            .take_while(|&&b| spans[b].0 <= spans[a].1 + tol)
        {
            if let Some(t) = found(a.min(b), a.max(b)) {
                return Some(t);
            }
        }
    }
    None
}

/// A segment `(loop, a, b)` of a domain's loops (the outer loop is 0).
type Segment = (usize, Point, Point);

/// Where segments `s` and `t` meet other than at a corner they share: an end of one
/// inside the other (within `tol` of it and farther than `tol` from its ends). A loop's
/// neighbouring segments share a corner, an end of both; they meet so only where one
/// folds back over the other.
fn touching(s: &Segment, t: &Segment, tol: f64) -> Option<Point> {
    let inside = |p: Point, a: Point, b: Point| {
        segment_distance(p, a, b) <= tol && dist(p, a) > tol && dist(p, b) > tol
    };
    [s.1, s.2]
        .into_iter()
        .find(|&p| inside(p, t.1, t.2))
        .or_else(|| [t.1, t.2].into_iter().find(|&p| inside(p, s.1, s.2)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sweep_visits_every_overlapping_pair_once_and_no_other() {
        // Spans from a small linear congruential sequence: touching, nested, apart.
        let mut x: u64 = 12345;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as f64 / (1u64 << 31) as f64 * 10.0
        };
        let mut spans: Vec<(f64, f64)> = (0..300)
            .map(|_| {
                let (a, w) = (next(), next() / 20.0);
                (a, a + w)
            })
            .collect();
        spans.extend([(3.0, 3.0), (3.0, 3.0), (5.0, 6.0), (6.0 + 1e-13, 7.0)]);
        let tol = 1e-12;
        let mut seen = Vec::new();
        let none: Option<()> = first_overlapping(&spans, tol, |i, j| {
            seen.push((i, j));
            None
        });
        assert!(none.is_none());
        seen.sort_unstable();
        let mut all = Vec::new();
        for i in 0..spans.len() {
            for j in i + 1..spans.len() {
                let (a, b) = (spans[i], spans[j]);
                if a.0 <= b.1 + tol && b.0 <= a.1 + tol {
                    all.push((i, j));
                }
            }
        }
        assert!(all.len() > 300, "{}", all.len());
        assert_eq!(seen, all);
        // It stops at the first pair found.
        let mut calls = 0;
        let first = first_overlapping(&spans, tol, |i, j| {
            calls += 1;
            Some((i, j))
        });
        assert!(first.is_some() && calls == 1);
    }

    #[test]
    fn shapes_have_their_areas_and_parts() {
        let r = rectangle([0.0, -6.0], 48.0, 12.0);
        assert!((r.area() - 576.0).abs() < 1e-9);
        assert!(r.contains([1.0, 0.0], 0.0) && !r.contains([1.0, 7.0], 0.0));
        let p = plate_with_hole(100.0, 100.0, 10.0, 0.5);
        let exact = 1e4 - std::f64::consts::PI * 100.0 / 4.0;
        assert!((p.area() - exact).abs() < 1e-3 * exact);
        assert!(!p.contains([2.0, 2.0], 0.0) && p.contains([20.0, 2.0], 0.0));
        assert_eq!(p.part_names(), ["bottom", "hole", "left", "right", "top"]);
        let q = quarter_disc(50.0, 1.0);
        assert!((q.area() - std::f64::consts::PI * 2500.0 / 4.0).abs() < 1e-3 * 2000.0);
        assert_eq!(q.part_of([0.0, 10.0], [0.0, 11.0], 1e-9), Some("left"));
        let c = cracked_rectangle(100.0, 100.0, 20.0);
        assert_eq!(c.part_of([5.0, 0.0], [6.0, 0.0], 1e-9), Some("crack"));
        assert_eq!(c.part_of([25.0, 0.0], [26.0, 0.0], 1e-9), Some("ligament"));
        assert_eq!(c.part_of([5.0, 0.0], [6.0, 1.0], 1e-9), None);
        for d in [r, p, q, c] {
            d.validate().unwrap();
        }
    }

    #[test]
    fn polygons_are_oriented_and_checked() {
        let clockwise = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
        let d = polygon(
            clockwise,
            None,
            vec![vec![[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]]],
        )
        .unwrap();
        assert!(d.outer.signed_area2() > 0.0 && d.holes[0].signed_area2() < 0.0);
        assert!((d.area() - 0.96).abs() < 1e-12);
        let bowtie = vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(polygon(bowtie, None, vec![])
            .unwrap_err()
            .contains("intersects itself"));
        // Two squares that share a corner: a hinge, whose halves turn about it.
        let hinge = vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [20.0, 10.0],
            [20.0, 20.0],
            [10.0, 20.0],
            [10.0, 10.0],
            [0.0, 10.0],
        ];
        assert!(polygon(hinge, None, vec![])
            .unwrap_err()
            .contains("touches itself at [10.0, 10.0]"));
        // A body far from the origin for its size: its corners fell together.
        let far = rectangle([1e99, 0.0], 60.0, 6.0).validate().unwrap_err();
        assert!(
            far.contains("below the precision of its coordinates"),
            "{far}"
        );
        assert!(rectangle([1e9, 0.0], 60.0, 6.0).validate().is_ok());
        // An outer edge may not take a hole's part name.
        let square = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let hole = vec![vec![[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]]];
        let names = |n: &str| Some(["a", n, "c", "d"].map(String::from).to_vec());
        assert!(polygon(square.clone(), names("hole0"), hole.clone())
            .unwrap_err()
            .contains("'hole0' is the part of hole 0's boundary"));
        assert!(polygon(square.clone(), names("hole1"), hole).is_ok());
        assert!(polygon(square.clone(), names("hole0"), vec![]).is_ok());
        for bad in ["", " left", "left "] {
            let e = polygon(square.clone(), names(bad), vec![]).unwrap_err();
            assert!(e.contains(&format!("names[1]: '{bad}'")), "{e}");
        }
        // Edges of one name form one part.
        let d = polygon(square, names("a"), vec![]).unwrap();
        assert_eq!(d.outer.parts.iter().filter(|p| *p == "a").count(), 2);
        let outside = vec![vec![[2.0, 2.0], [3.0, 2.0], [3.0, 3.0]]];
        assert!(polygon(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], None, outside).is_err());
    }

    #[test]
    fn boundary_points_split_segments() {
        let mut d = rectangle([0.0, 0.0], 60.0, 6.0);
        let inside = d.insert_boundary_points(&[[30.0, 6.0], [0.0, 0.0], [10.0, 3.0]], 1e-9);
        assert_eq!(inside, vec![[10.0, 3.0]]);
        assert_eq!(d.outer.points.len(), 5);
        assert_eq!(d.outer.parts[3], "top");
    }
}
