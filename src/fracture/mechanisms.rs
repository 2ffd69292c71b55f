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
use crate::methods::{Dof, Method, Model};
use crate::solve::constraints::Bodies;
use nalgebra::DMatrix;
// Ordered maps where the order reaches a number or a choice: every rank must take the
// same decisions, and a HashMap's order differs from process to process.
use std::collections::{BTreeMap, HashMap, HashSet};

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

    /// The DOFs to pin at 0 so that the matrix of the held `bodies`, constrained by the
    /// supports `fixed` and hlsm's strain pins, has no null vector made of the modes
    /// found and the bodies' rigid (and strain) modes.
    pub fn pins(
        &self,
        lattice: &Lattice,
        bodies: &Bodies,
        fixed: impl Iterator<Item = (usize, Dof)>,
    ) -> Vec<(usize, Dof)> {
        let bs = self.method.dofs_per_particle();
        let mut prescribed: HashSet<usize> = fixed
            .filter(|&(p, _)| !bodies.is_loose(p))
            .map(|(p, c)| p * bs + c.index())
            .collect();
        if self.method.has_strain_dofs() {
            for p in bodies.firsts() {
                prescribed.extend([p * bs + Dof::Exx.index(), p * bs + Dof::Eyy.index()]);
            }
        }
        // Each mode's part in each held body (K does not couple bodies, so each part is a
        // mode of its own).
        let mut parts: BTreeMap<usize, Vec<Mode>> = BTreeMap::new();
        for mode in &self.span.modes {
            let mut by_body: BTreeMap<usize, Mode> = BTreeMap::new();
            for &(d, x) in mode {
                let b = bodies.of[d / bs];
                if !bodies.loose[b] {
                    by_body.entry(b).or_default().push((d, x));
                }
            }
            for (b, part) in by_body {
                parts.entry(b).or_default().push(part);
            }
        }
        if parts.is_empty() {
            return Vec::new();
        }
        let mut members: HashMap<usize, Vec<usize>> =
            parts.keys().map(|&b| (b, Vec::new())).collect();
        for (p, b) in bodies.of.iter().enumerate() {
            if let Some(m) = members.get_mut(b) {
                m.push(p);
            }
        }
        let mut bodies: Vec<usize> = parts.keys().copied().collect();
        bodies.sort_unstable();
        let mut out = Vec::new();
        for b in bodies {
            let body = Body::new(
                lattice,
                &members[&b],
                bs,
                self.method.has_strain_dofs(),
                &parts[&b],
            );
            out.extend(body.pins(&prescribed, self.method.dofs()));
        }
        out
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

/// A held body's modes without energy over its DOFs (`index in the body * bs +
/// component`): its rigid motions, hlsm's strain modes and the mechanisms' parts in it,
/// independent. The rigid and strain modes are dense columns; the parts are sparse ones,
/// unless they could depend on the rigid modes (the body has fewer than two particles
/// outside them), when everything is dense and made orthonormal.
struct Body<'a> {
    members: &'a [usize],
    /// Per member: its distance from the body's centroid, and whether a mechanism moves it.
    place: Vec<(bool, f64)>,
    bs: usize,
    dense: Vec<Vec<f64>>,
    sparse: Vec<Mode>,
}

