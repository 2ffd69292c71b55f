//! `hlsm-par inspect`: spectra of the triangle matrices per shape and of the assembled,
//! constrained system (dense, for lattices of at most `ASSEMBLED_LIMIT` DOFs).

use crate::geom::Point;
use crate::lattice::Lattice;
use crate::methods::spectrum::{self, Spectrum};
use crate::methods::{Method, Model};
use crate::names::Named;
use crate::scenes::Scene;
use crate::solve::{constraints, dense};
use serde::Serialize;
use std::collections::HashMap;
use std::hash::BuildHasherDefault;

/// Largest system whose dense spectrum is computed.
pub const ASSEMBLED_LIMIT: usize = 3000;

/// Zero-energy modes beyond the expected ones.
#[derive(Serialize, Clone, Debug)]
pub struct Counts {
    /// Most in one triangle matrix.
    pub per_triangle: usize,
    /// In the assembled system with the supports and pins eliminated (null if too large).
    pub assembled: Option<usize>,
}

/// The inspection of one method on one scene.
#[derive(Serialize, Clone, Debug)]
pub struct Inspection {
    /// Method.
    pub method: String,
    /// hlsm layout.
    pub layout: Option<String>,
    /// hlsm sub springs.
    pub subsprings: Option<usize>,
    /// Piece springs: `lattice` (then `kn`, `ks` are used) or `triangle` (fitted per
    /// triangle; `kn`, `ks` are the lattice's, unused).
    pub calibration: String,
    /// Normal spring stiffness.
    pub kn: f64,
    /// Shear spring stiffness.
    pub ks: f64,
    /// Spurious zero-energy modes (beyond rigid motion and, for hlsm, the dependence vectors).
    pub spurious_modes: Counts,
    /// Negative eigenvalues.
    pub negative_eigenvalues: Counts,
    /// Condition estimate of the assembled, constrained system (null if not computed).
    pub assembled_condition: Option<f64>,
    /// Unknowns of the constrained system.
    pub constrained_dofs: usize,
    /// Distinct triangle shapes.
    pub shape_classes: usize,
    /// The most common shapes with their spectra.
    pub classes: Vec<ShapeClass>,
}

/// Triangles of one shape (similar triangles share their spectrum's counts).
#[derive(Clone, Debug, Serialize)]
pub struct ShapeClass {
    /// Edge lengths over the longest, sorted.
    pub shape: [f64; 3],
    /// Triangles in the class.
    pub count: usize,
    /// Zero modes beyond the expected ones.
    pub spurious_modes: usize,
    /// Negative eigenvalues.
    pub negative_eigenvalues: usize,
    /// Condition estimate of the triangle matrix.
    pub condition: f64,
}

/// Spectra of the lattice's triangle shape classes (the `limit` most common are analysed),
/// most common first, and the number of classes.
pub fn shape_classes(lattice: &Lattice, model: &Model, limit: usize) -> (Vec<ShapeClass>, usize) {
    Shapes::of(lattice, limit).spectra(model)
}

/// A multiply-rotate hash of a few small integers (the shape keys): SipHash's protection
/// against chosen keys buys nothing here and costs most of a pass over 1e6 triangles.
#[derive(Default)]
struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        bytes.iter().for_each(|&b| self.write_u64(u64::from(b)));
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }
}

/// The shape class of some triangles: its key (side ratios to the longest side, to
/// 1e-3), how many, and the lowest-numbered of them (its number and corners).
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeCount {
    key: [i64; 3],
    count: usize,
    first: usize,
    corners: [Point; 3],
}

impl ShapeCount {
    /// Numbers per class in [`ShapeCount::row`].
    pub const WIDTH: usize = 11;

    /// The class as numbers (every one exact in an `f64`), to send between ranks.
    pub fn row(&self) -> [f64; Self::WIDTH] {
        let [k0, k1, k2] = self.key.map(|k| k as f64);
        let c = self.corners;
        [
            k0,
            k1,
            k2,
            self.count as f64,
            self.first as f64,
            c[0][0],
            c[0][1],
            c[1][0],
            c[1][1],
            c[2][0],
            c[2][1],
        ]
    }

    /// The class of a [`ShapeCount::row`].
    pub fn of_row(r: &[f64]) -> Self {
        ShapeCount {
            key: [r[0], r[1], r[2]].map(|k| k as i64),
            count: r[3] as usize,
            first: r[4] as usize,
            corners: [[r[5], r[6]], [r[7], r[8]], [r[9], r[10]]],
        }
    }
}

