use super::*;
use crate::lattice::{regular, Lattice};
use crate::methods::calibration::{Calibration, FitCounts};
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::material::{Material, Plane};
use crate::methods::{Dof, Method};
use crate::scenes::Fixed;

const STRAIN: [f64; 3] = [1e-3, -4e-4, 2.5e-4]; // exx, eyy, exy (tensor)

fn linear_field(p: [f64; 2]) -> [f64; 2] {
    let [exx, eyy, exy] = STRAIN;
    [exx * p[0] + exy * p[1], exy * p[0] + eyy * p[1]]
}

/// A regular lattice with interior particles moved by a deterministic jitter.
fn jittered(amplitude: f64) -> Lattice {
    let mut l = regular::rectangle(4.0, 3.0, 0.5).unwrap();
    let boundary: std::collections::HashSet<usize> =
        l.boundary_edges().into_iter().flatten().collect();
    for (i, p) in l.points.iter_mut().enumerate() {
        if !boundary.contains(&i) {
            let s = (i as f64 * 12.9898).sin() * 43758.5453;
            let r = (i as f64 * 78.233).sin() * 12345.678;
            p[0] += amplitude * (s - s.floor() - 0.5);
            p[1] += amplitude * (r - r.floor() - 0.5);
        }
    }
    for t in 0..l.triangles.len() {
        assert!(l.triangle(t).area > 0.0);
    }
    l
}

/// A hexagon of equilateral triangles of radius `rings` around the origin.
fn hexagon(rings: i32) -> Lattice {
    let mut l = Lattice::default();
    let mut index = std::collections::HashMap::new();
    for j in -rings..=rings {
        for i in -rings..=rings {
            if (i + j).abs() <= rings {
                index.insert((i, j), l.points.len());
                l.points
                    .push([i as f64 + 0.5 * j as f64, 0.75f64.sqrt() * j as f64]);
            }
        }
    }
    for (&(i, j), &a) in &index {
        for tri in [[(i + 1, j), (i, j + 1)], [(i, j + 1), (i - 1, j + 1)]] {
            if let (Some(&b), Some(&c)) = (index.get(&tri[0]), index.get(&tri[1])) {
                l.triangles.push([a, b, c]);
            }
        }
    }
    l.triangles.sort_unstable();
    l
}

/// Nodal displacement error of a uniform-strain patch test, relative to the field's size.
fn patch_error(l: &Lattice, method: Method) -> f64 {
    patch_error_with(l, method, Calibration::Lattice)
}

fn patch_error_with(l: &Lattice, method: Method, calibration: Calibration) -> f64 {
    let m = Model::new(
        method,
        Material {
            e: 3.0,
            nu: 0.2,
            plane: Plane::Stress,
        },
        l.alpha2d(),
    )
    .calibrated(calibration);
    let bs = method.dofs_per_particle();
    let k = stiffness(l, &m);
    let boundary: std::collections::HashSet<usize> =
        l.boundary_edges().into_iter().flatten().collect();
    let mut prescribed = Vec::new();
    for &p in &boundary {
        let u = linear_field(l.points[p]);
        prescribed.push((p * bs, u[0]));
        prescribed.push((p * bs + 1, u[1]));
    }
    if bs == 4 {
        // Equal strain DOFs along the boundary keep the enriched field linear on its
        // edges; otherwise the free edge bubbles do work against the uniform stress and
        // the linear field is no longer the energy minimiser, even in the continuum.
        for &p in &boundary {
            prescribed.push((p * bs + 2, 0.0));
            prescribed.push((p * bs + 3, 0.0));
        }
    }
    let u = solve(&k, &DVector::zeros(k.nrows()), &prescribed).expect("nonsingular");
    let (mut err, mut size) = (0.0f64, 0.0f64);
    for (p, x) in l.points.iter().enumerate() {
        let exact = linear_field(*x);
        err = err
            .max((u[p * bs] - exact[0]).abs())
            .max((u[p * bs + 1] - exact[1]).abs());
        size = size.max(exact[0].abs()).max(exact[1].abs());
    }
    err / size
}

fn hlsm(layout: Layout) -> Method {
    Method::Hlsm(SubSprings { layout, count: 2 })
}

#[test]
fn fem_passes_the_patch_test_on_an_irregular_patch() {
    assert!(patch_error(&jittered(0.2), Method::Fem) < 1e-12);
}

