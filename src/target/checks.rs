//! What a target run knows before it solves: the order each method's error is expected
//! to fall at, and the probes whose quantity is singular in the scene (so no sequence
//! of lattices converges on it). Pure.

use crate::fields::{Component, Quantity};
use crate::methods::{Dof, Kind, Method};
use crate::scenes::{Probe, ProbeShape, Scene};

/// Which kind of quantity an order is expected for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    Displacement,
    Derivative,
}

fn class(q: Quantity) -> Class {
    match q.component() {
        Component::Displacement(_) => Class::Displacement,
        _ => Class::Derivative,
    }
}

/// Expected orders in the bond length: fem's are the P1 element's (2 for displacements,
/// 1 for strains and stresses); the lattice models' are the convergence study's
/// measured rates (cantilever 0.89-0.90, beam 0.80-1.20), rounded to 1.
const EXPECTED: &[(Kind, Class, f64)] = &[
    (Kind::Fem, Class::Displacement, 2.0),
    (Kind::Fem, Class::Derivative, 1.0),
    (Kind::Lsm, Class::Displacement, 1.0),
    (Kind::Lsm, Class::Derivative, 1.0),
    (Kind::Hlsm, Class::Displacement, 1.0),
    (Kind::Hlsm, Class::Derivative, 1.0),
];

/// The order `method`'s error in `q` is expected to fall at.
pub fn expected_order(method: Method, q: Quantity) -> f64 {
    let (k, c) = (method.kind(), class(q));
    EXPECTED
        .iter()
        .find(|e| e.0 == k && e.1 == c)
        .map(|e| e.2)
        .expect("the table has every kind and class")
}

/// Particles that hold component `dof` alone: fixed, with no lattice neighbour fixed in
/// the same component (a point support).
fn point_supports(scene: &Scene, dof: Dof) -> Vec<usize> {
    let adjacency = scene.lattice.adjacency();
    let mut fixed = vec![false; scene.lattice.points.len()];
    for f in scene.fixed.iter().filter(|f| f.component == dof) {
        fixed[f.particle] = true;
    }
    (0..fixed.len())
        .filter(|&p| fixed[p] && !adjacency.neighbours(p).iter().any(|&q| fixed[q]))
        .collect()
}

/// Whether supports in `dof` must react: the loads have a resultant along it or a
/// moment (a couple, which any pair of point supports answers: two opposite forces on
/// the beam were taken for no load), or a prescribed value along it is not zero.
fn reacts(scene: &Scene, dof: Dof) -> bool {
    let forces = crate::solve::loads::nodal_forces(scene, Method::Fem);
    let c = dof.index();
    let (sum, size) = forces
        .iter()
        .skip(c)
        .step_by(2)
        .fold((0.0, 0.0), |(s, a), f| (s + f, a + f.abs()));
    sum.abs() > 1e-9 * size.max(f64::MIN_POSITIVE)
        || turns(scene, &forces)
        || scene
            .fixed
            .iter()
            .any(|f| f.component == dof && f.value != 0.0)
}

/// Whether the nodal `forces` (x, y per particle) have a moment: about the first loaded
/// particle, against the sum of each force's own moment arm times its size.
fn turns(scene: &Scene, forces: &[f64]) -> bool {
    let points = &scene.lattice.points;
    let loaded = |p: &usize| forces[2 * p] != 0.0 || forces[2 * p + 1] != 0.0;
    let Some(o) = (0..points.len()).find(loaded) else {
        return false;
    };
    let (moment, size) = (0..points.len())
        .filter(loaded)
        .fold((0.0, 0.0), |(m, a), p| {
            let (x, y) = (points[p][0] - points[o][0], points[p][1] - points[o][1]);
            let (fx, fy) = (forces[2 * p], forces[2 * p + 1]);
            (m + x * fy - y * fx, a + x.hypot(y) * fx.hypot(fy))
        });
    moment.abs() > 1e-9 * size.max(f64::MIN_POSITIVE)
}

