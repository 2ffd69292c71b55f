use super::hlsm::{Layout, SubSprings};
use super::material::{Material, Plane};
use super::triangle::{Kinematics, Triangle};
use super::*;
use nalgebra::DMatrix;

const LAYOUTS: [Layout; 4] = [Layout::A, Layout::B, Layout::C, Layout::D];

fn irregular() -> Triangle {
    Triangle::new([[0.1, 0.0], [1.3, 0.2], [0.4, 0.9]])
}

fn equilateral(size: f64, angle: f64, origin: [f64; 2]) -> Triangle {
    let p = |a: f64| {
        [
            origin[0] + size * (angle + a).cos(),
            origin[1] + size * (angle + a).sin(),
        ]
    };
    Triangle::new([origin, p(0.0), p(std::f64::consts::FRAC_PI_3)])
}

/// alpha2D of an equilateral lattice: three pieces of length l per triangle of area A.
fn alpha_of(t: &Triangle) -> f64 {
    (0..3).map(|e| t.edge_vector(e).norm_squared()).sum::<f64>() / t.area
}

fn zero_eigenvalues(k: &DMatrix<f64>) -> usize {
    let ev = k.clone().symmetric_eigen().eigenvalues;
    let max = ev.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    ev.iter().filter(|v| v.abs() < 1e-10 * max).count()
}

fn model(method: Method, nu: f64, plane: Plane, alpha: f64) -> Model {
    Model::new(method, Material { e: 2.5, nu, plane }, alpha)
}

fn hlsm(layout: Layout) -> Method {
    Method::Hlsm(SubSprings { layout, count: 2 })
}

#[test]
fn every_triangle_matrix_is_symmetric() {
    let t = irregular();
    for m in [Method::Fem, Method::Lsm, hlsm(Layout::A), hlsm(Layout::D)] {
        let k = model(m, 0.2, Plane::Stress, 3.0).triangle_matrix(&t, [true; 3]);
        assert!((&k - k.transpose()).norm() < 1e-13 * k.norm(), "{m:?}");
    }
}

#[test]
fn zero_energy_modes_per_triangle() {
    let t = irregular();
    let count =
        |m| zero_eigenvalues(&model(m, 0.2, Plane::Stress, 3.0).triangle_matrix(&t, [true; 3]));
    assert_eq!(count(Method::Fem), 3);
    assert_eq!(count(Method::Lsm), 3);
    // 3 rigid modes + 2 linear-dependence vectors (docs/formulation.md, trap 1).
    assert_eq!(count(hlsm(Layout::B)), 5);
    assert_eq!(count(hlsm(Layout::D)), 5);
    // Coinciding sub springs (trap 2): one spurious mode each, measured and pinned.
    assert_eq!(count(hlsm(Layout::A)), 6);
    assert_eq!(count(hlsm(Layout::C)), 6);
}

#[test]
fn more_sub_springs_do_not_cure_coinciding_layouts() {
    let t = irregular();
    for n in [1, 2, 3] {
        let m = Method::Hlsm(SubSprings {
            layout: Layout::C,
            count: n,
        });
        let k = model(m, 0.2, Plane::Stress, 3.0).triangle_matrix(&t, [true; 3]);
        assert_eq!(zero_eigenvalues(&k), 6, "N = {n}");
    }
    let count = |layout, n| {
        let m = Method::Hlsm(SubSprings { layout, count: n });
        zero_eigenvalues(&model(m, 0.2, Plane::Stress, 3.0).triangle_matrix(&t, [true; 3]))
    };
    // Spread sub springs need two of them; one sub spring per piece always coincides.
    assert_eq!(count(Layout::D, 3), 5);
    assert_eq!(count(Layout::B, 3), 5);
    assert_eq!(count(Layout::D, 1), 6);
    assert_eq!(count(Layout::B, 1), 6);
}

#[test]
fn lsm_equals_fem_on_equilateral_triangles() {
    for plane in [Plane::Stress, Plane::Strain] {
        for nu in [0.0, 0.2, 0.24] {
            for angle in [0.0, 0.37, 1.1] {
                let t = equilateral(1.7, angle, [0.3, -2.0]);
                let a = alpha_of(&t);
                let kf = model(Method::Fem, nu, plane, a).triangle_matrix(&t, [true; 3]);
                let kl = model(Method::Lsm, nu, plane, a).triangle_matrix(&t, [true; 3]);
                assert!(
                    (&kf - &kl).norm() < 1e-12 * kf.norm(),
                    "{plane:?} nu={nu} angle={angle}"
                );
            }
        }
    }
}

#[test]
fn lsm_differs_from_fem_off_the_equilateral_lattice() {
    let t = irregular();
    let a = alpha_of(&t);
    let kf = model(Method::Fem, 0.2, Plane::Stress, a).triangle_matrix(&t, [true; 3]);
    let kl = model(Method::Lsm, 0.2, Plane::Stress, a).triangle_matrix(&t, [true; 3]);
    assert!((&kf - &kl).norm() > 1e-3 * kf.norm());
}

