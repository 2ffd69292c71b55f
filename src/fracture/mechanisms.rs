//! Mechanisms of a damaged lattice: displacement modes that the remaining bond pieces
//! leave without energy and the supports do not stop. Left in, they make the matrix
//! singular: CG may still converge on a consistent load, but the displacements are then
//! arbitrary along them, and an exact solve of any part of the lattice that contains one
//! fails.
//!
//! Breaking only removes energy, so a mode without energy stays without it: the modes
//! found are kept, and each breaking searches the particles near the broken unit for new
//! ones, with the stiffness restricted to a zone [`RINGS`] rings of particles wide around
//! the unit's triangles (the zone's outside held still). A mode without energy there has
//! none in the whole lattice, because K is positive semidefinite. Per held body, the modes
//! combine with the body's rigid motions (and hlsm's two strain modes, formulation trap
//! 1): the combinations that vanish on the prescribed DOFs are the null vectors of the
//! constrained matrix. A support that a crack has cut off, for instance, leaves the whole
//! body free to slide. Each such null vector `n` is pinned at one DOF, its largest, at 0:
//! `K n = 0`, and the load does no work on `n` (the scene's loads act on held parts), so
//! the pin removes it and changes no other value.

use crate::geom::Point;
use crate::lattice::Lattice;
use crate::methods::{Method, Model};
use nalgebra::DMatrix;
// Ordered maps where the order reaches a number or a choice: every rank must take the
// same decisions, and a HashMap's order differs from process to process.
use std::collections::{BTreeMap, HashMap};

/// An eigenvalue of a zone's stiffness below this fraction of the zone's largest belongs
/// to a mechanism.
pub const MECHANISM: f64 = 1e-10;
/// Rings of particles around a broken unit's triangles searched for new mechanisms.
pub const RINGS: usize = 2;
/// A mode whose part outside the span of the modes known has less norm than this (of 1)
/// is not new.
const NEW: f64 = 1e-6;
/// Entries of a mode below this are rounding.
const ROUNDING: f64 = 1e-13;
/// A singular value of the prescribed DOFs' view of a body's modes (orthonormal or unit
/// columns) below this is a null vector.
const NULL: f64 = 1e-8;

/// A mode over a few DOFs: `(particle * bs + component, value)`, sorted by DOF.
pub type Mode = Vec<(usize, f64)>;

/// A zone searched for modes: its particles (original numbers, ascending) and the
/// triangles with an intact piece that touch them, ascending. Particles of bodies no
/// support holds, which leave the solve, are left out: no intact piece couples them to
/// the held ones, and their own free motions, a few per fragment, are no mechanisms of
/// the solve (taken in, a run that shattered its lattice kept thousands of them and
/// searched for minutes).
#[derive(Clone, Debug, PartialEq)]
pub struct Zone {
    /// The zone's particles.
    pub particles: Vec<usize>,
    /// The triangles whose stiffness reaches them.
    pub triangles: Vec<ZoneTriangle>,
}

/// A triangle of a [`Zone`].
#[derive(Clone, Debug, PartialEq)]
pub struct ZoneTriangle {
    /// Its original number.
    pub number: usize,
    /// Its corners (original numbers) and their points.
    pub corners: [usize; 3],
    /// The corners' points.
    pub points: [Point; 3],
    /// Its intact pieces.
    pub intact: [bool; 3],
}

impl Zone {
    /// The particles of `seed` and [`RINGS`] rings of neighbours around them in a whole
    /// `lattice` (every triangle counts as a neighbour, broken or not), without those
    /// for which `loose` holds, and the triangles with a piece `intact` that touch them.
    pub fn of_lattice(
        lattice: &Lattice,
        triangles_of: &[Vec<usize>],
        intact: &[[bool; 3]],
        seed: &[usize],
        loose: impl Fn(usize) -> bool,
    ) -> Self {
        let triangle = |t: usize| {
            let corners = lattice.triangles[t];
            ZoneTriangle {
                number: t,
                corners,
                points: corners.map(|p| lattice.points[p]),
                intact: intact[t],
            }
        };
        Zone::around(seed, |p| &triangles_of[p][..], triangle, loose)
    }

