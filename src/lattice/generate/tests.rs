use super::*;
use crate::geometry;
use crate::lattice::quality;

fn spec(structure: Structure, size: f64) -> LatticeSpec {
    LatticeSpec {
        angle: 0.0,
        structure,
        size,
        disturbance: 0.3,
        seed: 7,
    }
}

fn check_valid(domain: &Domain, l: &Lattice, required: &[Point]) {
    let tol = 1e-9 * domain.scale();
    for t in 0..l.triangles.len() {
        assert!(l.triangle(t).area > 0.0, "inverted triangle {t}");
    }
    for p in &l.points {
        assert!(domain.contains(*p, tol), "particle {p:?} outside the body");
    }
    for r in required {
        assert!(
            l.find_point(*r, tol).is_some(),
            "required point {r:?} is not a particle"
        );
    }
    let (_, bodies) = l.bodies();
    assert_eq!(bodies, 1);
}

fn domains(size: f64) -> Vec<Domain> {
    vec![
        geometry::rectangle([0.0, 0.0], 60.0, 6.0),
        geometry::plate_with_hole(100.0, 100.0, 10.0, size),
        geometry::quarter_disc(50.0, size),
        geometry::cracked_rectangle(100.0, 100.0, 20.0),
    ]
}

#[test]
fn every_structure_gives_a_valid_lattice_with_the_required_points() {
    let required = [[20.0, 0.0], [0.0, 6.0], [30.0, 6.0]];
    for d in domains(3.0) {
        let req: Vec<Point> = required
            .iter()
            .copied()
            .filter(|&p| d.contains(p, 1e-9))
            .collect();
        for s in [Structure::A, Structure::B, Structure::C, Structure::D] {
            let l = generate(&d, &spec(s, 3.0), &req).unwrap();
            check_valid(&d, &l, &req);
            // Straight-sided bodies are covered exactly.
            if d.holes.is_empty() && d.outer.parts.iter().all(|p| p != "arc") {
                assert!((l.area() - d.area()).abs() < 1e-9 * d.area(), "{s:?}");
            }
        }
    }
}

#[test]
fn structure_c_is_equilateral_away_from_the_boundary() {
    for d in domains(2.0).into_iter().skip(1) {
        let l = generate(&d, &spec(Structure::C, 2.0), &[]).unwrap();
        let mut interior = 0;
        for t in 0..l.triangles.len() {
            let tri = l.triangle(t);
            let c = tri.at([1.0 / 3.0; 3]);
            if d.distance_to_boundary(c) > 2.0 * 2.0 {
                interior += 1;
                let e: Vec<f64> = (0..3).map(|k| tri.edge_vector(k).norm()).collect();
                for len in e {
                    assert!(
                        (len - 2.0).abs() < 1e-9,
                        "edge {len} in an interior triangle"
                    );
                }
            }
        }
        assert!(interior > 50);
    }
}

#[test]
fn disturbed_lattices_stay_within_the_amplitude() {
    for d in domains(2.0) {
        for (base, moved) in [(Structure::A, Structure::B), (Structure::C, Structure::D)] {
            let a = generate(&d, &spec(base, 2.0), &[]).unwrap();
            let b = generate(&d, &spec(moved, 2.0), &[]).unwrap();
            assert_eq!(a.triangles, b.triangles);
            let max = a
                .points
                .iter()
                .zip(&b.points)
                .map(|(p, q)| dist(*p, *q))
                .fold(0.0, f64::max);
            assert!(max <= 0.3 * 2.0 + 1e-12, "moved {max}");
            assert!(max > 0.1 * 2.0, "barely moved: {max}");
            assert!(quality(&b).min_angle_deg >= 5.0 || quality(&a).min_angle_deg < 5.0);
        }
    }
}

#[test]
fn disturbance_is_deterministic_per_seed() {
    let d = geometry::quarter_disc(50.0, 2.0);
    let one = generate(&d, &spec(Structure::D, 2.0), &[]).unwrap();
    let two = generate(&d, &spec(Structure::D, 2.0), &[]).unwrap();
    assert_eq!(one.points, two.points);
    let other = generate(
        &d,
        &LatticeSpec {
            seed: 8,
            ..spec(Structure::D, 2.0)
        },
        &[],
    )
    .unwrap();
    assert_ne!(one.points, other.points);
}

#[test]
fn structure_a_has_a_minimum_angle_of_25_degrees() {
    for d in domains(2.5) {
        let l = generate(&d, &spec(Structure::A, 2.5), &[[20.0, 0.0]]).unwrap();
        let q = quality(&l);
        assert!(q.min_angle_deg >= 25.0, "min angle {}", q.min_angle_deg);
        let mean = l.mean_bond_length();
        assert!(mean > 0.6 * 2.5 && mean < 1.2 * 2.5, "mean bond {mean}");
    }
}