#[test]
fn springs_reproduce_the_continuum_matrix_on_a_regular_lattice() {
    // Energy density of a uniform strain: (1/A) sum_pieces (T s)^T diag(kn, ks) (T s).
    for plane in [Plane::Stress, Plane::Strain] {
        for nu in [-0.2, 0.1, 0.3, 0.45] {
            let t = equilateral(0.8, 0.4, [1.0, 1.0]);
            let m = model(Method::Lsm, nu, plane, alpha_of(&t));
            let k = nalgebra::Matrix2::new(m.springs.kn, 0.0, 0.0, m.springs.ks);
            let mut c = nalgebra::Matrix3::zeros();
            for e in 0..3 {
                c += t.t(e).transpose() * k * t.t(e) / t.area;
            }
            let d = m.material.d_matrix_tensor_shear();
            assert!((c - d).norm() < 1e-12 * d.norm(), "{plane:?} nu={nu}");
        }
    }
}

#[test]
fn hlsm_displacement_block_is_the_linear_piece() {
    let t = irregular();
    for layout in LAYOUTS {
        for n in [1, 2, 5] {
            let m = model(
                Method::Hlsm(SubSprings { layout, count: n }),
                0.2,
                Plane::Strain,
                3.0,
            );
            let k = hlsm::piece_matrix(&t, 1, m.springs, SubSprings { layout, count: n });
            let kl = lsm::piece_matrix(&t, 1, m.springs);
            for a in 0..3 {
                for b in 0..3 {
                    for (ca, cb) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        let (x, y) = (k[(4 * a + ca, 4 * b + cb)], kl[(2 * a + ca, 2 * b + cb)]);
                        assert!((x - y).abs() < 1e-12 * kl.norm());
                    }
                }
            }
        }
    }
}

#[test]
fn hlsm_uniform_general_dofs_carry_no_energy() {
    let t = irregular();
    let k = model(hlsm(Layout::D), 0.2, Plane::Stress, 3.0).triangle_matrix(&t, [true; 3]);
    for c in [2, 3] {
        let mut v = nalgebra::DVector::zeros(12);
        for p in 0..3 {
            v[4 * p + c] = 1.0;
        }
        assert!((&k * &v).norm() < 1e-12 * k.norm());
    }
    // A single non-uniform general DOF does carry energy.
    let mut v = nalgebra::DVector::zeros(12);
    v[2] = 1.0;
    assert!(v.dot(&(&k * &v)) > 1e-6 * k.norm());
}

#[test]
fn hlsm_strain_is_the_enriched_field_strain() {
    // The particle strain DOFs add Bhat(x) uhat; at a vertex with only its own exx set,
    // N_i = 1 there and the strain equals that DOF (Bhat_i row 1 = N_i + N_i,x (x - x_i)).
    let t = irregular();
    let m = model(hlsm(Layout::D), 0.2, Plane::Stress, 3.0);
    let mut dofs = [0.0; 12];
    dofs[2] = 0.01;
    let s = m.strain_at(&t, &dofs, t.p[0]);
    assert!((s[0] - 0.01).abs() < 1e-15 && s[1].abs() < 1e-15);
}

#[test]
fn stress_uses_engineering_shear() {
    let m = model(Method::Fem, 0.25, Plane::Stress, 3.0);
    let s = m.stress([0.0, 0.0, 0.001]);
    // sxy = G gamma = E / (2 (1 + nu)) * 2 exy
    assert!((s[2] - 2.5 / 2.5 * 0.002).abs() < 1e-15);
    assert!(s[0].abs() < 1e-18);
}

#[test]
fn sub_spring_weights_follow_table_1() {
    let s = SubSprings {
        layout: Layout::D,
        count: 2,
    };
    assert_eq!(s.weights(0), [0.55, 0.3, 0.15]);
    assert_eq!(s.weights(1), [0.3, 0.55, 0.15]);
    let s3 = SubSprings {
        layout: Layout::B,
        count: 3,
    };
    assert_eq!(s3.weights(1), [0.5, 0.5, 0.0]);
    // One sub spring sits halfway between I and II.
    let s1 = SubSprings {
        layout: Layout::D,
        count: 1,
    };
    let w = s1.weights(0);
    assert!(
        [0.425, 0.425, 0.15]
            .iter()
            .zip(w)
            .all(|(a, b)| (a - b).abs() < 1e-15),
        "{w:?}"
    );
}