/// The shape classes of `triangles` (each its number and corners), in no order.
pub fn shape_counts(triangles: impl Iterator<Item = (usize, [Point; 3])>) -> Vec<ShapeCount> {
    let mut classes: HashMap<[i64; 3], usize, BuildHasherDefault<KeyHasher>> = Default::default();
    let mut out: Vec<ShapeCount> = Vec::new();
    // A lattice's triangles come in runs of few shapes: the last two classes met answer
    // most lookups without hashing.
    let mut recent: [Option<([i64; 3], usize)>; 2] = [None; 2];
    for (t, p) in triangles {
        let mut e = [0, 1, 2].map(|k| crate::geom::dist(p[k], p[(k + 1) % 3]));
        e.sort_by(f64::total_cmp);
        let key = [
            (1e3 * e[0] / e[2]).round() as i64,
            (1e3 * e[1] / e[2]).round() as i64,
            1000,
        ];
        let i = match recent.iter().flatten().find(|r| r.0 == key) {
            Some(&(_, i)) => i,
            None => {
                let i = *classes.entry(key).or_insert_with(|| {
                    out.push(ShapeCount {
                        key,
                        count: 0,
                        first: t,
                        corners: p,
                    });
                    out.len() - 1
                });
                recent = [Some((key, i)), recent[0]];
                i
            }
        };
        let c = &mut out[i];
        c.count += 1;
        if t < c.first {
            (c.first, c.corners) = (t, p);
        }
    }
    out
}

/// The lattice's triangle shapes: the most common, and how many there are.
#[derive(Clone, Debug)]
pub struct Shapes {
    /// The most common: key, count, one triangle of the shape; most common first.
    common: Vec<([i64; 3], usize, crate::geom::Triangle)>,
    /// Shapes in all.
    total: usize,
}

impl Shapes {
    /// The `limit` most common shapes of `lattice` and how many there are.
    pub fn of(lattice: &Lattice, limit: usize) -> Self {
        let corners = |t: &[usize; 3]| t.map(|p| lattice.points[p]);
        Self::merge(
            shape_counts(lattice.triangles.iter().map(corners).enumerate()),
            limit,
        )
    }

    /// The `limit` most common of the classes `counts` (of parts of one lattice: a class
    /// may come more than once) and how many classes there are; each class keeps its
    /// lowest-numbered triangle, so the result does not depend on how the lattice was cut.
    pub fn merge(counts: impl IntoIterator<Item = ShapeCount>, limit: usize) -> Self {
        let mut classes: HashMap<[i64; 3], ShapeCount, BuildHasherDefault<KeyHasher>> =
            Default::default();
        for c in counts {
            match classes.entry(c.key) {
                std::collections::hash_map::Entry::Vacant(v) => {
                    v.insert(c);
                }
                std::collections::hash_map::Entry::Occupied(mut o) => {
                    let have = o.get_mut();
                    have.count += c.count;
                    if c.first < have.first {
                        (have.first, have.corners) = (c.first, c.corners);
                    }
                }
            }
        }
        let total = classes.len();
        let mut list: Vec<ShapeCount> = classes.into_values().collect();
        list.sort_by(|a, b| b.count.cmp(&a.count).then(a.key.cmp(&b.key)));
        let common = list
            .into_iter()
            .take(limit)
            .map(|c| (c.key, c.count, crate::geom::Triangle::new(c.corners)))
            .collect();
        Shapes { common, total }
    }

    /// The spectra of the common shapes under `model`, and the number of shapes.
    pub fn spectra(&self, model: &Model) -> (Vec<ShapeClass>, usize) {
        let expected = spectrum::expected_zero_modes(model.method);
        let out = self
            .common
            .iter()
            .map(|(key, count, tri)| {
                let s = spectrum::spectrum(&model.triangle_matrix(tri, [true; 3]));
                ShapeClass {
                    shape: key.map(|k| k as f64 / 1e3),
                    count: *count,
                    spurious_modes: s.zero.saturating_sub(expected),
                    negative_eigenvalues: s.negative,
                    condition: s.condition,
                }
            })
            .collect();
        (out, self.total)
    }
}

