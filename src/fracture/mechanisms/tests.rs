use super::*;
use crate::fracture::units::Units;
use crate::lattice::regular;
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::material::{Material, Plane};
use crate::methods::Dof;
use crate::scenes::held::unheld;
use crate::solve::constraints::Bodies;
use crate::solve::dense::{eigenvalues, stiffness_with};
use std::collections::HashSet;

/// The units `flags` marks broken.
fn set(flags: &[bool]) -> crate::fracture::Broken {
    (0..flags.len()).filter(|&u| flags[u]).collect()
}

/// A small bent-beam set-up: a pin at the bottom left corner, a roller at the bottom
/// right one.
fn specimen() -> (Lattice, Vec<(usize, Dof)>) {
    let l = regular::rectangle(2.0, 1.5, 0.5).unwrap();
    let at = |x: f64, y: f64| {
        l.points
            .iter()
            .position(|p| (p[0] - x).abs() < 1e-9 && (p[1] - y).abs() < 1e-9)
            .expect("a corner particle")
    };
    let fixed = vec![
        (at(0.0, 0.0), Dof::Ux),
        (at(0.0, 0.0), Dof::Uy),
        (at(2.0, 0.0), Dof::Uy),
    ];
    (l, fixed)
}

fn models() -> Vec<Model> {
    models_at(0.2, Plane::Stress)
}

/// fem, lsm and hlsm for Poisson's ratio `nu` in `plane`.
fn models_at(nu: f64, plane: Plane) -> Vec<Model> {
    let material = Material { e: 1.0, nu, plane };
    let hlsm = Method::Hlsm(SubSprings {
        layout: Layout::D,
        count: 2,
    });
    let l = specimen().0;
    [Method::Fem, Method::Lsm, hlsm]
        .into_iter()
        .map(|m| Model::new(m, material, l.alpha2d()))
        .collect()
}

/// Eigenvalues of `k` without the rows and columns `out`, and their largest.
fn spectrum(k: &DMatrix<f64>, out: &HashSet<usize>) -> (Vec<f64>, f64) {
    let keep: Vec<usize> = (0..k.nrows()).filter(|i| !out.contains(i)).collect();
    if keep.is_empty() {
        return (Vec::new(), 0.0);
    }
    let r = DMatrix::from_fn(keep.len(), keep.len(), |i, j| k[(keep[i], keep[j])]);
    let ev = eigenvalues(&r);
    let top = ev.iter().fold(0.0f64, |m, &v| m.max(v.abs()));
    (ev, top)
}

/// Random damage, as a fracture run sees it: the bodies, the loose ones out (of the
/// search too), the mechanisms searched around every broken unit and pinned. The
/// constrained matrix then has exactly as many null vectors as there are pins, and none
/// once they are pinned; some pins are not per-particle (the particle's own block is
/// regular).
#[test]
fn pins_remove_exactly_the_null_vectors_of_a_damaged_lattice() {
    pins_remove_the_null_vectors(models());
}

/// The same with negative shear springs (nu = 0.45 in plane strain): lsm's and hlsm's
/// stiffness is indefinite, whose negative eigenvalues are no mechanisms (taken as
/// modes, they filled the search with hundreds per zone).
#[test]
fn pins_remove_exactly_the_null_vectors_of_an_indefinite_damaged_lattice() {
    let models = models_at(0.45, Plane::Strain);
    assert!(models
        .iter()
        .all(|m| m.method == Method::Fem || m.springs.ks < 0.0));
    pins_remove_the_null_vectors(models);
}

