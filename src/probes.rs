//! Sampling results along probe lines and at points, with the method's own
//! interpolation (P1 for fem/lsm, the enriched field for hlsm; recovered nodal strain and
//! stress linearly), and errors against closed forms.

use crate::fields::{Component, Fields, Quantity};
use crate::geom::Point;
use crate::lattice::Lattice;
use crate::methods::Model;
use crate::pow2;
use crate::scenes::closed_forms::ClosedForm;
use crate::scenes::{PartProbe, Probe, ProbeShape, Scene};
use serde::Serialize;

/// Finds the triangle holding a point, through a bucket grid of triangle boxes.
pub struct Locator {
    origin: Point,
    cell: f64,
    nx: usize,
    ny: usize,
    buckets: Vec<Vec<usize>>,
}

impl Locator {
    /// Indexes `lattice` whose mean bond length is `mean_bond`.
    pub fn new(lattice: &Lattice, mean_bond: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &lattice.points {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let cell = (mean_bond * 2.0).max(1e-300);
        let nx = (((hi[0] - lo[0]) / cell) as usize + 1).min(1 << 12);
        let ny = (((hi[1] - lo[1]) / cell) as usize + 1).min(1 << 12);
        let cell = cell
            .max((hi[0] - lo[0]) / nx as f64)
            .max((hi[1] - lo[1]) / ny as f64);
        let mut loc = Locator {
            origin: lo,
            cell,
            nx,
            ny,
            buckets: vec![Vec::new(); nx * ny],
        };
        for (t, tri) in lattice.triangles.iter().enumerate() {
            let (mut a, mut b) = ([usize::MAX; 2], [0usize; 2]);
            for &p in tri {
                let c = loc.cell_of(lattice.points[p]);
                for k in 0..2 {
                    a[k] = a[k].min(c[k]);
                    b[k] = b[k].max(c[k]);
                }
            }
            for i in a[0]..=b[0] {
                for j in a[1]..=b[1] {
                    loc.buckets[j * nx + i].push(t);
                }
            }
        }
        loc
    }

    fn cell_of(&self, x: Point) -> [usize; 2] {
        let i = ((x[0] - self.origin[0]) / self.cell)
            .floor()
            .clamp(0.0, (self.nx - 1) as f64) as usize;
        let j = ((x[1] - self.origin[1]) / self.cell)
            .floor()
            .clamp(0.0, (self.ny - 1) as f64) as usize;
        [i, j]
    }

    /// The triangle holding `x` (boundary included, within a relative `1e-9`), with its
    /// smallest shape function at `x`: the largest such, the lowest-numbered of equals.
    pub fn locate(&self, lattice: &Lattice, x: Point) -> Option<(usize, f64)> {
        let [i, j] = self.cell_of(x);
        let mut best: Option<(usize, f64)> = None;
        for &t in &self.buckets[j * self.nx + i] {
            let n = lattice.triangle(t).shape(x);
            let worst = n.iter().copied().fold(f64::INFINITY, f64::min);
            if worst >= -1e-9 && best.is_none_or(|(_, w)| worst > w) {
                best = Some((t, worst));
            }
        }
        best
    }
}

/// The value of `quantity` at `x` in triangle `t`.
pub fn value_at(
    lattice: &Lattice,
    model: &Model,
    dofs: &[f64],
    fields: &Fields,
    quantity: Quantity,
    t: usize,
    x: Point,
) -> f64 {
    let tri = lattice.triangle(t);
    let verts = lattice.triangles[t];
    let bs = model.method.dofs_per_particle();
    let nodal = |table: &[[f64; 3]], c: usize| {
        let n = tri.shape(x);
        (0..3).map(|v| n[v] * table[verts[v]][c]).sum()
    };
    match quantity.component() {
        Component::Displacement(c) => {
            let local: Vec<f64> = verts
                .iter()
                .flat_map(|&p| dofs[p * bs..(p + 1) * bs].iter().copied())
                .collect();
            model.displacement_at(&tri, &local, x)[c]
        }
        Component::Strain(c) => nodal(&fields.strain, c),
        Component::Stress(c) => nodal(&fields.stress, c),
        // Not a field: traction probes sample a part through [`tractions`].
        Component::Traction => f64::NAN,
    }
}

/// The triangles that have a vertex among `particles`.
pub fn triangles_at(lattice: &Lattice, particles: &[usize]) -> Vec<usize> {
    let set: std::collections::HashSet<usize> = particles.iter().copied().collect();
    (0..lattice.triangles.len())
        .filter(|&t| lattice.triangles[t].iter().any(|p| set.contains(p)))
        .collect()
}

/// The internal force `K u` at each of `particles` (its block), summed over `triangles`
/// (those touching the particles) with the bond pieces `intact(t)`.
pub fn internal_forces(
    lattice: &Lattice,
    model: &Model,
    dofs: &[f64],
    triangles: &[usize],
    intact: impl Fn(usize) -> [bool; 3],
    particles: &[usize],
) -> Vec<Vec<f64>> {
    let bs = model.method.dofs_per_particle();
    let index: std::collections::HashMap<usize, usize> =
        particles.iter().enumerate().map(|(k, &p)| (p, k)).collect();
    let mut out = vec![vec![0.0; bs]; particles.len()];
    for &t in triangles {
        let tri = lattice.triangles[t];
        let k = model.triangle_matrix(&lattice.triangle(t), intact(t));
        let u: Vec<f64> = tri
            .iter()
            .flat_map(|&p| dofs[p * bs..(p + 1) * bs].iter().copied())
            .collect();
        let f = &k * nalgebra::DVector::from_vec(u);
        for (v, p) in tri.iter().enumerate() {
            if let Some(&i) = index.get(p) {
                out[i]
                    .iter_mut()
                    .zip(&f.as_slice()[v * bs..(v + 1) * bs])
                    .for_each(|(o, x)| *o += x);
            }
        }
    }
    out
}

/// The normal reaction `n.R = n.(K u - f)` (the force the support exerts on the body,
/// `f` the nodal loads `forces`) at each particle of `part` that `slot` places here (at the
/// block `slot(p)` of `forces` and the particle `slot(p)` of `lattice`, whose triangles
/// around it must all be there), 0 at the others.
pub fn normal_forces(
    lattice: &Lattice,
    model: &Model,
    dofs: &[f64],
    forces: &[f64],
    part: &PartProbe,
    slot: impl Fn(usize) -> Option<usize>,
) -> Vec<f64> {
    let bs = model.method.dofs_per_particle();
    let here: Vec<usize> = part.particles.iter().filter_map(|&p| slot(p)).collect();
    let triangles: Vec<usize> = triangles_at(lattice, &here);
    let internal = internal_forces(lattice, model, dofs, &triangles, |_| [true; 3], &here);
    let mut internal = internal.into_iter();
    part.particles
        .iter()
        .zip(&part.normal)
        .map(|(&p, n)| match slot(p) {
            Some(k) => {
                let f = internal.next().expect("one force per particle here");
                let r = [f[0] - forces[k * bs], f[1] - forces[k * bs + 1]];
                r[0] * n[0] + r[1] * n[1]
            }
            None => 0.0,
        })
        .collect()
}

/// The normal forces of `part`'s particles as tractions `n.R / length`: averaged over the
/// part's window if it has one, else each over its own length. The boundary stress a
/// lattice model gets right; positive in tension.
pub fn window(part: &PartProbe, normal_force: &[f64]) -> Vec<f64> {
    (0..part.particles.len())
        .map(|i| {
            let inside = |j: &usize| match part.window {
                Some(w) => part.distance(i, *j) <= w / 2.0,
                None => *j == i,
            };
            let (f, l) = (0..part.particles.len())
                .filter(inside)
                .fold((0.0, 0.0), |(f, l), j| {
                    (f + normal_force[j], l + part.length[j])
                });
            f / l
        })
        .collect()
}

/// A probe's samples.
#[derive(Serialize, serde::Deserialize, Clone, Debug)]
pub struct ProbeResult {
    /// Probe name.
    pub name: String,
    /// Quantity.
    pub quantity: Quantity,
    /// Sample x (points outside the lattice are left out).
    pub x: Vec<f64>,
    /// Sample y.
    pub y: Vec<f64>,
    /// Computed values.
    pub value: Vec<f64>,
    /// Closed-form values (null where there is none).
    pub reference: Vec<Option<f64>>,
    /// `sqrt(sum (value - reference)^2 / sum reference^2)` over the samples with a reference.
    pub rel_l2_error: Option<f64>,
}

/// Samples `probe` on the whole lattice; `forces` are the nodal loads per particle block
/// (for tractions).
pub fn sample(
    scene: &Scene,
    model: &Model,
    dofs: &[f64],
    fields: &Fields,
    locator: &Locator,
    probe: &Probe,
    forces: &[f64],
) -> ProbeResult {
    match &probe.shape {
        ProbeShape::Part(part) => {
            let f = normal_forces(&scene.lattice, model, dofs, forces, part, Some);
            part_result(probe, part, &f)
        }
        _ => {
            let all: Vec<usize> = (0..scene.lattice.triangles.len()).collect();
            let c = candidates(&scene.lattice, &all, model, dofs, fields, locator, probe);
            point_result(scene, probe, &best(&[c]))
        }
    }
}

/// One rank's answer to a sample point: how well its best triangle holds the point (its
/// smallest shape function there, `-inf` if none does), that triangle's original number,
/// and the value there.
pub type Candidate = [f64; 3];

/// This rank's candidates for the sample points of a point or line `probe`, from its
/// `lattice` (whose triangles are `original_triangle` in the whole lattice), its `dofs`
/// and `fields` (every local particle).
pub fn candidates(
    lattice: &Lattice,
    original_triangle: &[usize],
    model: &Model,
    dofs: &[f64],
    fields: &Fields,
    locator: &Locator,
    probe: &Probe,
) -> Vec<Candidate> {
    probe
        .shape
        .points()
        .into_iter()
        .map(|x| match locator.locate(lattice, x) {
            Some((t, fit)) => [
                fit,
                original_triangle[t] as f64,
                value_at(lattice, model, dofs, fields, probe.quantity, t, x),
            ],
            None => [f64::NEG_INFINITY, 0.0, f64::NAN],
        })
        .collect()
}

/// Per sample point, the value of the best of every rank's candidates (the one the whole
/// lattice's [`Locator`] would pick: best held, then lowest triangle), if any holds it.
pub fn best(candidates: &[Vec<Candidate>]) -> Vec<Option<f64>> {
    let points = candidates.first().map_or(0, |c| c.len());
    (0..points)
        .map(|i| {
            candidates
                .iter()
                .map(|c| c[i])
                .filter(|c| c[0] > f64::NEG_INFINITY)
                .reduce(|a, b| {
                    let better = b[0] > a[0] || (b[0] == a[0] && b[1] < a[1]);
                    if better {
                        b
                    } else {
                        a
                    }
                })
                .map(|c| c[2])
        })
        .collect()
}

/// A point or line probe's result from the `values` at its sample points (none: outside
/// the lattice, left out).
pub fn point_result(scene: &Scene, probe: &Probe, values: &[Option<f64>]) -> ProbeResult {
    let mut r = empty_result(probe);
    for (x, v) in probe.shape.points().into_iter().zip(values) {
        let Some(v) = *v else {
            continue;
        };
        r.x.push(x[0]);
        r.y.push(x[1]);
        r.value.push(v);
        r.reference.push(
            probe
                .reference
                .as_ref()
                .and_then(|c| c.value(probe.quantity, x, &scene.material)),
        );
    }
    r.rel_l2_error = rel_l2(&r.value, &r.reference);
    r
}

/// A traction probe's result from the normal forces at its particles.
pub fn part_result(probe: &Probe, part: &PartProbe, normal_force: &[f64]) -> ProbeResult {
    let mut r = empty_result(probe);
    r.value = window(part, normal_force);
    for (x, n) in part.at.iter().zip(&part.normal) {
        r.x.push(x[0]);
        r.y.push(x[1]);
        let t = probe.reference.as_ref().and_then(|c| c.traction(*x, *n));
        r.reference.push(
            t.map(|t| t[0] * n[0] + t[1] * n[1])
                .filter(|v| v.is_finite()),
        );
    }
    r.rel_l2_error = rel_l2(&r.value, &r.reference);
    r
}

fn empty_result(probe: &Probe) -> ProbeResult {
    ProbeResult {
        name: probe.name.clone(),
        quantity: probe.quantity,
        x: vec![],
        y: vec![],
        value: vec![],
        reference: vec![],
        rel_l2_error: None,
    }
}

/// `sqrt(sum (value - reference)^2 / sum reference^2)` over the samples with a reference,
/// the terms scaled by the power of two that brings the largest reference near 1 (exact:
/// displacements of 1e-160 gave squares that underflowed, and an error of 0).
fn rel_l2(value: &[f64], reference: &[Option<f64>]) -> Option<f64> {
    let largest = reference
        .iter()
        .flatten()
        .fold(0.0f64, |m, r| m.max(r.abs()));
    let [f, g] = l2_scale(largest);
    let (mut num, mut den) = (0.0, 0.0);
    for (v, rf) in value.iter().zip(reference) {
        if let Some(rf) = rf {
            num += ((v * f * g) - (rf * f * g)).powi(2);
            den += (rf * f * g).powi(2);
        }
    }
    (den > 0.0).then(|| (num / den).sqrt())
}

/// The probe as CSV: `x,y,value,reference`.
pub fn csv(r: &ProbeResult) -> String {
    let mut s = String::from("x,y,value,reference\n");
    for i in 0..r.x.len() {
        let rf = r.reference[i].map(|v| format!("{v:e}")).unwrap_or_default();
        s += &format!("{:e},{:e},{:e},{}\n", r.x[i], r.y[i], r.value[i], rf);
    }
    s
}

/// Relative L2 displacement error over the body against `exact`:
/// `sqrt(int |u_h - u|^2 / int |u|^2)`, 3-point rule per triangle, `u_h` the method's field.
pub fn body_l2_error(
    lattice: &Lattice,
    model: &Model,
    dofs: &[f64],
    exact: &ClosedForm,
) -> Option<f64> {
    let all = 0..lattice.triangles.len();
    let scale = l2_scale(l2_magnitude(lattice, model, exact, all.clone()));
    l2_error_of(l2_sums(lattice, model, dofs, exact, all, scale))
}

/// The three points of each triangle's quadrature rule.
const QUADRATURE: [[f64; 3]; 3] = [
    [2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0],
    [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
    [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0],
];

/// The largest displacement component of `exact` at the quadrature points of
/// `triangles`: a maximum, which ranks combine exactly, for [`l2_scale`].
pub fn l2_magnitude(
    lattice: &Lattice,
    model: &Model,
    exact: &ClosedForm,
    triangles: impl IntoIterator<Item = usize>,
) -> f64 {
    let mut largest = 0.0f64;
    for t in triangles {
        let tri = lattice.triangle(t);
        for w in QUADRATURE {
            if let Some(u) = exact.displacement(tri.at(w), &model.material) {
                largest = largest.max(u[0].abs()).max(u[1].abs());
            }
        }
    }
    largest
}

/// The power of two [`l2_sums`] scales displacements by, from their largest magnitude
/// ([`l2_magnitude`] over every rank): it brings them near 1, so that their squares
/// neither under- nor overflow (displacements of 1e-160 gave errors of 0).
pub fn l2_scale(magnitude: f64) -> [f64; 2] {
    pow2::factors(pow2::exponent_to_unit(magnitude, 0))
}

/// [`body_l2_error`] from the sums of [`l2_sums`] (over every triangle).
pub fn l2_error_of([num, den, missing]: [f64; 3]) -> Option<f64> {
    (missing == 0.0 && den > 0.0).then(|| (num / den).sqrt())
}

/// The integrals `[int |u_h - u|^2, int |u|^2, points without a closed-form value]` of
/// [`body_l2_error`] over `triangles`, displacements times the product of the two
/// factors of [`l2_scale`]: sums that add over any split of the triangles.
pub fn l2_sums(
    lattice: &Lattice,
    model: &Model,
    dofs: &[f64],
    exact: &ClosedForm,
    triangles: impl IntoIterator<Item = usize>,
    [f, g]: [f64; 2],
) -> [f64; 3] {
    let bs = model.method.dofs_per_particle();
    let (mut num, mut den, mut missing) = (0.0, 0.0, 0.0);
    for t in triangles {
        let (verts, tri) = (lattice.triangles[t], lattice.triangle(t));
        let local: Vec<f64> = verts
            .iter()
            .flat_map(|&p| dofs[p * bs..(p + 1) * bs].iter().copied())
            .collect();
        for w in QUADRATURE {
            let x = tri.at(w);
            let Some(u) = exact.displacement(x, &model.material) else {
                missing += 1.0;
                continue;
            };
            let u = u.map(|c| c * f * g);
            let uh = model.displacement_at(&tri, &local, x).map(|c| c * f * g);
            num += tri.area / 3.0 * ((uh[0] - u[0]).powi(2) + (uh[1] - u[1]).powi(2));
            den += tri.area / 3.0 * (u[0] * u[0] + u[1] * u[1]);
        }
    }
    [num, den, missing]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields;
    use crate::lattice::regular;
    use crate::methods::hlsm::{Layout, SubSprings};
    use crate::methods::material::{Material, Plane};
    use crate::methods::Method;
    use crate::scenes::closed_forms::Form;
    use crate::scenes::ProbeShape;

    #[test]
    fn errors_of_tiny_fields_are_those_of_the_same_fields_at_unit_scale() {
        // Squares of 1e-160 underflowed: the error read 0, or no error was given.
        let value = [1.0, 2.1, 2.9];
        let reference = [Some(1.0), Some(2.0), Some(3.0)];
        let unit = rel_l2(&value, &reference).unwrap();
        for scale in [1e-160, 1e-300, 1e150] {
            let v = value.map(|x| x * scale);
            let r = reference.map(|x| x.map(|x| x * scale));
            let e = rel_l2(&v, &r).unwrap();
            assert!(
                (e / unit - 1.0).abs() < 1e-12,
                "{scale:e}: {e} against {unit}"
            );
        }
        // The body's error: a linear field against a uniaxial tension, at unit scale
        // and with the load (and the field) times 1e-170.
        let l = regular::rectangle(4.0, 2.0, 0.5).unwrap();
        let mat = Material {
            e: 1.0,
            nu: 0.25,
            plane: Plane::Stress,
        };
        let m = Model::new(Method::Fem, mat, l.alpha2d());
        let error = |p: f64| {
            let exact = ClosedForm::from(Form::UniaxialTension { p });
            let dofs: Vec<f64> = l
                .points
                .iter()
                .flat_map(|x| [1.1 * p * x[0], -0.25 * p * x[1]])
                .collect();
            body_l2_error(&l, &m, &dofs, &exact).unwrap()
        };
        let (unit, tiny) = (error(1.0), error(1e-170));
        assert!(
            unit > 0.01 && (tiny / unit - 1.0).abs() < 1e-12,
            "{tiny} against {unit}"
        );
    }

    #[test]
    fn a_linear_field_is_sampled_exactly_and_its_error_is_zero() {
        let lattice = regular::rectangle(10.0, 4.0, 1.0).unwrap();
        let mat = Material {
            e: 2.0,
            nu: 0.25,
            plane: Plane::Stress,
        };
        let scene = Scene::new("t", lattice, mat);
        let exact = ClosedForm::from(Form::Cantilever {
            length: 10.0,
            height: 4.0,
            force_y: 0.0,
        });
        for method in [
            Method::Fem,
            Method::Hlsm(SubSprings {
                layout: Layout::D,
                count: 2,
            }),
        ] {
            let bs = method.dofs_per_particle();
            let model = Model::new(method, mat, scene.lattice.alpha2d());
            let mut dofs = vec![0.0; scene.lattice.points.len() * bs];
            for (p, x) in scene.lattice.points.iter().enumerate() {
                dofs[p * bs] = 0.01 * x[0] - 0.02 * x[1];
                dofs[p * bs + 1] = 0.03 * x[0];
            }
            let f = fields::recover(&scene.lattice, &model, &dofs, scene.recovery);
            let loc = Locator::new(&scene.lattice, scene.lattice.mean_bond_length());
            let probe = Probe {
                name: "p".into(),
                quantity: Quantity::Ux,
                shape: ProbeShape::Line {
                    from: [0.0, 0.3],
                    to: [10.0, 3.7],
                    samples: 17,
                },
                reference: None,
            };
            let r = sample(&scene, &model, &dofs, &f, &loc, &probe, &[]);
            assert_eq!(r.x.len(), 17);
            for i in 0..17 {
                assert!((r.value[i] - (0.01 * r.x[i] - 0.02 * r.y[i])).abs() < 1e-14);
            }
            let exy = Probe {
                quantity: Quantity::Exy,
                ..probe.clone()
            };
            let r = sample(&scene, &model, &dofs, &f, &loc, &exy, &[]);
            assert!(r.value.iter().all(|v| (v - 0.005).abs() < 1e-14));
            // Outside the lattice: left out.
            let out = Probe {
                shape: ProbeShape::Point([20.0, 1.0]),
                ..probe
            };
            assert!(sample(&scene, &model, &dofs, &f, &loc, &out, &[])
                .x
                .is_empty());
            // Zero load: zero exact field, no relative error defined.
            assert!(body_l2_error(&scene.lattice, &model, &dofs, &exact).is_none());
        }
    }

    #[test]
    fn the_quadrature_integrates_quadratics_exactly() {
        // Mean over a triangle of l_i l_j (barycentric): 1/6 for i = j, 1/12 otherwise.
        for i in 0..3 {
            for j in 0..3 {
                let mean: f64 = QUADRATURE.iter().map(|w| w[i] * w[j]).sum::<f64>() / 3.0;
                let exact = if i == j { 1.0 / 6.0 } else { 1.0 / 12.0 };
                assert!((mean - exact).abs() < 1e-15, "{i} {j}: {mean}");
            }
        }
    }

    #[test]
    fn a_window_averages_the_particles_within_half_its_length() {
        // Four particles 1 apart on x = 0, standing for 0.5, 1, 1, 0.5 of the boundary.
        let points = [[0.0, 3.0], [0.0, 2.0], [0.0, 1.0], [0.0, 0.0]];
        let part = PartProbe::new(&points, &[[0, 1], [1, 2], [2, 3]], Some(2.0));
        assert_eq!(part.length, vec![0.5, 1.0, 1.0, 0.5]);
        let force = [1.0, 2.0, 4.0, 8.0];
        // Within 1 of each: (1 + 2) / 1.5, (1 + 2 + 4) / 2.5, (2 + 4 + 8) / 2.5, 12 / 1.5.
        assert_eq!(window(&part, &force), vec![2.0, 2.8, 5.6, 8.0]);
        let each = PartProbe {
            window: None,
            ..part
        };
        assert_eq!(window(&each, &force), vec![2.0, 2.0, 4.0, 16.0]);
    }

    #[test]
    fn a_normal_reaction_is_the_internal_force_less_the_load() {
        // R = K u - f at the supported particles, from K assembled here triangle by
        // triangle, against the probe's.
        let l = regular::rectangle(2.0, 1.0, 1.0).unwrap();
        let mat = Material {
            e: 3.0,
            nu: 0.2,
            plane: Plane::Stress,
        };
        let m = Model::new(Method::Fem, mat, l.alpha2d());
        let n = l.points.len();
        let dofs: Vec<f64> = (0..2 * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let forces: Vec<f64> = (0..2 * n).map(|i| 0.1 * i as f64 - 0.5).collect();
        let mut ku = vec![0.0; 2 * n];
        for (t, tri) in l.triangles.iter().enumerate() {
            let k = m.triangle_matrix(&l.triangle(t), [true; 3]);
            for (a, &p) in tri.iter().enumerate() {
                for (b, &q) in tri.iter().enumerate() {
                    for (c, d) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        ku[2 * p + c] += k[(2 * a + c, 2 * b + d)] * dofs[2 * q + d];
                    }
                }
            }
        }
        let left: Vec<usize> = (0..n).filter(|&p| l.points[p][0] == 0.0).collect();
        assert!(left.len() >= 2);
        let mut at: Vec<Point> = left.iter().map(|&p| l.points[p]).collect();
        at.sort_by(|a, b| b[1].total_cmp(&a[1]));
        let order: Vec<usize> = at
            .iter()
            .map(|x| left.iter().copied().find(|&p| l.points[p] == *x).unwrap())
            .collect();
        let edges: Vec<[usize; 2]> = (1..order.len()).map(|i| [order[i - 1], order[i]]).collect();
        let part = PartProbe::new(&l.points, &edges, None);
        assert_eq!(part.particles, order);
        assert!(part.normal.iter().all(|n| (n[0] + 1.0).abs() < 1e-12));
        let got = normal_forces(&l, &m, &dofs, &forces, &part, Some);
        for (i, &p) in order.iter().enumerate() {
            let nrm = part.normal[i];
            let r = [ku[2 * p] - forces[2 * p], ku[2 * p + 1] - forces[2 * p + 1]];
            let want = r[0] * nrm[0] + r[1] * nrm[1];
            assert!(
                (got[i] - want).abs() < 1e-12,
                "{p}: {} against {want}",
                got[i]
            );
        }
    }
}