    /// [`Zone::of_lattice`] from the triangles at each particle (`at`, original numbers)
    /// and each triangle's data (`triangle`), wherever they come from.
    pub fn around<'t>(
        seed: &[usize],
        at: impl Fn(usize) -> &'t [usize],
        triangle: impl Fn(usize) -> ZoneTriangle,
        loose: impl Fn(usize) -> bool,
    ) -> Self {
        let mut particles = rings(seed, |p| at(p).iter().flat_map(|&t| triangle(t).corners));
        particles.retain(|&p| !loose(p));
        let mut triangles: Vec<usize> = particles
            .iter()
            .flat_map(|&p| at(p).iter().copied())
            .collect();
        triangles.sort_unstable();
        triangles.dedup();
        let triangles = triangles
            .into_iter()
            .map(triangle)
            .filter(|t| t.intact != [false; 3])
            .collect();
        Zone {
            particles,
            triangles,
        }
    }
}

/// The particles of `seed` and [`RINGS`] rings of neighbours around them (`corners_of`
/// a particle: the corners of its triangles), ascending.
pub fn rings<I: IntoIterator<Item = usize>>(
    seed: &[usize],
    corners_of: impl Fn(usize) -> I,
) -> Vec<usize> {
    let mut zone: Vec<usize> = seed.to_vec();
    zone.sort_unstable();
    zone.dedup();
    for _ in 0..RINGS {
        let ring: Vec<usize> = zone.iter().flat_map(|&p| corners_of(p)).collect();
        zone.extend(ring);
        zone.sort_unstable();
        zone.dedup();
    }
    zone
}

/// The mechanisms found so far in one lattice for one method.
#[derive(Clone, Debug)]
pub struct Mechanisms {
    method: Method,
    /// Modes without energy in the unconstrained stiffness.
    span: Span,
}

/// Orthonormal sparse modes.
#[derive(Clone, Debug, Default)]
struct Span {
    modes: Vec<Mode>,
    /// For each DOF, the modes that touch it.
    touching: HashMap<usize, Vec<usize>>,
}

impl Mechanisms {
    /// None found yet.
    pub fn new(method: Method) -> Self {
        Mechanisms {
            method,
            span: Span::default(),
        }
    }

    /// The independent modes without energy found so far.
    pub fn count(&self) -> usize {
        self.span.modes.len()
    }

    /// Searches the zones around `seeds` (per broken unit, the particles of its
    /// triangles) of a whole `lattice` for new modes without energy, with the pieces
    /// `intact` (per triangle) and the bodies `loose` says are loose: the tests'
    /// reference (a run searches the zones gathered from the ranks,
    /// `fracture::part_zones`).
    #[cfg(test)]
    pub fn search(
        &mut self,
        lattice: &Lattice,
        model: &Model,
        intact: &[[bool; 3]],
        triangles_of: &[Vec<usize>],
        seeds: &[Vec<usize>],
        loose: impl Fn(usize) -> bool,
    ) {
        for seed in seeds {
            let zone = Zone::of_lattice(lattice, triangles_of, intact, seed, &loose);
            for mode in self.zone_modes(model, &zone) {
                self.add(mode);
            }
        }
    }

    /// Keeps the part of `mode` outside the span of the modes found, if it is new.
    pub fn add(&mut self, mode: Mode) {
        self.span.add(mode);
    }