/// Why `probe`'s quantity cannot converge in `scene`, if the scene says so before any
/// solve: a displacement measured against reacting point supports (the support's own
/// displacement diverges like log(1/h) in 2D, and every displacement is measured from
/// it), or a strain or stress at a point load or a point support.
pub fn singular(scene: &Scene, probe: &Probe) -> Option<String> {
    let at = |p: usize| {
        let x = scene.lattice.points[p];
        format!(
            "({}, {})",
            crate::show::short(x[0]),
            crate::show::short(x[1])
        )
    };
    let supports: Vec<(Dof, usize)> = Dof::DISPLACEMENT
        .iter()
        .filter(|&&d| reacts(scene, d))
        .flat_map(|&d| point_supports(scene, d).into_iter().map(move |p| (d, p)))
        .collect();
    match class(probe.quantity) {
        Class::Displacement => supports.first().map(|&(d, p)| {
            format!(
                "{} is a displacement measured against a point support ({} at {}), which carries a point reaction: in 2D the support's own displacement diverges like log(1/h), so the quantity drifts with the lattice and does not converge",
                probe.name,
                ["ux", "uy"][d.index()],
                at(p)
            )
        }),
        Class::Derivative => {
            let ProbeShape::Point(x) = probe.shape else {
                return None;
            };
            let near = |p: usize| crate::geom::dist(scene.lattice.points[p], x) <= 1e-9;
            let loaded = scene.forces.iter().map(|f| f.particle);
            let held = supports.iter().map(|s| s.1);
            loaded.chain(held).find(|&p| near(p)).map(|p| {
                format!(
                    "{} samples a {} at {}, a point load or point support, where it is singular: it does not converge",
                    probe.name,
                    crate::names::Named::name(probe.quantity),
                    at(p)
                )
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::{file::Overrides, open};

    fn build(name: &str) -> Scene {
        let o = Overrides {
            lattice_size: Some(2.0),
            ..Default::default()
        };
        open(name).unwrap().build(&o).unwrap()
    }

    fn probe<'a>(s: &'a Scene, name: &str) -> &'a Probe {
        s.probes.iter().find(|p| p.name == name).unwrap()
    }

    #[test]
    fn displacements_against_reacting_point_supports_are_singular() {
        let beam = build("beam");
        let why = singular(&beam, probe(&beam, "uy_mid")).expect("beam point supports");
        assert!(
            why.contains("uy at (0, 0)") && why.contains("log(1/h)"),
            "{why}"
        );
        // The beam's ux pin carries no reaction (no horizontal load): uy is the reason.
        assert!(point_supports(&beam, Dof::Ux).len() == 1 && !reacts(&beam, Dof::Ux));
        let cantilever = build("cantilever");
        assert_eq!(singular(&cantilever, probe(&cantilever, "uy_tip")), None);
        let crack = build("crack_plate");
        assert_eq!(singular(&crack, probe(&crack, "opening_centre")), None);
    }

    #[test]
    fn a_couple_on_point_supports_is_a_reaction() {
        // Two opposite forces on the beam: no resultant, but the supports answer their
        // moment (it was "reached" at 0.96 % while the value drifted 5 % further).
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml"))
            .unwrap()
            .replace(
                "[[load]]\nat = [30.0, 6.0]\nforce = [0.0, -2000.0]",
                "[[load]]\nat = [20.0, 6.0]\nforce = [0.0, -2000.0]\n[[load]]\nat = [40.0, 6.0]\nforce = [0.0, 2000.0]",
            );
        assert!(text.contains("at = [40.0, 6.0]"));
        let o = Overrides {
            lattice_size: Some(2.0),
            ..Default::default()
        };
        let couple = crate::scenes::file::SceneSource::parse(
            &text,
            "couple.toml",
            std::path::Path::new("."),
        )
        .and_then(|s| s.build(&o))
        .unwrap();
        assert!(reacts(&couple, Dof::Uy));
        let why = singular(&couple, probe(&couple, "uy_mid")).expect("a couple");
        assert!(why.contains("point support"), "{why}");
        // Two equal forces on one line of action have no moment.
        let forces = |f: [f64; 4]| {
            let mut v = vec![0.0; 2 * couple.lattice.points.len()];
            let at = |x: f64| {
                couple
                    .lattice
                    .points
                    .iter()
                    .position(|p| *p == [x, 6.0])
                    .unwrap()
            };
            (
                v[2 * at(20.0)],
                v[2 * at(20.0) + 1],
                v[2 * at(40.0)],
                v[2 * at(40.0) + 1],
            ) = (f[0], f[1], f[2], f[3]);
            v
        };
        assert!(!turns(&couple, &forces([1.0, 0.0, -1.0, 0.0])));
        assert!(turns(&couple, &forces([0.0, 1.0, 0.0, -1.0])));
    }

    #[test]
    fn expected_orders_come_from_the_table() {
        let hlsm = Method::Hlsm(crate::methods::hlsm::SubSprings {
            layout: crate::methods::hlsm::Layout::D,
            count: 2,
        });
        assert_eq!(expected_order(Method::Fem, Quantity::Uy), 2.0);
        assert_eq!(expected_order(Method::Fem, Quantity::Sxx), 1.0);
        assert_eq!(expected_order(Method::Lsm, Quantity::Ux), 1.0);
        assert_eq!(expected_order(hlsm, Quantity::Traction), 1.0);
    }
}
