//! Regular triangular lattices of rectangles.

use super::Lattice;
use crate::show::written;

/// How the rows end on the rectangle's left and right edges, which cut the rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RowEnds {
    /// A particle on the edge at every row: 30-60-90 half cells, which no spring
    /// calibration fits.
    #[default]
    Half,
    /// A particle on the edge at every other row: 30-120-30 cells, which springs fitted
    /// per triangle fit exactly.
    Obtuse,
}

impl crate::names::Named for RowEnds {
    const NAMES: &'static [(Self, &'static str)] =
        &[(RowEnds::Half, "half"), (RowEnds::Obtuse, "obtuse")];
}
crate::deserialize_named!(RowEnds);

/// A regular triangular lattice of `[0, w] x [0, h]`, equilateral up to rounding the
/// number of cells, with bond lengths within about 15 % of `size` where `h` holds several
/// rows (two rows are the fewest). Rows alternate a
/// half-cell offset and their number is even, so the four corners and the midpoints of
/// the bottom and top edges are particles. The row ends are half cells (right triangles).
pub fn rectangle(w: f64, h: f64, size: f64) -> Result<Lattice, String> {
    rectangle_with(w, h, size, RowEnds::Half)
}

/// [`rectangle`] with the row ends `ends`; with [`RowEnds::Obtuse`] the number of cells
/// per row is even, so that the bottom and top rows (full rows) keep the corners and
/// midpoints.
pub fn rectangle_with(w: f64, h: f64, size: f64, ends: RowEnds) -> Result<Lattice, String> {
    if !(size > 0.0 && size.is_finite()) {
        return Err(format!(
            "lattice size {} must be a finite number > 0",
            written(size)
        ));
    }
    if size > w.min(h) {
        return Err(format!(
            "lattice size {} is larger than the body ({} x {})",
            written(size),
            written(w),
            written(h)
        ));
    }
    let row_height = size * 3f64.sqrt() / 2.0;
    let ideal_rows = h / row_height;
    let even_rows = |r: f64| ((r / 2.0).round() * 2.0).max(2.0) as usize;
    // An even row count puts the bottom and top rows in the same pattern. Each candidate
    // is made equilateral (cell width 2 dy / sqrt 3); keep the one whose bonds are
    // closest to `size`.
    let mut best = (f64::INFINITY, 0, 0);
    for ny in [even_rows(ideal_rows - 1.0), even_rows(ideal_rows + 1.0)] {
        let dy = h / ny as f64;
        let cells = w / (dy * 2.0 / 3f64.sqrt());
        let nx = match ends {
            RowEnds::Half => (cells.round() as usize).max(1),
            RowEnds::Obtuse => (((cells / 2.0).round() * 2.0) as usize).max(2),
        };
        let dx = w / nx as f64;
        let side = (dy * dy + dx * dx / 4.0).sqrt();
        let err = (dx / size).ln().abs().max((side / size).ln().abs());
        if err < best.0 {
            best = (err, nx, ny);
        }
    }
    Ok(offset_rows(w, h, best.1, best.2, ends))
}

