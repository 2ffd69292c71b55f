//! Prescribed DOFs: the scene's supports and the pins that remove the high-order model's linear-dependence null vectors.

use crate::methods::{Dof, Method};
use crate::partition::local::LocalLattice;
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
}

/// What a fracture solve takes out at this rank's particles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Taken {
    /// Per owned local particle: in a body no support holds (every DOF pinned at 0).
    pub loose: Vec<bool>,
    /// The first (lowest) particle of each held body, original numbers: hlsm's strain
    /// pins.
    pub firsts: Vec<usize>,
    /// Single DOFs pinned at 0 against the mechanisms (original numbers).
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

/// The prescribed DOFs at this rank's owned particles of `local` (and the supports
/// elsewhere) with the supports' values times `factor`, and what `taken` takes out: every
/// other DOF of a loose body, hlsm's two strain pins per held body, the mechanisms' DOFs
/// at 0; each DOF once.
pub fn prescribed_in(
    scene: &Scene,
    method: Method,
    local: &LocalLattice,
    taken: &Taken,
    factor: f64,
) -> Vec<Prescribed> {
    let mut list = List::supports(scene, factor);
    for (k, _) in taken.loose.iter().enumerate().filter(|&(_, &l)| l) {
        for &component in method.dofs() {
            list.pin(local.original[k], component);
        }
    }
    if method.has_strain_dofs() {
        for &p in &taken.firsts {
            list.pin(p, Dof::Exx);
            list.pin(p, Dof::Eyy);
        }
    }
    for &(p, component) in &taken.mechanisms {
        list.pin(p, component);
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
        let (local, taken) = whole_part(&s);
        assert_eq!(p, prescribed_in(&s, h, &local, &taken, 1.0));
        assert_eq!(p.len(), 5);
        assert_eq!(
            p.iter()
                .filter(|p| p.component != Dof::Ux && p.component != Dof::Uy)
                .count(),
            2
        );
    }

    /// The whole of scene `s` as one rank's part, and nothing taken out but hlsm's pins.
    fn whole_part(s: &Scene) -> (LocalLattice, Taken) {
        let n = s.lattice.points.len();
        let dist = crate::partition::Distribution::from_parts(&vec![0; n], 1);
        let local = LocalLattice::extract(&s.lattice, &dist, 0);
        let taken = Taken {
            loose: vec![false; n],
            firsts: Bodies::of_scene(s).firsts(),
            mechanisms: Vec::new(),
        };
        (local, taken)
    }

    #[test]
    fn a_loose_body_is_pinned_whole_and_supports_scale() {
        let s = beam();
        let (local, mut taken) = whole_part(&s);
        let p = prescribed_in(&s, Method::Fem, &local, &taken, 0.5);
        for (q, f) in p.iter().zip(&s.fixed) {
            assert_eq!(q.value, 0.5 * f.value);
        }
        taken.loose.fill(true);
        taken.firsts.clear();
        let p = prescribed_in(&s, Method::Fem, &local, &taken, 1.0);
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