fn pins_remove_the_null_vectors(models: Vec<Model>) {
    let (lattice, fixed) = specimen();
    let mut triangles_of = vec![Vec::new(); lattice.points.len()];
    for (t, tri) in lattice.triangles.iter().enumerate() {
        tri.iter().for_each(|&p| triangles_of[p].push(t));
    }
    let mut rng = 12345u64;
    let mut next = move || {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut pinned, mut beyond_a_particle) = (0, 0);
    for model in models {
        let method = model.method;
        let bs = method.dofs_per_particle();
        let units = Units::new(&lattice, method, 1.0, 1.0);
        for trial in 0..24 {
            let rate = 0.05 + 0.3 * (trial % 4) as f64 / 3.0;
            let broken: Vec<bool> = (0..units.len()).map(|_| next() < rate).collect();
            let intact = units.intact(lattice.triangles.len(), &set(&broken));
            let (of, count) = lattice.bodies_of(|t| intact[t].iter().any(|&a| a));
            let mut loose = vec![false; count];
            unheld(&lattice.points, &of, count, fixed.iter().copied())
                .into_iter()
                .for_each(|b| loose[b] = true);
            let bodies = Bodies { of, count, loose };
            let seeds: Vec<Vec<usize>> = (0..units.len())
                .filter(|&u| broken[u])
                .map(|u| units.particles(&lattice, u))
                .collect();
            let mut found = Mechanisms::new(method);
            let loose = |p: usize| bodies.loose[bodies.of[p]];
            found.search(&lattice, &model, &intact, &triangles_of, &seeds, loose);
            let pins = found.pins(&lattice, &bodies, fixed.iter().copied());

            let k = stiffness_with(&lattice, &model, |t| intact[t]);
            let mut out: HashSet<usize> = HashSet::new();
            for (p, &b) in bodies.of.iter().enumerate() {
                if bodies.loose[b] {
                    out.extend((0..bs).map(|c| p * bs + c));
                }
            }
            out.extend(fixed.iter().map(|&(p, c)| p * bs + c.index()));
            if method.has_strain_dofs() {
                for p in bodies.firsts() {
                    out.extend([p * bs + 2, p * bs + 3]);
                }
            }
            let (ev, top) = spectrum(&k, &out);
            let nullity = ev.iter().filter(|&&v| v.abs() < MECHANISM * top).count();
            assert_eq!(
                nullity,
                pins.len(),
                "{method:?}, trial {trial}: {nullity} null vectors, pins {pins:?}"
            );
            out.extend(pins.iter().map(|&(p, c)| p * bs + c.index()));
            let (ev, top) = spectrum(&k, &out);
            assert!(
                ev.iter().all(|&v| v.abs() > MECHANISM * top),
                "{method:?}, trial {trial}: singular after the pins {pins:?}: {:?}",
                &ev[..3.min(ev.len())]
            );
            for &(p, _) in &pins {
                let block = k.view((p * bs, p * bs), (bs, bs)).clone_owned();
                let own = eigenvalues(&block);
                if own[0] > MECHANISM * own[bs - 1] {
                    beyond_a_particle += 1;
                }
            }
            pinned += pins.len();
        }
    }
    assert!(pinned > 10, "the trials pinned {pinned} DOFs");
    assert!(
        beyond_a_particle > 0,
        "no mechanism across particles or bodies was met"
    );
    eprintln!("{pinned} pins, {beyond_a_particle} beyond a particle's own block");
}

/// A hinge: two triangles meeting at one particle, the one held at two particles, the
/// other free to turn about the shared one (with the particles that its pieces' shear
/// springs drag along). The rotation is found and pinned once, on the turning side.
#[test]
fn a_fan_cut_off_but_at_a_hinge_is_one_mechanism() {
    let (lattice, fixed) = specimen();
    let model = &models()[1];
    let units = Units::new(&lattice, model.method, 1.0, 1.0);
    // Only two triangles keep their pieces: one at the pinned corner, and one that
    // meets it at a single particle.
    let t0 = (0..lattice.triangles.len())
        .find(|&t| lattice.triangles[t].contains(&fixed[0].0))
        .unwrap();
    let tri0 = lattice.triangles[t0];
    let t1 = (0..lattice.triangles.len())
        .find(|&t| {
            let shared = lattice.triangles[t]
                .iter()
                .filter(|p| tri0.contains(p))
                .count();
            shared == 1 && !lattice.triangles[t].contains(&fixed[0].0)
        })
        .unwrap();
    let keep = |p: usize| p / 3 == t0 || p / 3 == t1;
    let broken: Vec<bool> = units
        .pieces
        .iter()
        .map(|ps| !ps.iter().any(|&p| keep(p)))
        .collect();
    let intact = units.intact(lattice.triangles.len(), &set(&broken));
    let (of, count) = lattice.bodies_of(|t| intact[t].iter().any(|&a| a));
    // The two triangles are one body; the first is held at two of its particles, the
    // other turns about the particle they share.
    let body = of[fixed[0].0];
    let mut supports = vec![fixed[0], fixed[1]];
    let other = tri0
        .iter()
        .copied()
        .find(|&p| p != fixed[0].0 && of[p] == body)
        .unwrap();
    supports.push((other, Dof::Uy));
    supports.push((other, Dof::Ux));
    let mut loose = vec![true; count];
    loose[body] = false;
    let bodies = Bodies { of, count, loose };
    let mut triangles_of = vec![Vec::new(); lattice.points.len()];
    for (t, tri) in lattice.triangles.iter().enumerate() {
        tri.iter().for_each(|&p| triangles_of[p].push(t));
    }
    let seeds: Vec<Vec<usize>> = (0..units.len())
        .filter(|&u| broken[u])
        .map(|u| units.particles(&lattice, u))
        .collect();
    let mut found = Mechanisms::new(model.method);
    found.search(&lattice, model, &intact, &triangles_of, &seeds, |_| false);
    let pins = found.pins(&lattice, &bodies, supports.iter().copied());
    assert_eq!(pins.len(), 1, "{pins:?}");
    // On the turning side: not a particle of the held triangle.
    assert!(!tri0.contains(&pins[0].0), "pinned {pins:?}, held {tri0:?}");
}

