//! Problems to solve: a lattice with its material, supports and loads.

pub mod beam;

use crate::lattice::Lattice;
use crate::methods::material::Material;

/// A prescribed displacement component on a particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixed {
    /// Particle index.
    pub particle: usize,
    /// 0 for x, 1 for y.
    pub component: usize,
    /// Prescribed value.
    pub value: f64,
}

/// A force applied at a particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointForce {
    /// Particle index.
    pub particle: usize,
    /// Force vector.
    pub force: [f64; 2],
}

/// A uniform traction (force per length, unit thickness) on boundary edges.
#[derive(Clone, Debug, PartialEq)]
pub struct Traction {
    /// Boundary edges `[a, b]` it acts on.
    pub edges: Vec<[usize; 2]>,
    /// Traction vector.
    pub traction: [f64; 2],
}

/// The value a scene's one-line report is about.
#[derive(Clone, Debug, PartialEq)]
pub struct Headline {
    /// What it is, e.g. `uy(30,0)`.
    pub name: String,
    /// Particle it is read at.
    pub particle: usize,
    /// Displacement component (0: x, 1: y).
    pub component: usize,
    /// Closed-form reference value.
    pub reference: f64,
}

/// A complete elastic problem on a lattice.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Scene name.
    pub name: String,
    /// The lattice.
    pub lattice: Lattice,
    /// The material.
    pub material: Material,
    /// Prescribed displacement components.
    pub fixed: Vec<Fixed>,
    /// Point forces.
    pub forces: Vec<PointForce>,
    /// Uniform edge tractions.
    pub tractions: Vec<Traction>,
    /// The headline value.
    pub headline: Headline,
}