#[test]
fn lattice_models_pass_the_patch_test_only_on_equilateral_lattices() {
    let hex = hexagon(3);
    assert!(patch_error(&hex, Method::Lsm) < 1e-12);
    assert!(patch_error(&hex, hlsm(Layout::D)) < 1e-12);
    // docs/formulation.md, trap 3: a measured property on a disturbed lattice, not a bug.
    let rough = jittered(0.2);
    let lsm = patch_error(&rough, Method::Lsm);
    let hl = patch_error(&rough, hlsm(Layout::D));
    assert!(lsm > 1e-3 && lsm < 0.2, "lsm patch error {lsm}");
    assert!(hl > 1e-3 && hl < 0.2, "hlsm patch error {hl}");
}

#[test]
fn hlsm_has_two_dependence_null_vectors_that_one_pin_removes() {
    let l = jittered(0.1);
    let m = Model::new(
        hlsm(Layout::D),
        Material {
            e: 1.0,
            nu: 0.25,
            plane: Plane::Strain,
        },
        l.alpha2d(),
    );
    let k = stiffness(&l, &m);
    assert_eq!(zero_eigenvalues(&k), 3 + 2);
    let supports = [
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
    let far = l.points.len() - 1;
    let mut fixed: Vec<usize> = supports
        .iter()
        .map(|f| 4 * f.particle + f.component.index())
        .collect();
    fixed.push(4 * far + 1);
    let reduce = |fixed: &[usize]| {
        let free: Vec<usize> = (0..k.nrows()).filter(|d| !fixed.contains(d)).collect();
        DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])])
    };
    // Supports alone leave the two dependence vectors.
    assert_eq!(zero_eigenvalues(&reduce(&fixed)), 2);
    // Pinning exx, eyy at one particle removes them: positive definite.
    fixed.extend([2, 3]);
    let ev = eigenvalues(&reduce(&fixed));
    assert!(ev[0] > 1e-12 * ev[ev.len() - 1], "smallest {}", ev[0]);
}

#[test]
fn neighbours_suppress_the_single_triangle_spurious_modes_of_layouts_a_and_c() {
    // Measured: on this connected lattice every layout has exactly the 3 rigid and 2
    // dependence modes; the spurious modes of one triangle (6 zero eigenvalues with a, c)
    // are held by the neighbouring triangles.
    let l = jittered(0.1);
    for layout in [Layout::A, Layout::B, Layout::C, Layout::D] {
        let m = Model::new(
            hlsm(layout),
            Material {
                e: 1.0,
                nu: 0.2,
                plane: Plane::Stress,
            },
            l.alpha2d(),
        );
        assert_eq!(zero_eigenvalues(&stiffness(&l, &m)), 5, "{layout:?}");
    }
}

#[test]
fn patch_test_with_springs_fitted_per_triangle() {
    let rough = jittered(0.2);
    let d_t = Material {
        e: 3.0,
        nu: 0.2,
        plane: Plane::Stress,
    }
    .d_matrix_tensor_shear();
    let fits = FitCounts::of((0..rough.triangles.len()).map(|t| rough.triangle(t)), &d_t);
    let err = |m, c| patch_error_with(&rough, m, c);
    let (lsm_l, lsm_t) = (
        err(Method::Lsm, Calibration::Lattice),
        err(Method::Lsm, Calibration::Triangle),
    );
    let (hl_l, hl_t) = (
        err(hlsm(Layout::D), Calibration::Lattice),
        err(hlsm(Layout::D), Calibration::Triangle),
    );
    crate::say!(
        "fits {fits:?}; patch errors lsm {lsm_l:.3e} -> {lsm_t:.3e}, hlsm {hl_l:.3e} -> {hl_t:.3e}"
    );
    // The least-squares triangles are corner half cells whose particles are all
    // prescribed: lsm with fitted springs is fem on every triangle that matters.
    assert!(fits.least_squares > 0 && fits.exact > 30 * fits.least_squares);
    assert!(lsm_l > 1e-3 && lsm_t < 1e-12, "{lsm_l} {lsm_t}");
    // hlsm's linear block becomes the CST's, but the enrichment couples to it through
    // the same (now partly negative) springs at the sub-spring points, which the fit
    // does not constrain: the free strain DOFs still pull the nodes off the linear field.
    assert!(hl_t > 1e-2, "hlsm with fitted springs: {hl_t}");
}
