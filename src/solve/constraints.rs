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

/// All prescribed DOFs of `scene` for `method`: the supports, and for hlsm `exx = eyy = 0`
/// at the first particle of each connected body (docs/formulation.md, trap 1).
pub fn prescribed(scene: &Scene, method: Method) -> Vec<Prescribed> {
    let mut out: Vec<Prescribed> = scene
        .fixed
        .iter()
        .map(|f| Prescribed {
            particle: f.particle,
            component: f.component,
            value: f.value,
        })
        .collect();
    if let Method::Hlsm(_) = method {
        let (body, count) = scene.lattice.bodies();
        let mut pinned = vec![false; count];
        for (i, &b) in body.iter().enumerate() {
            if !pinned[b] {
                pinned[b] = true;
                for component in [Dof::Exx, Dof::Eyy] {
                    out.push(Prescribed {
                        particle: i,
                        component,
                        value: 0.0,
                    });
                }
            }
        }
    }
    // Scenes fix each DOF once (the builder merges equal supports and refuses
    // contradictory ones), and the pins are strain DOFs, which no support names.
    out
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
        assert_eq!(prescribed(&s, Method::Fem).len(), 3);
        let p = prescribed(&s, h);
        assert_eq!(p.len(), 5);
        assert_eq!(
            p.iter()
                .filter(|p| p.component != Dof::Ux && p.component != Dof::Uy)
                .count(),
            2
        );
    }
}