/// A continued run must search breaking by breaking, as the run that wrote the
/// checkpoint did: a search of the final lattice around every broken unit at once also
/// finds modes that need a later breaking outside the zone of the one that was searched
/// (and so pins differently). `Units::replay` gives each breaking its own lattice.
#[test]
fn a_replay_of_the_breakings_finds_what_the_run_found_and_at_once_does_not() {
    let lattice = regular::rectangle(4.0, 3.0, 0.5).unwrap();
    let mut triangles_of = vec![Vec::new(); lattice.points.len()];
    for (t, tri) in lattice.triangles.iter().enumerate() {
        tri.iter().for_each(|&p| triangles_of[p].push(t));
    }
    let mut rng = 777u64;
    let mut next = move |n: usize| {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((rng >> 33) as usize) % n
    };
    let mut more_at_once = 0;
    for model in models() {
        let units = Units::new(&lattice, model.method, 1.0, 1.0);
        let triangles = lattice.triangles.len();
        for _ in 0..6 {
            // A random breaking order in groups of 1 to 3 (as `all` breaks them).
            let mut order: Vec<usize> = (0..units.len()).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, next(i + 1));
            }
            order.truncate(units.len() * 2 / 5);
            let mut breakings = Vec::new();
            let mut count = 0;
            while count < order.len() {
                count = (count + 1 + next(3)).min(order.len());
                breakings.push(count);
            }
            // The run: after each breaking, its lattice from scratch, its units searched.
            let mut run = Mechanisms::new(model.method);
            let mut done = 0;
            for &c in &breakings {
                let mut broken = vec![false; units.len()];
                order[..c].iter().for_each(|&u| broken[u] = true);
                let intact = units.intact(triangles, &set(&broken));
                let seeds: Vec<Vec<usize>> = order[done..c]
                    .iter()
                    .map(|&u| units.particles(&lattice, u))
                    .collect();
                run.search(&lattice, &model, &intact, &triangles_of, &seeds, |_| false);
                done = c;
            }
            let mut replayed = Mechanisms::new(model.method);
            let mut seen = 0;
            units.replay(triangles, &order, &breakings, |intact, group| {
                assert_eq!(group, &order[seen..seen + group.len()]);
                seen += group.len();
                let mut broken = vec![false; units.len()];
                order[..seen].iter().for_each(|&u| broken[u] = true);
                assert_eq!(intact, &units.intact(triangles, &set(&broken))[..]);
                let seeds: Vec<Vec<usize>> = group
                    .iter()
                    .map(|&u| units.particles(&lattice, u))
                    .collect();
                replayed.search(&lattice, &model, intact, &triangles_of, &seeds, |_| false);
            });
            assert_eq!(seen, order.len());
            assert_eq!(replayed.span.modes, run.span.modes);
            let mut broken = vec![false; units.len()];
            order.iter().for_each(|&u| broken[u] = true);
            let intact = units.intact(triangles, &set(&broken));
            let seeds: Vec<Vec<usize>> = order
                .iter()
                .map(|&u| units.particles(&lattice, u))
                .collect();
            let mut at_once = Mechanisms::new(model.method);
            at_once.search(&lattice, &model, &intact, &triangles_of, &seeds, |_| false);
            assert!(at_once.count() >= run.count(), "a mode stays a mode");
            more_at_once += usize::from(at_once.count() > run.count());
        }
    }
    eprintln!("{more_at_once} of 18 damage histories: more modes found at once");
    assert!(
        more_at_once > 0,
        "the order of the breakings never mattered"
    );
}
