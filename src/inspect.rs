//! `hlsm-par inspect`: spectra of the triangle matrices per shape and of the assembled,
//! constrained system (dense, for lattices of at most `ASSEMBLED_LIMIT` DOFs).

use crate::lattice::Lattice;
use crate::methods::spectrum::{self, Spectrum};
use crate::methods::{Method, Model};
use crate::names::Named;
use crate::scenes::Scene;
use crate::solve::{constraints, dense};
use serde::Serialize;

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

/// The lattice's triangle shapes (side ratios to the longest side, to 1e-3).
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
        let mut classes: std::collections::HashMap<[i64; 3], (usize, usize)> = Default::default();
        for t in 0..lattice.triangles.len() {
            let tri = lattice.triangle(t);
            let mut e: Vec<f64> = (0..3).map(|k| tri.edge_vector(k).norm()).collect();
            e.sort_by(f64::total_cmp);
            let key = [
                (1e3 * e[0] / e[2]).round() as i64,
                (1e3 * e[1] / e[2]).round() as i64,
                1000,
            ];
            classes.entry(key).or_insert((0, t)).0 += 1;
        }
        let total = classes.len();
        let mut list: Vec<([i64; 3], (usize, usize))> = classes.into_iter().collect();
        list.sort_by(|a, b| b.1 .0.cmp(&a.1 .0).then(a.0.cmp(&b.0)));
        let common = list
            .into_iter()
            .take(limit)
            .map(|(key, (count, t))| (key, count, lattice.triangle(t)))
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
        if i.calibration == "triangle" && i.method != "fem" {
            "springs fitted per triangle (the lattice's, unused: "
        } else {
            ""
        },
        i.kn,
        i.ks,
        match (i.ks < 0.0, i.calibration == "triangle" && i.method != "fem") {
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
