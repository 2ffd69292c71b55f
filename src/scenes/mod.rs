//! Problems to solve: a lattice with its material, supports, loads and probes, read from
//! scene files (`meshes/*.toml`, documented in the README).

pub mod closed_forms;
pub mod file;
pub mod held;
mod strict;

use crate::geom::Point;
use crate::lattice::{Lattice, Quality};
use crate::methods::calibration::Calibration;
use crate::methods::material::Material;
use crate::methods::Dof;
use closed_forms::ClosedForm;
use std::collections::{BTreeMap, BTreeSet};

/// A prescribed displacement component on a particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixed {
    /// Particle index.
    pub particle: usize,
    /// `Ux` or `Uy`.
    pub component: Dof,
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

/// What a traction is.
#[derive(Clone, Debug, PartialEq)]
pub enum TractionLoad {
    /// Uniform traction vector (force per length, unit thickness).
    Uniform([f64; 2]),
    /// `sigma n` of a closed-form stress field.
    Exact(ClosedForm),
}

impl TractionLoad {
    /// Traction at `x` on a boundary with outward normal `n`.
    pub fn at(&self, x: Point, n: [f64; 2]) -> [f64; 2] {
        match self {
            TractionLoad::Uniform(t) => *t,
            TractionLoad::Exact(c) => c.traction(x, n).unwrap_or([0.0, 0.0]),
        }
    }
}

/// A traction on boundary edges.
#[derive(Clone, Debug, PartialEq)]
pub struct Traction {
    /// Boundary edges `[a, b]`, oriented with the body on their left.
    pub edges: Vec<[usize; 2]>,
    /// The traction.
    pub load: TractionLoad,
}

/// Where a probe samples.
#[derive(Clone, Debug, PartialEq)]
pub enum ProbeShape {
    /// `samples` evenly spaced points from `from` to `to`.
    Line {
        /// Start.
        from: Point,
        /// End.
        to: Point,
        /// Number of points.
        samples: usize,
    },
    /// One point.
    Point(Point),
    /// The particles of a boundary part, in order along it (traction probes).
    Part(PartProbe),
}

/// A boundary part as a traction probe samples it.
#[derive(Clone, Debug, PartialEq)]
pub struct PartProbe {
    /// The part's particles, in order along it.
    pub particles: Vec<usize>,
    /// Their coordinates.
    pub at: Vec<Point>,
    /// Outward unit normal at each (the mean of its part edges').
    pub normal: Vec<[f64; 2]>,
    /// Boundary length each stands for (half its part edges).
    pub length: Vec<f64>,
    /// Arc length along the part.
    pub arc: Vec<f64>,
    /// The loop's length if the part is closed (a hole): arc distances wrap around.
    pub closed: Option<f64>,
    /// Average over particles within this length (centred), if given.
    pub window: Option<f64>,
}

impl PartProbe {
    /// The probe of the part `edges` (oriented with the body on their left).
    pub fn new(points: &[Point], edges: &[[usize; 2]], window: Option<f64>) -> Self {
        let mut next: BTreeMap<usize, usize> = BTreeMap::new();
        for &[a, b] in edges {
            next.insert(a, b);
        }
        let ends: std::collections::BTreeSet<usize> = edges.iter().map(|e| e[1]).collect();
        let mut starts: Vec<usize> = edges
            .iter()
            .map(|e| e[0])
            .filter(|a| !ends.contains(a))
            .collect();
        starts.sort_unstable();
        starts.dedup();
        let is_closed = starts.is_empty();
        if is_closed {
            // A closed part (a hole): start anywhere.
            starts.extend(edges.first().map(|e| e[0]));
        }
        let mut particles: Vec<usize> = Vec::new();
        for s in starts {
            let mut p = s;
            loop {
                if particles.contains(&p) {
                    break;
                }
                particles.push(p);
                match next.get(&p) {
                    Some(&q) => p = q,
                    None => break,
                }
            }
        }
        let n = particles.len();
        let (mut normal, mut length) = (vec![[0.0; 2]; n], vec![0.0; n]);
        let index: BTreeMap<usize, usize> =
            particles.iter().enumerate().map(|(k, &p)| (p, k)).collect();
        for &[a, b] in edges {
            let (pa, pb) = (points[a], points[b]);
            let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
            let l = dx.hypot(dy);
            for p in [a, b] {
                let k = index[&p];
                length[k] += l / 2.0;
                // The body lies on the left of a -> b: outward is (dy, -dx).
                normal[k][0] += dy;
                normal[k][1] -= dx;
            }
        }
        for v in &mut normal {
            let l = v[0].hypot(v[1]).max(f64::MIN_POSITIVE);
            *v = [v[0] / l, v[1] / l];
        }
        let at: Vec<Point> = particles.iter().map(|&p| points[p]).collect();
        let mut arc = vec![0.0; n];
        // (On a closed loop the arc distance wraps: see `distance`.)
        for k in 1..n {
            arc[k] = arc[k - 1] + crate::geom::dist(at[k - 1], at[k]);
        }
        let closed = is_closed.then(|| length.iter().sum());
        PartProbe {
            particles,
            at,
            normal,
            length,
            arc,
            closed,
            window,
        }
    }