#[test]
fn hlsm_displacement_adds_the_enrichment_and_vanishes_for_uniform_strain_dofs() {
    let t = irregular();
    let m = model(hlsm(Layout::D), 0.2, Plane::Stress, 3.0);
    let x = t.at([0.2, 0.5, 0.3]);
    // Only exx at vertex 1: u = N_1 (x - x_1) exx_1.
    let mut dofs = [0.0; 12];
    dofs[4 + 2] = 0.5;
    let n = t.shape(x);
    let u = m.displacement_at(&t, &dofs, x);
    assert!((u[0] - n[1] * (x[0] - t.p[1][0]) * 0.5).abs() < 1e-15 && u[1] == 0.0);
    // The same exx at every vertex moves nothing (docs/formulation.md, trap 1).
    for v in 0..3 {
        dofs[4 * v + 2] = 0.5;
        dofs[4 * v + 3] = -0.2;
    }
    let u = m.displacement_at(&t, &dofs, x);
    assert!(u[0].abs() < 1e-15 && u[1].abs() < 1e-15);
    // P1 for the linear methods.
    let lin = model(Method::Lsm, 0.2, Plane::Stress, 3.0);
    let d2 = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let u = lin.displacement_at(&t, &d2, x);
    assert!((u[0] - (0.2 + 3.0 * 0.5 + 5.0 * 0.3)).abs() < 1e-14);
}

#[test]
fn piece_elongation_is_the_bond_stretch_of_a_uniform_strain() {
    // u = eps x: a bond of length l along n stretches by l n.eps.n, for every method.
    let t = irregular();
    let eps = [0.02, -0.01, 0.005];
    for method in [Method::Fem, Method::Lsm, hlsm(Layout::D)] {
        let m = model(method, 0.2, Plane::Stress, 3.0);
        let bs = method.dofs_per_particle();
        let mut dofs = vec![0.0; 3 * bs];
        for v in 0..3 {
            let [x, y] = t.p[v];
            dofs[bs * v] = eps[0] * x + eps[2] * y;
            dofs[bs * v + 1] = eps[2] * x + eps[1] * y;
        }
        for e in 0..3 {
            let d = t.edge_vector(e);
            let l = d.norm();
            let (nx, ny) = (d[0] / l, d[1] / l);
            let expect = l * (eps[0] * nx * nx + eps[1] * ny * ny + 2.0 * eps[2] * nx * ny);
            let got = m.piece_elongation(&t, e, &dofs);
            assert!(
                (got - expect).abs() < 1e-14,
                "{method:?} edge {e}: {got} vs {expect}"
            );
        }
    }
    // hlsm: the largest over the sub springs, which see the enrichment's strain.
    let m = model(hlsm(Layout::D), 0.2, Plane::Stress, 3.0);
    let mut dofs = [0.0; 12];
    dofs[2] = 0.3;
    let subs = SubSprings {
        layout: Layout::D,
        count: 2,
    };
    let t0 = t.t(0);
    let each: Vec<f64> = subs
        .points(&t, 0)
        .map(|x| {
            let e = m.strain_at(&t, &dofs, x);
            t0[(0, 0)] * e[0] + t0[(0, 1)] * e[1] + t0[(0, 2)] * e[2]
        })
        .collect();
    assert!(
        (each[0] - each[1]).abs() > 1e-6,
        "the two sub springs differ"
    );
    assert_eq!(m.piece_elongation(&t, 0, &dofs), each[0].max(each[1]));
}

#[test]
fn max_principal_of_known_stresses() {
    assert_eq!(max_principal([3.0, 1.0, 0.0]), 3.0);
    assert_eq!(max_principal([-1.0, 2.0, 0.0]), 2.0);
    // Pure shear tau: principal values +-tau.
    assert!((max_principal([0.0, 0.0, 1.5]) - 1.5).abs() < 1e-15);
    // sxx = 1, syy = 0, sxy = 1: 1/2 + sqrt(1/4 + 1).
    assert!((max_principal([1.0, 0.0, 1.0]) - (0.5 + 1.25f64.sqrt())).abs() < 1e-15);
}

#[test]
fn lsm_calibrated_per_triangle_is_fem_on_every_triangle_that_fits() {
    use super::calibration::{fit, Calibration};
    // The triangles of a Delaunay lattice (structure a), all shapes, both planes.
    let source = crate::scenes::open("plate_hole").unwrap();
    let o = crate::scenes::file::Overrides {
        structure: Some(crate::lattice::generate::Structure::A),
        ..Default::default()
    };
    let scene = source.build(&o).unwrap();
    for (plane, nu) in [(Plane::Stress, 0.2), (Plane::Strain, 0.3)] {
        let mat = Material { e: 2.5, nu, plane };
        let lsm = Model::new(Method::Lsm, mat, 3.0).calibrated(Calibration::Triangle);
        let fem = Model::new(Method::Fem, mat, 3.0);
        let (mut exact, mut other) = (0, 0);
        for t in 0..scene.lattice.triangles.len() {
            let tri = scene.lattice.triangle(t);
            let f = fit(&tri, &mat.d_matrix_tensor_shear());
            let (kl, kf) = (
                lsm.triangle_matrix(&tri, [true; 3]),
                fem.triangle_matrix(&tri, [true; 3]),
            );
            let diff = (&kl - &kf).norm() / kf.norm();
            if f.exact {
                exact += 1;
                assert!(diff < 1e-12, "triangle {t}: {diff:e} {f:?}");
            } else {
                other += 1;
            }
        }
        crate::say!("{plane:?}: {exact} triangles fit exactly, {other} by least squares");
        assert!(exact > 100 && exact > 10 * other, "{exact} {other}");
    }
}