    /// The modes without energy of the stiffness restricted to `zone`: the eigenvectors
    /// of its eigenvalues near 0. Where the zone's stiffness is indefinite (negative
    /// springs: lsm and hlsm above nu = 1/3 in plane stress, 1/4 in plane strain), energy
    /// no longer tells a null vector, and its negative eigenvalues are none: there the
    /// modes are the null vectors of the zone's columns of K over all the rows they
    /// reach (the zone and one ring more), which are null vectors of K whatever its sign.
    /// (Taking the negative eigenvalues as modes made a 742-particle fracture run at nu =
    /// 0.45 search for minutes.)
    pub fn zone_modes(&self, model: &Model, zone: &Zone) -> Vec<Mode> {
        let bs = self.method.dofs_per_particle();
        let (triangles, zone) = (&zone.triangles, &zone.particles);
        if zone.is_empty() {
            return Vec::new();
        }
        let mut row: HashMap<usize, usize> =
            zone.iter().enumerate().map(|(i, &p)| (p, i)).collect();
        // The ring the zone's columns reach, after the zone's own rows.
        for t in triangles {
            for &p in &t.corners {
                let next = row.len();
                row.entry(p).or_insert(next);
            }
        }
        let n = zone.len() * bs;
        // K's columns of the zone over the rows of the zone and its ring.
        let mut k = DMatrix::<f64>::zeros(row.len() * bs, n);
        for t in triangles {
            let kt = model.triangle_matrix(&crate::geom::Triangle::new(t.points), t.intact);
            for (a, pa) in t.corners.iter().enumerate() {
                let la = row[pa];
                for (b, pb) in t.corners.iter().enumerate() {
                    let lb = row[pb];
                    if lb >= zone.len() {
                        continue;
                    }
                    for i in 0..bs {
                        for j in 0..bs {
                            k[(la * bs + i, lb * bs + j)] += kt[(a * bs + i, b * bs + j)];
                        }
                    }
                }
            }
        }
        // Scaled by the diagonal (D^-1/2 K D^-1/2), so that the threshold does not depend
        // on the units: hlsm's strain DOFs are stiffer than its displacements by about the
        // squared bond length. A DOF with no stiffness at all keeps scale 1.
        let mut scale: Vec<f64> = (0..n)
            .map(|i| {
                let d = k[(i, i)];
                if d > 0.0 {
                    1.0 / d.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        let eig = DMatrix::from_fn(n, n, |i, j| scale[i] * k[(i, j)] * scale[j]).symmetric_eigen();
        let top = eig.eigenvalues.iter().fold(0.0f64, |m, &v| m.max(v));
        let bottom = eig.eigenvalues.iter().fold(0.0f64, |m, &v| m.min(v));
        let vectors: Vec<Vec<f64>> = if bottom >= -MECHANISM * top {
            (0..n)
                .filter(|&c| eig.eigenvalues[c] <= MECHANISM * top)
                .map(|c| eig.eigenvectors.column(c).iter().copied().collect())
                .collect()
        } else {
            // A diagonal near 0 or below makes the diagonal scaling meaningless: the
            // columns are scaled to unit length instead.
            for (j, s) in scale.iter_mut().enumerate() {
                let norm = k.column(j).norm();
                *s = if norm > 0.0 { 1.0 / norm } else { 1.0 };
            }
            let columns = DMatrix::from_fn(row.len() * bs, n, |i, j| k[(i, j)] * scale[j]);
            let svd = columns.svd(false, true);
            let v_t = svd.v_t.expect("asked for");
            let largest = svd.singular_values.iter().fold(0.0f64, |m, &v| m.max(v));
            (0..n)
                .filter(|&c| svd.singular_values[c] <= MECHANISM * largest)
                .map(|c| v_t.row(c).iter().copied().collect())
                .collect()
        };
        vectors
            .into_iter()
            .map(|y| {
                let e: Vec<f64> = (0..n).map(|i| scale[i] * y[i]).collect();
                let norm = e.iter().map(|x| x * x).sum::<f64>().sqrt();
                let mut mode: Mode = (0..n)
                    .filter(|&i| (e[i] / norm).abs() > ROUNDING)
                    .map(|i| (zone[i / bs] * bs + i % bs, e[i] / norm))
                    .collect();
                mode.sort_unstable_by_key(|m| m.0);
                mode
            })
            .collect()
    }
}

impl Span {
    /// Keeps the part of `mode` outside the span of the known modes, if it is new.
    fn add(&mut self, mode: Mode) {
        let mut v: BTreeMap<usize, f64> = mode.into_iter().collect();
        // Twice, for orthogonality to rounding.
        for _ in 0..2 {
            let mut near: Vec<usize> = v
                .keys()
                .filter_map(|d| self.touching.get(d))
                .flatten()
                .copied()
                .collect();
            near.sort_unstable();
            near.dedup();
            for m in near {
                let q = &self.modes[m];
                let dot: f64 = q.iter().map(|(d, x)| x * v.get(d).unwrap_or(&0.0)).sum();
                for (d, x) in q {
                    *v.entry(*d).or_insert(0.0) -= dot * x;
                }
            }
        }
        let norm = v.values().map(|x| x * x).sum::<f64>().sqrt();
        if norm <= NEW {
            return;
        }
        let mut mode: Mode = v
            .into_iter()
            .map(|(d, x)| (d, x / norm))
            .filter(|(_, x)| x.abs() > ROUNDING)
            .collect();
        mode.sort_unstable_by_key(|m| m.0);
        let id = self.modes.len();
        for (d, _) in &mode {
            self.touching.entry(*d).or_default().push(id);
        }
        self.modes.push(mode);
    }
}

pub mod pins;

#[cfg(test)]
mod tests;