    /// Distance along the part between particles `i` and `j` (around a closed loop, the
    /// shorter way).
    pub fn distance(&self, i: usize, j: usize) -> f64 {
        let d = (self.arc[i] - self.arc[j]).abs();
        match self.closed {
            Some(l) => d.min(l - d),
            None => d,
        }
    }

    /// Where the part (its `edges`) ends at a particle `p` and the boundary (`boundary`,
    /// the whole lattice's edges, oriented as the part's) goes on straight to `q`, with
    /// `q` held in every component that `p` is held in and the part's normal reads
    /// (`held(particle, component)`), `p`'s one reaction balances the traction on half
    /// of `pq` too, so `p` stands for that half as well. (A supported boundary cut into
    /// two named parts had the whole reaction of their shared particle divided by one
    /// part's half edge: twice the traction.) Past a corner the next edge's traction is
    /// a shear one, and nothing is added.
    pub fn share_ends(
        &mut self,
        points: &[Point],
        edges: &[[usize; 2]],
        boundary: &[[usize; 2]],
        held: impl Fn(usize, Dof) -> bool,
    ) {
        let tails: BTreeSet<usize> = edges.iter().map(|e| e[0]).collect();
        let heads: BTreeSet<usize> = edges.iter().map(|e| e[1]).collect();
        let index: BTreeMap<usize, usize> = self
            .particles
            .iter()
            .enumerate()
            .map(|(k, &p)| (p, k))
            .collect();
        for &[a, b] in boundary {
            // The edge after the part's last (a ends the part) or before its first.
            let (p, q) = if heads.contains(&a) && !tails.contains(&a) {
                (a, b)
            } else if tails.contains(&b) && !heads.contains(&b) {
                (b, a)
            } else {
                continue;
            };
            let k = index[&p];
            let (dx, dy) = (points[b][0] - points[a][0], points[b][1] - points[a][1]);
            let l = dx.hypot(dy);
            let n = self.normal[k];
            let straight = (dy * n[0] - dx * n[1]) / l > 1.0 - 1e-9;
            let read: Vec<Dof> = (0..2)
                .filter(|&c| n[c].abs() > 1e-12)
                .map(Dof::displacement)
                .filter(|&c| held(p, c))
                .collect();
            if straight && !read.is_empty() && read.iter().all(|&c| held(q, c)) {
                self.length[k] += l / 2.0;
            }
        }
    }
}

impl ProbeShape {
    /// The sample points.
    pub fn points(&self) -> Vec<Point> {
        match self {
            ProbeShape::Point(p) => vec![*p],
            ProbeShape::Part(part) => part.at.clone(),
            &ProbeShape::Line { from, to, samples } => (0..samples)
                .map(|k| {
                    let t = k as f64 / (samples - 1) as f64;
                    [
                        from[0] + t * (to[0] - from[0]),
                        from[1] + t * (to[1] - from[1]),
                    ]
                })
                .collect(),
        }
    }
}

/// A quantity sampled along a line or at a point, with its closed form if known.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// Name (used in file names).
    pub name: String,
    /// What it samples.
    pub quantity: crate::fields::Quantity,
    /// Where.
    pub shape: ProbeShape,
    /// Reference.
    pub reference: Option<ClosedForm>,
}

/// How a fracture run breaks units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// Per load step, remove every unit over its limit, re-solve, repeat (the paper's).
    All,
    /// Per load step, remove the most overstressed unit per re-solve.
    Critical,
    /// Sequentially linear: scale each state's solution to the next unit's failure.
    Event,
}

impl crate::names::Named for Strategy {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Strategy::All, "all"),
        (Strategy::Critical, "critical"),
        (Strategy::Event, "event"),
    ];
}
crate::deserialize_named!(Strategy);

/// The default number of load steps of a fracture run.
pub const DEFAULT_STEPS: usize = 100;
/// The most load steps a fracture run may ask for.
pub const MAX_STEPS: usize = 1_000_000;

/// A scene's fracture test (its `[fracture]` table, with `material.tensile_strength`).
#[derive(Clone, Debug, PartialEq)]
pub struct FractureSpec {
    /// Tensile strength `sigma_t`.
    pub tensile_strength: f64,
    /// Load steps from 0 to the prescribed displacement (`all`, `critical`).
    pub steps: usize,
    /// How units break.
    pub strategy: Strategy,
    /// The particles whose prescribed DOFs the load is measured at (`load_on`, a
    /// boundary part; default: every DOF with a nonzero prescribed value).
    pub load_on: Option<Vec<usize>>,
}