/// The lattice with `cols` cells per row and `rows` rows. Rows alternate a half-cell
/// offset, chosen so that the bottom row has a particle at `w / 2`.
fn offset_rows(w: f64, h: f64, cols: usize, rows: usize, ends: RowEnds) -> Lattice {
    let obtuse = ends == RowEnds::Obtuse;
    let (dx, dy) = (w / cols as f64, h / rows as f64);
    let mut lattice = Lattice::default();
    let mut row_start = Vec::with_capacity(rows + 1);
    for j in 0..=rows {
        row_start.push(lattice.points.len());
        let y = if j == rows { h } else { j as f64 * dy };
        let offset = (j + cols) % 2 == 1;
        let xs: Vec<f64> = if !offset {
            (0..=cols)
                .map(|i| if i == cols { w } else { i as f64 * dx })
                .collect()
        } else if obtuse {
            (0..cols).map(|i| (i as f64 + 0.5) * dx).collect()
        } else {
            std::iter::once(0.0)
                .chain((0..cols).map(|i| (i as f64 + 0.5) * dx))
                .chain(std::iter::once(w))
                .collect()
        };
        lattice.points.extend(xs.into_iter().map(|x| [x, y]));
    }
    row_start.push(lattice.points.len());
    for j in 0..rows {
        let lower: Vec<usize> = (row_start[j]..row_start[j + 1]).collect();
        let upper: Vec<usize> = (row_start[j + 1]..row_start[j + 2]).collect();
        zip_rows(&mut lattice, &lower, &upper);
    }
    if obtuse {
        // Each shortened row leaves a notch at both edges between the full rows below
        // and above it: fill it with the 30-120-30 triangle.
        for j in (1..rows).step_by(2) {
            let (below, row, above) = (row_start[j - 1], row_start[j], row_start[j + 1]);
            let (last_below, last_row, last_above) = (row - 1, above - 1, row_start[j + 2] - 1);
            lattice.triangles.push([below, row, above]);
            lattice.triangles.push([last_below, last_above, last_row]);
        }
    }
    lattice
}

