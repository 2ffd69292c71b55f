//! The paper's beam (section 5.1): a simply supported 60 x 6 m beam under a 2 kN point
//! load at the top midpoint.

use super::{Fixed, Headline, PointForce, Scene};
use crate::lattice::regular;
use crate::methods::material::{Material, Plane};

/// Span.
pub const LENGTH: f64 = 60.0;
/// Depth.
pub const HEIGHT: f64 = 6.0;
/// The paper's Young's modulus (Pa).
pub const YOUNG: f64 = 1e9;
/// Downward load (N).
pub const LOAD: f64 = 2e3;

/// Euler-Bernoulli midspan deflection `-P L^3 / (48 E I)`, `I = h^3 / 12` (unit thickness).
pub fn euler_bernoulli_deflection(young: f64) -> f64 {
    let i = HEIGHT.powi(3) / 12.0;
    -LOAD * LENGTH.powi(3) / (48.0 * young * i)
}

/// The paper's material: E = 1 GPa with the given Poisson's ratio and plane assumption.
pub fn material(nu: f64, plane: Plane) -> Material {
    Material {
        e: YOUNG,
        nu,
        plane,
    }
}

/// The beam on a regular lattice of the given size.
pub fn scene(lattice_size: f64, material: Material) -> Result<Scene, String> {
    material.validate()?;
    let lattice = regular::rectangle(LENGTH, HEIGHT, lattice_size)?;
    let tol = 1e-9 * LENGTH;
    let at = |p: [f64; 2]| {
        lattice
            .find_point(p, tol)
            .ok_or_else(|| format!("the lattice has no particle at {p:?}"))
    };
    let (left, right, top, probe) = (
        at([0.0, 0.0])?,
        at([LENGTH, 0.0])?,
        at([LENGTH / 2.0, HEIGHT])?,
        at([LENGTH / 2.0, 0.0])?,
    );
    let fixed = vec![
        Fixed {
            particle: left,
            component: 0,
            value: 0.0,
        },
        Fixed {
            particle: left,
            component: 1,
            value: 0.0,
        },
        Fixed {
            particle: right,
            component: 1,
            value: 0.0,
        },
    ];
    Ok(Scene {
        name: "beam".into(),
        material,
        fixed,
        forces: vec![PointForce {
            particle: top,
            force: [0.0, -LOAD],
        }],
        tractions: vec![],
        headline: Headline {
            name: "uy(30,0)".into(),
            particle: probe,
            component: 1,
            reference: euler_bernoulli_deflection(material.e),
        },
        lattice,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_bernoulli_value_is_the_papers() {
        assert!((euler_bernoulli_deflection(YOUNG) + 5.0e-4).abs() < 1e-15);
    }
}
