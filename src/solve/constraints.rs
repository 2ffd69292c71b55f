//! Prescribed DOFs: the scene's supports and the pins that remove the high-order model's linear-dependence null vectors.

use crate::methods::{Dof, Method};
use crate::scenes::Scene;

/// A prescribed DOF: `component` of particle `particle`'s block (original numbering).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prescribed {
    /// Particle (original numbering).
    pub particle: usize,
    /// Which DOF of the particle's block.
    pub component: Dof,
    /// Value.
    pub value: f64,
}

/// Connected bodies and which of them no support holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Bodies {
    /// Body of each particle (original numbering).
    pub of: Vec<usize>,
    /// Number of bodies.
    pub count: usize,
    /// Per body: taken out of the solve (every DOF pinned), because no support holds it.
    pub loose: Vec<bool>,
    /// Single DOFs pinned at 0 because nothing is left to stiffen them (a particle whose
    /// remaining pieces leave a direction of its block without energy).
    pub mechanisms: Vec<(usize, Dof)>,
}

impl Bodies {
    /// The lattice's bodies, all held (the scene builder checked they are).
    pub fn of_scene(scene: &Scene) -> Self {
        let (of, count) = scene.lattice.bodies();
        Bodies {
            of,
            count,
            loose: vec![false; count],
            mechanisms: Vec::new(),
        }
    }

    /// The first particle of each held body (where hlsm pins its strain DOFs).
    pub fn firsts(&self) -> Vec<usize> {
        let mut seen = vec![false; self.count];
        (0..self.of.len())
            .filter(|&i| {
                let b = self.of[i];
                !self.loose[b] && !std::mem::replace(&mut seen[b], true)
            })
            .collect()
    }

    /// Whether particle `p` is in a loose body.
    pub fn is_loose(&self, p: usize) -> bool {
        self.loose[self.of[p]]
    }
}

/// All prescribed DOFs of `scene` for `method`: the supports, and for hlsm `exx = eyy = 0`
/// at `firsts`, the first particle of each connected body ([`Bodies::firsts`];
/// docs/formulation.md, trap 1).
pub fn prescribed(scene: &Scene, method: Method, firsts: &[usize]) -> Vec<Prescribed> {
    let mut list = List::supports(scene, 1.0);
    if method.has_strain_dofs() {
        for &i in firsts {
            list.pin(i, Dof::Exx);
            list.pin(i, Dof::Eyy);
        }
    }
    list.out
}

/// The prescribed DOFs with the supports' values times `factor`, hlsm's two strain pins
/// per held body, every other DOF of a loose body and the mechanisms pinned at 0, each
/// DOF once.
pub fn prescribed_in(
    scene: &Scene,
    method: Method,
    bodies: &Bodies,
    factor: f64,
) -> Vec<Prescribed> {
    let mut list = List::supports(scene, factor);
    let mut pinned = vec![false; bodies.count];
    for (i, &b) in bodies.of.iter().enumerate() {
        if bodies.loose[b] {
            for &component in method.dofs() {
                list.pin(i, component);
            }
        } else if method.has_strain_dofs() && !pinned[b] {
            pinned[b] = true;
            for component in [Dof::Exx, Dof::Eyy] {
                list.pin(i, component);
            }
        }
    }
    for &(i, component) in &bodies.mechanisms {
        list.pin(i, component);
    }
    list.out
}

/// Prescribed DOFs, each once.
struct List {
    out: Vec<Prescribed>,
    taken: std::collections::HashSet<(usize, Dof)>,
}

impl List {
    /// The supports, their values times `factor`. Scenes fix each DOF once (the builder
    /// merges equal supports and refuses contradictory ones).
    fn supports(scene: &Scene, factor: f64) -> Self {
        List {
            out: scene
                .fixed
                .iter()
                .map(|f| Prescribed {
                    particle: f.particle,
                    component: f.component,
                    value: factor * f.value,
                })
                .collect(),
            taken: scene
                .fixed
                .iter()
                .map(|f| (f.particle, f.component))
                .collect(),
        }
    }

    /// `component` of `particle` at 0, unless it is prescribed already.
    fn pin(&mut self, particle: usize, component: Dof) {
        if self.taken.insert((particle, component)) {
            self.out.push(Prescribed {
                particle,
                component,
                value: 0.0,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::hlsm::{Layout, SubSprings};
    use crate::scenes::coarse_beam as beam;

    #[test]
    fn hlsm_pins_two_strain_dofs_per_body() {
        let s = beam();
        let h = Method::Hlsm(SubSprings {
            layout: Layout::D,
            count: 2,
        });
        let firsts = Bodies::of_scene(&s).firsts();
        assert_eq!(firsts, vec![0]);
        assert_eq!(prescribed(&s, Method::Fem, &firsts).len(), 3);
        let p = prescribed(&s, h, &firsts);
        // The same list as for the held bodies of a fracture run.
        assert_eq!(p, prescribed_in(&s, h, &Bodies::of_scene(&s), 1.0));
        assert_eq!(p.len(), 5);
        assert_eq!(
            p.iter()
                .filter(|p| p.component != Dof::Ux && p.component != Dof::Uy)
                .count(),
            2
        );
    }

    #[test]
    fn a_loose_body_is_pinned_whole_and_supports_scale() {
        let s = beam();
        let mut bodies = Bodies::of_scene(&s);
        let p = prescribed_in(&s, Method::Fem, &bodies, 0.5);
        for (q, f) in p.iter().zip(&s.fixed) {
            assert_eq!(q.value, 0.5 * f.value);
        }
        bodies.loose[0] = true;
        let p = prescribed_in(&s, Method::Fem, &bodies, 1.0);
        // Every DOF once: the supports plus all the others at 0.
        assert_eq!(p.len(), 2 * s.lattice.points.len());
        let mut dofs: Vec<(usize, usize)> = p
            .iter()
            .map(|q| (q.particle, q.component.index()))
            .collect();
        dofs.sort_unstable();
        dofs.dedup();
        assert_eq!(dofs.len(), p.len());
    }
}