/// Triangulates the strip between two rows of particles sorted by x: each step closes
/// the triangle on whichever row's next particle comes first; on a tie (the rows' last
/// particles at x = w) the one with the larger smallest angle.
fn zip_rows(lattice: &mut Lattice, lower: &[usize], upper: &[usize]) {
    let (mut i, mut j) = (0, 0);
    let min_angle = |t: [usize; 3]| {
        let p = t.map(|k| lattice.points[k]);
        super::min_angle_deg(&crate::geom::Triangle::new(p))
    };
    // Ties are told apart relative to the rows' length: the lattice does not depend on
    // the unit of length (an absolute floor of 1e-9 merged distinct particles' x below
    // a body size of about 1e-8).
    let x = |k: usize| lattice.points[k][0];
    let span = [lower, upper]
        .iter()
        .flat_map(|row| row.first().zip(row.last()))
        .fold(0.0f64, |m, (&a, &b)| m.max((x(b) - x(a)).abs()));
    let mut tris = Vec::new();
    while i + 1 < lower.len() || j + 1 < upper.len() {
        let along_lower = (i + 1 < lower.len()).then(|| [lower[i], lower[i + 1], upper[j]]);
        let along_upper = (j + 1 < upper.len()).then(|| [lower[i], upper[j + 1], upper[j]]);
        let take_lower = match (along_lower, along_upper) {
            (Some(a), Some(b)) => {
                let (xl, xu) = (lattice.points[a[1]][0], lattice.points[b[1]][0]);
                if (xl - xu).abs() > 1e-9 * xl.abs().max(xu.abs()).max(span) {
                    xl < xu
                } else {
                    min_angle(a) >= min_angle(b)
                }
            }
            (a, _) => a.is_some(),
        };
        if take_lower {
            tris.push(along_lower.expect("checked"));
            i += 1;
        } else {
            tris.push(along_upper.expect("checked"));
            j += 1;
        }
    }
    lattice.triangles.extend(tris);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beam_lattice_has_the_load_and_support_points_and_ccw_triangles() {
        let l = rectangle(60.0, 6.0, 1.0).unwrap();
        for p in [[0.0, 0.0], [60.0, 0.0], [30.0, 6.0], [30.0, 0.0]] {
            assert!(l.find_point(p, 1e-9).is_some(), "{p:?}");
        }
        for t in 0..l.triangles.len() {
            assert!(l.triangle(t).area > 0.0);
        }
        assert!((l.area() - 360.0).abs() < 1e-9);
        // Equilateral inside, 30-60-90 half cells at the ends: nothing thinner.
        let q = crate::lattice::quality(&l);
        assert!(q.min_angle_deg > 29.0, "min angle {}", q.min_angle_deg);
        let mean = l.mean_bond_length();
        assert!((mean - 1.0).abs() < 0.16, "mean bond {mean}");
        let fine = rectangle(60.0, 6.0, 0.125).unwrap().mean_bond_length();
        assert!((fine - 0.125).abs() < 0.01, "mean bond {fine}");
    }

    #[test]
    fn interior_triangles_are_nearly_equilateral() {
        let l = rectangle(60.0, 6.0, 1.0).unwrap();
        let worst = (0..l.triangles.len())
            .map(|t| {
                let tri = l.triangle(t);
                let e: Vec<f64> = (0..3).map(|k| tri.edge_vector(k).norm()).collect();
                e.iter().cloned().fold(0.0, f64::max) / e.iter().cloned().fold(f64::MAX, f64::min)
            })
            .filter(|r| *r < 1.5) // the half cells at the ends are right triangles
            .fold(0.0, f64::max);
        assert!(worst < 1.01, "edge ratio {worst}");
    }

    #[test]
    fn the_lattice_does_not_depend_on_the_unit_of_length() {
        // tension_square's 100 x 100 at size 20: below a body size of about 1e-8 an
        // absolute tie tolerance zipped the rows otherwise (min angle 19.2 against 31.0
        // degrees).
        let one = rectangle(100.0, 100.0, 20.0).unwrap();
        for s in [1e-3, 1e-10, 1e-90, 1e50] {
            let scaled = rectangle(100.0 * s, 100.0 * s, 20.0 * s).unwrap();
            assert_eq!(scaled.triangles, one.triangles, "scale {s}");
            assert_eq!(scaled.points.len(), one.points.len(), "scale {s}");
        }
    }

    #[test]
    fn rejects_bad_sizes() {
        assert!(rectangle(60.0, 6.0, 0.0).is_err());
        assert!(rectangle(60.0, 6.0, -1.0).is_err());
        assert!(rectangle(60.0, 6.0, 7.0).is_err());
        assert!(rectangle(60.0, 6.0, f64::NAN).is_err());
    }

    #[test]
    fn obtuse_row_ends_give_30_120_30_cells_that_fit() {
        use crate::methods::calibration::fit;
        use crate::methods::material::{Material, Plane};
        let l = rectangle_with(100.0, 100.0, 2.0, RowEnds::Obtuse).unwrap();
        for p in [
            [0.0, 0.0],
            [100.0, 0.0],
            [0.0, 100.0],
            [100.0, 100.0],
            [50.0, 0.0],
        ] {
            assert!(l.find_point(p, 1e-9).is_some(), "{p:?}");
        }
        assert!((l.area() - 1e4).abs() < 1e-6, "no gaps: {}", l.area());
        let d = Material {
            e: 1.0,
            nu: 0.2,
            plane: Plane::Stress,
        }
        .d_matrix_tensor_shear();
        let mut ys: Vec<f64> = l.points.iter().map(|p| p[1]).collect();
        ys.sort_by(f64::total_cmp);
        ys.dedup();
        let rows = ys.len() - 1;
        let dy = 100.0 / rows as f64;
        let mut obtuse = 0;
        for t in 0..l.triangles.len() {
            let tri = l.triangle(t);
            assert!(tri.area > 0.0, "counter-clockwise");
            assert!(fit(&tri, &d).exact, "triangle {t} fits");
            obtuse += usize::from(crate::lattice::min_angle_deg(&tri) < 31.0);
        }
        // Two 30-120-30 cells per shortened row, every other row.
        assert_eq!(obtuse, rows, "{rows} rows");
        // The edges on x = 0 and x = 100 span two rows each.
        for [a, b] in l.boundary_edges() {
            let (p, q) = (l.points[a], l.points[b]);
            if p[0] == q[0] && (p[0] == 0.0 || p[0] == 100.0) {
                assert!(((p[1] - q[1]).abs() - 2.0 * dy).abs() < 1e-9, "{p:?} {q:?}");
            }
        }
    }
}