#[test]
fn rejects_sizes_larger_than_the_body() {
    let d = geometry::rectangle([0.0, 0.0], 60.0, 6.0);
    assert!(generate(&d, &spec(Structure::A, 7.0), &[])
        .unwrap_err()
        .contains("larger than the body"));
    assert!(generate(&d, &spec(Structure::A, 0.0), &[]).is_err());
}

#[test]
fn coordinates_the_triangulation_cannot_take_are_named_with_its_range() {
    let d = geometry::rectangle([0.0, 0.0], 1e-50, 1e-50);
    let e = generate(&d, &spec(Structure::A, 1e-51), &[]).unwrap_err();
    assert!(
        e.starts_with("cannot triangulate point [1e-51, 0]: a coordinate must be 0 or of magnitude 1.793662034335766e-43 to"),
        "{e}"
    );
    assert!(
        e.ends_with("give the body in another unit of length"),
        "{e}"
    );
}

#[test]
fn a_degenerate_triangle_is_refused_with_its_corners() {
    // Two holes 1e-3 apart at lattice size 0.5: a sliver between them.
    let d = geometry::polygon(
        vec![[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0]],
        None,
        vec![
            vec![[2.0, 1.0], [4.0, 1.0], [4.0, 3.0]],
            vec![[4.001, 1.0], [6.0, 1.0], [6.0, 3.0]],
        ],
    )
    .unwrap();
    let e = generate(&d, &spec(Structure::C, 0.5), &[]).unwrap_err();
    assert!(
        e.starts_with("the lattice has a degenerate triangle (minimum angle 0."),
        "{e}"
    );
    assert!(
        e.contains("with corners [4.001, 1], [4, 1], ") || e.contains("[4, 1], [4.001, 1]"),
        "{e}"
    );
    assert!(e.contains("finer than lattice size 0.5 resolves"), "{e}");
    // Turned rows: the corners are the body's, not the turned frame's.
    let turned = LatticeSpec {
        angle: 90.0,
        ..spec(Structure::C, 0.5)
    };
    let e = generate(&d, &turned, &[]).unwrap_err();
    assert!(e.contains("[4.001, 1]") || e.contains("[4, 1]"), "{e}");
}

#[test]
fn the_worst_triangle_is_the_one_with_the_smallest_angle() {
    let l = Lattice {
        points: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [3.0, 1.0]],
        triangles: vec![[0, 1, 2], [1, 3, 2], [1, 4, 3]],
    };
    let (t, angle) = crate::lattice::worst_triangle(&l).unwrap();
    // [1,0], [3,1], [1,1]: the angle at [3,1] is atan(1/2).
    assert_eq!(t, 2);
    assert!((angle - 0.5f64.atan().to_degrees()).abs() < 1e-9, "{angle}");
    let flat = Lattice {
        points: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
        triangles: vec![[0, 1, 2]],
    };
    assert_eq!(crate::lattice::worst_triangle(&flat), Some((0, 0.0)));
    assert_eq!(crate::lattice::worst_triangle(&Lattice::default()), None);
}

#[test]
fn where_the_body_sits_does_not_change_its_lattice() {
    // A square at 1e6 got other diagonals than at 0 where points tie (0.5 % in uy).
    let square = |o: f64| {
        geometry::polygon(
            vec![[o, o], [o + 10.0, o], [o + 10.0, o + 4.0], [o, o + 4.0]],
            None,
            vec![vec![
                [o + 3.0, o + 1.0],
                [o + 3.0, o + 3.0],
                [o + 5.0, o + 2.0],
            ]],
        )
        .unwrap()
    };
    for structure in [Structure::A, Structure::C] {
        for angle in [0.0, 30.0] {
            let s = LatticeSpec {
                angle,
                ..spec(structure, 0.5)
            };
            let at_zero = generate(&square(0.0), &s, &[[10.0, 2.0]]).unwrap();
            for o in [1e6, 1e8] {
                let moved = generate(&square(o), &s, &[[o + 10.0, o + 2.0]]).unwrap();
                let same = moved.triangles == at_zero.triangles;
                assert!(
                    same,
                    "{structure:?} at {angle} deg, moved by {o}: other triangles"
                );
                for (p, q) in moved.points.iter().zip(&at_zero.points) {
                    assert!((p[0] - o - q[0]).abs() < 1e-7 && (p[1] - o - q[1]).abs() < 1e-7);
                }
                assert!(
                    moved.points.contains(&[o + 10.0, o + 2.0]),
                    "the load point exactly"
                );
            }
        }
    }
}