/// Run defaults a scene may set; the command line overrides them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Defaults {
    /// Methods to run.
    pub method: Option<crate::methods::MethodChoice>,
    /// hlsm layout.
    pub layout: Option<crate::methods::hlsm::Layout>,
    /// hlsm sub springs.
    pub subsprings: Option<usize>,
    /// PETSc options.
    pub petsc: Vec<String>,
    /// Solver preset (`--solver` overrides it).
    pub solver: Option<crate::presets::Solver>,
}

impl Scene {
    /// A scene with only a lattice and a material (no supports, loads or probes).
    pub fn new(name: &str, lattice: Lattice, material: Material) -> Self {
        let quality = crate::lattice::quality(&lattice);
        Scene {
            name: name.to_string(),
            description: String::new(),
            lattice,
            material,
            tensile_strength: None,
            fracture: None,
            fixed: vec![],
            forces: vec![],
            tractions: vec![],
            parts: BTreeMap::new(),
            probes: vec![],
            headline: None,
            reference: None,
            defaults: Defaults::default(),
            quality,
            calibration: Calibration::Lattice,
            recovery: crate::fields::Recovery::default(),
        }
    }

    /// The model of `method` on this scene: its material, its lattice's alpha, its
    /// spring calibration.
    pub fn model(&self, method: crate::methods::Method) -> crate::methods::Model {
        self.model_with(method, self.lattice.alpha2d())
    }

    /// [`Scene::model`] with the lattice's `alpha2d` given (measured before the lattice
    /// was split over the ranks).
    pub fn model_with(
        &self,
        method: crate::methods::Method,
        alpha2d: f64,
    ) -> crate::methods::Model {
        crate::methods::Model::new(method, self.material, alpha2d).calibrated(self.calibration)
    }
}

/// A complete elastic problem on a lattice.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Scene name.
    pub name: String,
    /// One line about it.
    pub description: String,
    /// The lattice.
    pub lattice: Lattice,
    /// The material.
    pub material: Material,
    /// Tensile strength for fracture, if given.
    pub tensile_strength: Option<f64>,
    /// The fracture test, for a scene with a `[fracture]` table.
    pub fracture: Option<FractureSpec>,
    /// Prescribed displacement components.
    pub fixed: Vec<Fixed>,
    /// Point forces.
    pub forces: Vec<PointForce>,
    /// Edge tractions.
    pub tractions: Vec<Traction>,
    /// Named boundary parts (boundary edges).
    pub parts: BTreeMap<String, Vec<[usize; 2]>>,
    /// Probes.
    pub probes: Vec<Probe>,
    /// Name of the point probe reported as the headline.
    pub headline: Option<String>,
    /// Closed form of the whole field (for the body error).
    pub reference: Option<ClosedForm>,
    /// Run defaults.
    pub defaults: Defaults,
    /// Mesh quality.
    pub quality: Quality,
    /// How piece springs are calibrated (lsm, hlsm).
    pub calibration: Calibration,
    /// Where hlsm's particle strains are evaluated.
    pub recovery: crate::fields::Recovery,
}

/// The scenes shipped in `meshes/`, built into the binary: `(name, file text)`.
pub const SHIPPED: [(&str, &str); 8] = [
    ("beam", include_str!("../../meshes/beam.toml")),
    ("plate_hole", include_str!("../../meshes/plate_hole.toml")),
    (
        "brazilian_disc",
        include_str!("../../meshes/brazilian_disc.toml"),
    ),
    ("crack_plate", include_str!("../../meshes/crack_plate.toml")),
    (
        "fracture_3pb",
        include_str!("../../meshes/fracture_3pb.toml"),
    ),
    (
        "fracture_3pb_platens",
        include_str!("../../meshes/fracture_3pb_platens.toml"),
    ),
    ("cantilever", include_str!("../../meshes/cantilever.toml")),
    (
        "tension_square",
        include_str!("../../meshes/tension_square.toml"),
    ),
];

/// The shipped beam at lattice size 2 (about 180 particles), for tests.
#[cfg(test)]
pub(crate) fn coarse_beam() -> Scene {
    let o = file::Overrides {
        lattice_size: Some(2.0),
        ..Default::default()
    };
    open("beam").unwrap().build(&o).unwrap()
}

/// The default scene.
pub const DEFAULT: &str = "beam";

/// Opens a shipped scene by name, or a scene file by path (anything ending in `.toml`).
pub fn open(name_or_path: &str) -> Result<file::SceneSource, String> {
    if let Some((name, text)) = SHIPPED.iter().find(|(n, _)| *n == name_or_path) {
        // No such file need exist where the run is: the text is the binary's.
        let source = format!("{name} (the built-in meshes/{name}.toml)");
        return file::SceneSource::parse(text, &source, std::path::Path::new("meshes"));
    }
    if name_or_path.ends_with(".toml") {
        return file::SceneSource::read(std::path::Path::new(name_or_path));
    }
    let names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
    Err(format!(
        "no scene '{name_or_path}' (shipped: {}; or give a .toml file)",
        names.join(", ")
    ))
}

#[cfg(test)]
mod tests;