impl<'a> Body<'a> {
    fn new(
        lattice: &Lattice,
        members: &'a [usize],
        bs: usize,
        strain: bool,
        parts: &[Mode],
    ) -> Self {
        let index: HashMap<usize, usize> =
            members.iter().enumerate().map(|(i, &p)| (p, i)).collect();
        let local = |part: &Mode| -> Mode {
            let mut m: Mode = part
                .iter()
                .map(|&(d, x)| (index[&(d / bs)] * bs + d % bs, x))
                .collect();
            m.sort_unstable_by_key(|e| e.0);
            m
        };
        let touched: HashSet<usize> = parts.iter().flatten().map(|&(d, _)| d / bs).collect();
        let (dense, centre) = rigid_modes(lattice, members, bs, strain);
        let place = members
            .iter()
            .map(|&p| {
                (
                    touched.contains(&p),
                    crate::geom::dist(lattice.points[p], centre),
                )
            })
            .collect();
        let mut body = Body {
            members,
            place,
            bs,
            dense,
            sparse: Vec::new(),
        };
        if members.len() >= touched.len() + 2 {
            // A rigid (or strain) mode that vanishes outside the parts, at two particles
            // or more, is zero: the parts are independent of the rigid modes.
            let mut span = Span::default();
            for part in parts {
                span.add(local(part));
            }
            body.sparse = span.modes;
        } else {
            let n = members.len() * bs;
            let mut columns = std::mem::take(&mut body.dense);
            for part in parts {
                let mut c = vec![0.0; n];
                local(part).into_iter().for_each(|(i, x)| c[i] = x);
                columns.push(c);
            }
            body.dense = orthonormal(columns);
        }
        body
    }

    fn columns(&self) -> usize {
        self.dense.len() + self.sparse.len()
    }

    /// Column `j` at DOF `i`.
    fn value(&self, j: usize, i: usize) -> f64 {
        match self.dense.get(j) {
            Some(c) => c[i],
            None => {
                let m = &self.sparse[j - self.dense.len()];
                m.binary_search_by_key(&i, |e| e.0).map_or(0.0, |k| m[k].1)
            }
        }
    }

    /// `sum_j y_j column_j` over the body's DOFs, without the zero weights' columns.
    fn combine(&self, y: &[f64]) -> BTreeMap<usize, f64> {
        let mut v = BTreeMap::new();
        for (c, &w) in self.dense.iter().zip(y).filter(|(_, w)| **w != 0.0) {
            for (i, a) in c.iter().enumerate() {
                *v.entry(i).or_insert(0.0) += w * a;
            }
        }
        let sparse = self.sparse.iter().zip(&y[self.dense.len()..]);
        for (m, &w) in sparse.filter(|(_, w)| **w != 0.0) {
            m.iter()
                .for_each(|&(i, a)| *v.entry(i).or_insert(0.0) += w * a);
        }
        v
    }

    /// One DOF per null vector of the body's constrained matrix (the combinations of
    /// the columns that vanish on the `prescribed` DOFs), chosen by [`Body::pin_of`] once
    /// the vectors before it are eliminated there.
    fn pins(&self, prescribed: &HashSet<usize>, dofs: &[Dof]) -> Vec<(usize, Dof)> {
        let bs = self.bs;
        let fixed = |i: usize| prescribed.contains(&(self.members[i / bs] * bs + i % bs));
        let rows: Vec<usize> = (0..self.members.len() * bs).filter(|&i| fixed(i)).collect();
        // A sparse column that vanishes on every prescribed DOF is a null vector by
        // itself (and stays sparse); the others combine, through the SVD of their values
        // there: null(C) = null(C_rest) + the zero columns.
        let zero = |j: usize| {
            j >= self.dense.len() && rows.iter().all(|&r| self.value(j, r).abs() <= NULL)
        };
        let (alone, rest): (Vec<usize>, Vec<usize>) = (0..self.columns()).partition(|&j| zero(j));
        let mut nulls: Vec<BTreeMap<usize, f64>> = alone
            .iter()
            .map(|&j| self.sparse[j - self.dense.len()].iter().copied().collect())
            .collect();
        let k = rest.len();
        let c = DMatrix::from_fn(rows.len().max(k), k, |i, j| {
            rows.get(i).map_or(0.0, |&r| self.value(rest[j], r))
        });
        let svd = c.svd(false, true);
        let v_t = svd.v_t.expect("asked for");
        for s in (0..k).filter(|&s| svd.singular_values[s] <= NULL) {
            let mut y = vec![0.0; self.columns()];
            rest.iter()
                .zip(v_t.row(s).iter())
                .for_each(|(&j, &w)| y[j] = w);
            nulls.push(self.combine(&y));
        }
        // Sparse ones first: eliminating a sparse pivot touches few entries.
        nulls.sort_by_key(BTreeMap::len);
        let mut out = Vec::new();
        for j in 0..nulls.len() {
            let (head, tail) = nulls.split_at_mut(j + 1);
            let pivot = &head[j];
            let pick = self.pin_of(pivot, &fixed);
            for other in tail {
                let f = other.get(&pick).copied().unwrap_or(0.0) / pivot[&pick];
                if f != 0.0 {
                    for (&i, &p) in pivot {
                        *other.entry(i).or_insert(0.0) -= f * p;
                    }
                }
            }
            out.push((self.members[pick / bs], dofs[pick % bs]));
        }
        out
    }
}