/// Inspects `scene` with `method`.
pub fn inspect(scene: &Scene, method: Method) -> Inspection {
    let model = scene.model(method);
    let (classes, total) = shape_classes(&scene.lattice, &model, 1000);
    let per_triangle_spurious = classes.iter().map(|c| c.spurious_modes).max().unwrap_or(0);
    let per_triangle_negative = classes
        .iter()
        .map(|c| c.negative_eigenvalues)
        .max()
        .unwrap_or(0);
    let bs = method.dofs_per_particle();
    let fixed: std::collections::HashSet<usize> = constraints::prescribed(
        scene,
        method,
        &constraints::Bodies::of_scene(scene).firsts(),
    )
    .iter()
    .map(|p| p.particle * bs + p.component.index())
    .collect();
    let n = scene.lattice.points.len() * bs;
    let free: Vec<usize> = (0..n).filter(|d| !fixed.contains(d)).collect();
    let assembled: Option<Spectrum> = (free.len() <= ASSEMBLED_LIMIT).then(|| {
        let k = dense::stiffness(&scene.lattice, &model);
        let kf = nalgebra::DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])]);
        spectrum::spectrum(&kf)
    });
    let (layout, subsprings) = match method {
        Method::Hlsm(s) => (Some(s.layout.name().to_string()), Some(s.count)),
        _ => (None, None),
    };
    Inspection {
        method: method.name().into(),
        layout,
        subsprings,
        calibration: scene.calibration.name().into(),
        kn: model.springs.kn,
        ks: model.springs.ks,
        spurious_modes: Counts {
            per_triangle: per_triangle_spurious,
            assembled: assembled.map(|s| s.zero),
        },
        negative_eigenvalues: Counts {
            per_triangle: per_triangle_negative,
            assembled: assembled.map(|s| s.negative),
        },
        assembled_condition: assembled.map(|s| s.condition),
        constrained_dofs: free.len(),
        shape_classes: total,
        classes: classes.into_iter().take(20).collect(),
    }
}

/// The inspection as text.
pub fn describe(i: &Inspection) -> String {
    let name = match (&i.layout, i.subsprings) {
        (Some(l), Some(n)) => format!("{} (layout {l}, {n} sub springs)", i.method),
        _ => i.method.clone(),
    };
    let opt = |v: Option<usize>| {
        v.map(|v| v.to_string())
            .unwrap_or_else(|| format!("not computed (> {ASSEMBLED_LIMIT} DOFs)"))
    };
    let mut s = format!(
        "{name}: {}kn = {:.4e}, ks = {:.4e}{}\n  spurious zero-energy modes: {} per triangle (worst shape), {} in the assembled constrained system ({} DOFs)\n  negative eigenvalues: {} per triangle (worst shape), {} assembled; condition estimate {}\n  {} triangle shapes; the most common:\n",
        match (i.method.as_str(), i.calibration.as_str()) {
            ("fem", _) => "no springs (the lattice's, unused: ",
            (_, "triangle") => "springs fitted per triangle (the lattice's, unused: ",
            _ => "",
        },
        i.kn,
        i.ks,
        match (i.ks < 0.0, i.method == "fem" || i.calibration == "triangle") {
            (_, true) => ")",
            (true, false) => " (negative)",
            _ => "",
        },
        i.spurious_modes.per_triangle,
        opt(i.spurious_modes.assembled),
        i.constrained_dofs,
        i.negative_eigenvalues.per_triangle,
        opt(i.negative_eigenvalues.assembled),
        i.assembled_condition.map(|c| format!("{c:.3e}")).unwrap_or_else(|| "-".into()),
        i.shape_classes
    );
    for c in i.classes.iter().take(5) {
        s += &format!(
            "    shape {:?}: {} triangles, {} spurious, {} negative, condition {:.3e}\n",
            c.shape, c.count, c.spurious_modes, c.negative_eigenvalues, c.condition
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::generate::{generate, LatticeSpec, Structure};

    fn key_counts(s: &Shapes) -> Vec<([i64; 3], usize, [Point; 3])> {
        s.common.iter().map(|(k, n, t)| (*k, *n, t.p)).collect()
    }

    /// Shape classes counted over parts of a lattice and merged are those of the whole,
    /// with the same representative triangles, however the triangles are split.
    #[test]
    fn shapes_counted_in_parts_merge_into_the_whole_lattices() {
        let spec = LatticeSpec {
            structure: Structure::D,
            size: 0.5,
            disturbance: 0.2,
            seed: 7,
            angle: 0.0,
        };
        let domain = crate::geometry::rectangle([0.0, 0.0], 6.0, 3.0);
        let l = generate(&domain, &spec, &[]).expect("a disturbed lattice");
        let whole = Shapes::of(&l, 50);
        assert!(whole.total > 10, "a disturbed lattice has many shapes");
        let corners = |t: usize| l.triangles[t].map(|p| l.points[p]);
        for parts in [2, 3, 5] {
            let rows: Vec<f64> = (0..parts)
                .flat_map(|r| {
                    let mine = (0..l.triangles.len()).filter(move |t| (t * 7 + 3) % parts == r);
                    shape_counts(mine.map(|t| (t, corners(t))))
                })
                .flat_map(|c| c.row())
                .collect();
            let merged = Shapes::merge(rows.chunks(ShapeCount::WIDTH).map(ShapeCount::of_row), 50);
            assert_eq!(merged.total, whole.total);
            assert_eq!(key_counts(&merged), key_counts(&whole), "{parts} parts");
        }
    }
}