impl Body<'_> {
    /// Where to pin the null vector `v`: among its DOFs of at least half its largest
    /// component (a safe pivot), one no mechanism moves (a support in sound lattice, not
    /// a soft spot that would slow the solver), nearest the centroid.
    fn pin_of(&self, v: &BTreeMap<usize, f64>, fixed: &impl Fn(usize) -> bool) -> usize {
        let free = || v.iter().filter(|(&i, _)| !fixed(i));
        let top = free().fold(0.0f64, |m, (_, x)| m.max(x.abs()));
        let key = |i: usize| self.place[i / self.bs];
        free()
            .filter(|(_, x)| x.abs() >= 0.5 * top && top > 0.0)
            .map(|(&i, _)| i)
            .min_by(|&a, &b| {
                let (ka, kb) = (key(a), key(b));
                ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1)).then(a.cmp(&b))
            })
            .expect("a nonzero null vector")
    }
}

/// The rigid motions of the particles `members` (translations, a rotation about their
/// centroid scaled by their radius) and, with `strain`, the uniform strain modes; and
/// the centroid.
fn rigid_modes(
    lattice: &Lattice,
    members: &[usize],
    bs: usize,
    strain: bool,
) -> (Vec<Vec<f64>>, Point) {
    let count = members.len() as f64;
    let sum = members.iter().fold([0.0, 0.0], |s, &p| {
        [s[0] + lattice.points[p][0], s[1] + lattice.points[p][1]]
    });
    let centre = [sum[0] / count, sum[1] / count];
    let r = members
        .iter()
        .map(|&p| crate::geom::dist(lattice.points[p], centre))
        .fold(f64::MIN_POSITIVE, f64::max);
    let column = |f: &dyn Fn(usize, usize) -> f64| -> Vec<f64> {
        members
            .iter()
            .flat_map(|&p| (0..bs).map(move |k| (p, k)))
            .map(|(p, k)| f(p, k))
            .collect()
    };
    let unit = |dof: Dof| column(&move |_, k| if k == dof.index() { 1.0 } else { 0.0 });
    let mut modes = vec![
        unit(Dof::Ux),
        unit(Dof::Uy),
        column(&|p, k| {
            let [x, y] = lattice.points[p];
            match k {
                0 => -(y - centre[1]) / r,
                1 => (x - centre[0]) / r,
                _ => 0.0,
            }
        }),
    ];
    if strain {
        modes.push(unit(Dof::Exx));
        modes.push(unit(Dof::Eyy));
    }
    (modes, centre)
}

/// `columns` made orthonormal in order, without those that depend on the ones before.
fn orthonormal(columns: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(columns.len());
    for mut c in columns {
        let before = c.iter().map(|x| x * x).sum::<f64>().sqrt();
        for _ in 0..2 {
            for q in &basis {
                let dot: f64 = q.iter().zip(&c).map(|(a, b)| a * b).sum();
                c.iter_mut().zip(q).for_each(|(x, a)| *x -= dot * a);
            }
        }
        let norm = c.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > NEW * before {
            c.iter_mut().for_each(|x| *x /= norm);
            basis.push(c);
        }
    }
    basis
}

#[cfg(test)]
mod tests;
