//! The DOFs to pin against the null vectors of a held body: the combinations of its
//! rigid (and strain) modes and the mechanisms' parts in it that vanish on its
//! prescribed DOFs. A body's particles may be spread over ranks: each rank holds the
//! null vectors' entries at its own particles, and the ranks agree through a [`Share`]
//! on the largest entry, the pivot and its values, so the pins are those of one rank
//! holding the whole body, bit for bit.

use super::{Mechanisms, Mode, Span, NEW, NULL};
use crate::geom::{dist, FixedPoint, Point};
use crate::lattice::Lattice;
use crate::methods::{Dof, Method};
use crate::scenes::held::{self, Shape};
use crate::solve::constraints::Bodies;
use nalgebra::DMatrix;
use std::cmp::Ordering;
use std::collections::{BTreeMap, HashMap, HashSet};

/// Where a null vector may be pinned, in the order of preference: a DOF no mechanism
/// moves first (`true` if one does), then the distance of its particle from the body's
/// centroid, then the DOF (`particle * bs + component`).
pub type Candidate = (bool, f64, usize);

/// The order of [`Candidate`]s, the least preferred last.
pub fn preference(a: &Candidate, b: &Candidate) -> Ordering {
    a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2))
}

/// What the ranks agree on while they pin a body. Every rank calls each method in the
/// same order, whether it holds particles of the body or not.
pub trait Share {
    /// This rank.
    fn rank(&self) -> usize;
    /// The sums of `xs` over the ranks.
    fn sums(&self, xs: &[u64]) -> Vec<u64>;
    /// The largest `x` of the ranks.
    fn max(&self, x: f64) -> f64;
    /// The least candidate of the ranks (by [`preference`]) and the rank it is from.
    fn least(&self, mine: Option<Candidate>) -> Option<(Candidate, usize)>;
    /// The `values` of rank `owner` (every rank passes as many).
    fn from(&self, owner: usize, values: Vec<f64>) -> Vec<f64>;
}

/// One rank that holds the whole body.
pub struct Alone;

impl Share for Alone {
    fn rank(&self) -> usize {
        0
    }
    fn sums(&self, xs: &[u64]) -> Vec<u64> {
        xs.to_vec()
    }
    fn max(&self, x: f64) -> f64 {
        x
    }
    fn least(&self, mine: Option<Candidate>) -> Option<(Candidate, usize)> {
        mine.map(|c| (c, 0))
    }
    fn from(&self, _: usize, values: Vec<f64>) -> Vec<f64> {
        values
    }
}

/// A held body that modes reach, as a rank sees it.
#[derive(Clone, Debug)]
pub struct BodyData {
    /// The body's particles this rank holds (original numbers, ascending), and their
    /// points.
    pub members: Vec<(usize, Point)>,
    /// How many particles the whole body has.
    pub count: usize,
    /// The whole body's centroid and radius.
    pub shape: Shape,
    /// The whole body's prescribed DOFs (`particle * bs + component`), ascending, with
    /// their particles' points.
    pub rows: Vec<(usize, Point)>,
    /// The modes' parts in the body (DOFs as in `rows`).
    pub parts: Vec<Mode>,
}

/// Whether a body of `count` particles must be held whole by every rank to pin it: its
/// modes' `parts` leave fewer than two particles outside them (`bs` DOFs per particle),
/// so they may depend on the rigid modes, and all columns are made orthonormal together.
pub fn needs_whole(count: usize, parts: &[Mode], bs: usize) -> bool {
    count < touched(parts, bs).len() + 2
}

/// The particles the `parts` move.
fn touched(parts: &[Mode], bs: usize) -> HashSet<usize> {
    parts.iter().flatten().map(|&(d, _)| d / bs).collect()
}

impl Mechanisms {
    /// The DOFs to pin at 0 so that the matrix of the held `bodies` of a whole
    /// `lattice`, constrained by the supports `fixed` and hlsm's strain pins, has no null
    /// vector made of the modes found and the bodies' rigid (and strain) modes: one
    /// rank's pins, which the ranks' (`fracture::part_pins`) are checked against.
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
        let parts = self.parts(|p| Some(bodies.of[p]).filter(|&b| !bodies.loose[b]));
        let mut members: HashMap<usize, Vec<usize>> =
            parts.keys().map(|&b| (b, Vec::new())).collect();
        for (p, b) in bodies.of.iter().enumerate() {
            if let Some(m) = members.get_mut(b) {
                m.push(p);
            }
        }
        let scale = FixedPoint::for_extent(held::extent(&lattice.points));
        let mut out = Vec::new();
        for (b, parts) in parts {
            let members: Vec<(usize, Point)> = members[&b]
                .iter()
                .map(|&p| (p, lattice.points[p]))
                .collect();
            let rows = members
                .iter()
                .flat_map(|&(p, at)| (0..bs).map(move |k| (p * bs + k, at)))
                .filter(|(d, _)| prescribed.contains(d))
                .collect();
            let data = BodyData {
                count: members.len(),
                shape: shape(&scale, &members),
                members,
                rows,
                parts,
            };
            out.extend(body_pins(data, self.method, &Alone));
        }
        out
    }

    /// Each mode's part in each body that `body_of` gives a particle (none: loose), by
    /// body, ascending. K does not couple bodies, so each part is a mode of its own.
    pub fn parts(&self, body_of: impl Fn(usize) -> Option<usize>) -> BTreeMap<usize, Vec<Mode>> {
        let bs = self.method.dofs_per_particle();
        let mut parts: BTreeMap<usize, Vec<Mode>> = BTreeMap::new();
        for mode in &self.span.modes {
            let mut by_body: BTreeMap<usize, Mode> = BTreeMap::new();
            for &(d, x) in mode {
                if let Some(b) = body_of(d / bs) {
                    by_body.entry(b).or_default().push((d, x));
                }
            }
            for (b, part) in by_body {
                parts.entry(b).or_default().push(part);
            }
        }
        parts
    }

    /// The modes found, orthonormal.
    pub fn modes(&self) -> &[Mode] {
        &self.span.modes
    }

    /// The method they are modes of.
    pub fn method(&self) -> Method {
        self.method
    }
}

/// The centroid (summed in fixed point, as `fracture::part_bodies::shapes` sums it) and
/// radius of the particles `members`.
fn shape(scale: &FixedPoint, members: &[(usize, Point)]) -> Shape {
    let mut sum = [0i128; 2];
    for (_, p) in members {
        sum[0] += scale.of(p[0]);
        sum[1] += scale.of(p[1]);
    }
    let centre = held::centroid(scale, sum, members.len() as u64);
    let radius = members
        .iter()
        .fold(0.0f64, |r, &(_, p)| r.max(dist(p, centre)));
    Shape { centre, radius }
}

/// The pins of one body (`particle`, component), in the order they are chosen.
pub fn body_pins(data: BodyData, method: Method, share: &impl Share) -> Vec<(usize, Dof)> {
    Body::new(data, method).pins(share)
}

/// A held body's modes without energy: its rigid motions (translations, a rotation
/// about the centroid scaled by the radius), hlsm's strain modes and the mechanisms'
/// parts in it, independent. The rigid and strain modes are formulas of the points; the
/// parts are sparse columns, unless they could depend on the rigid modes
/// ([`needs_whole`]), when everything is explicit, dense and orthonormal.
struct Body {
    data: BodyData,
    /// Per member: whether a mechanism moves it, and its distance from the centroid.
    place: Vec<(bool, f64)>,
    bs: usize,
    dofs: &'static [Dof],
    /// The rigid and strain modes, as formulas or explicit (over the members' DOFs).
    dense: Dense,
    sparse: Vec<Mode>,
}

enum Dense {
    /// The rigid modes, then with strain DOFs the two strain modes.
    Rigid(usize),
    Explicit(Vec<Vec<f64>>),
}

impl Body {
    fn new(mut data: BodyData, method: Method) -> Self {
        let bs = method.dofs_per_particle();
        let touched = touched(&data.parts, bs);
        let centre = data.shape.centre;
        let place = data
            .members
            .iter()
            .map(|&(p, at)| (touched.contains(&p), dist(at, centre)))
            .collect();
        let rigid = if method.has_strain_dofs() { 5 } else { 3 };
        let whole = needs_whole(data.count, &data.parts, bs);
        let parts = std::mem::take(&mut data.parts);
        let mut body = Body {
            data,
            place,
            bs,
            dofs: method.dofs(),
            dense: Dense::Rigid(rigid),
            sparse: Vec::new(),
        };
        if !whole {
            // A rigid (or strain) mode that vanishes outside the parts, at two particles
            // or more, is zero: the parts are independent of the rigid modes.
            let mut span = Span::default();
            for part in parts {
                span.add(part);
            }
            body.sparse = span.modes;
        } else {
            assert_eq!(body.data.members.len(), body.data.count, "held whole");
            let sites = body.sites().collect::<Vec<_>>();
            let mut columns: Vec<Vec<f64>> = (0..rigid)
                .map(|j| sites.iter().map(|&(d, at)| body.rigid(j, d, at)).collect())
                .collect();
            for part in parts {
                let mut c = vec![0.0; sites.len()];
                part.into_iter()
                    .for_each(|(d, x)| c[body.index(d).expect("a member")] = x);
                columns.push(c);
            }
            body.dense = Dense::Explicit(orthonormal(columns));
        }
        body
    }

    /// The DOFs this rank holds, ascending, with their particles' points.
    fn sites(&self) -> impl Iterator<Item = (usize, Point)> + '_ {
        let bs = self.bs;
        let members = self.data.members.iter();
        members.flat_map(move |&(p, at)| (0..bs).map(move |k| (p * bs + k, at)))
    }

    /// The position of DOF `d` among the [`Body::sites`], if this rank holds it.
    fn index(&self, d: usize) -> Option<usize> {
        let at = self
            .data
            .members
            .binary_search_by_key(&(d / self.bs), |m| m.0);
        at.ok().map(|i| i * self.bs + d % self.bs)
    }

    fn dense_len(&self) -> usize {
        match &self.dense {
            Dense::Rigid(n) => *n,
            Dense::Explicit(c) => c.len(),
        }
    }

    fn columns(&self) -> usize {
        self.dense_len() + self.sparse.len()
    }

    /// Rigid (or strain) mode `j` at DOF `d` of a particle at `at`.
    fn rigid(&self, j: usize, d: usize, at: Point) -> f64 {
        let (c, r) = (self.data.shape.centre, self.data.shape.radius);
        let r = r.max(f64::MIN_POSITIVE);
        let k = d % self.bs;
        let unit = |dof: Dof| if k == dof.index() { 1.0 } else { 0.0 };
        match j {
            0 => unit(Dof::Ux),
            1 => unit(Dof::Uy),
            2 => match k {
                0 => -(at[1] - c[1]) / r,
                1 => (at[0] - c[0]) / r,
                _ => 0.0,
            },
            3 => unit(Dof::Exx),
            _ => unit(Dof::Eyy),
        }
    }

    /// Column `j` at DOF `d` of a particle at `at`.
    fn value(&self, j: usize, d: usize, at: Point) -> f64 {
        match &self.dense {
            Dense::Rigid(n) if j < *n => self.rigid(j, d, at),
            Dense::Explicit(c) if j < c.len() => c[j][self.index(d).expect("a member")],
            _ => {
                let m = &self.sparse[j - self.dense_len()];
                m.binary_search_by_key(&d, |e| e.0).map_or(0.0, |k| m[k].1)
            }
        }
    }

    /// `sum_j y_j column_j` at the DOFs this rank holds, without the zero weights'
    /// columns.
    fn combine(&self, y: &[f64]) -> BTreeMap<usize, f64> {
        let mut v = BTreeMap::new();
        let n = self.dense_len();
        if y[..n].iter().any(|&w| w != 0.0) {
            for (d, at) in self.sites() {
                let e = v.entry(d).or_insert(0.0);
                for (j, &w) in y[..n].iter().enumerate().filter(|(_, w)| **w != 0.0) {
                    *e += w * self.value(j, d, at);
                }
            }
        }
        let sparse = self.sparse.iter().zip(&y[n..]);
        for (m, &w) in sparse.filter(|(_, w)| **w != 0.0) {
            for &(d, a) in m.iter().filter(|e| self.index(e.0).is_some()) {
                *v.entry(d).or_insert(0.0) += w * a;
            }
        }
        v
    }

    fn prescribed(&self, d: usize) -> bool {
        self.data.rows.binary_search_by_key(&d, |r| r.0).is_ok()
    }

    /// One DOF per null vector of the body's constrained matrix (the combinations of
    /// the columns that vanish on the prescribed DOFs), chosen by [`Body::pin_of`] once
    /// the vectors before it are eliminated there.
    fn pins(&self, share: &impl Share) -> Vec<(usize, Dof)> {
        let (bs, rows, n) = (self.bs, &self.data.rows, self.dense_len());
        // A sparse column that vanishes on every prescribed DOF is a null vector by
        // itself (and stays sparse); the others combine, through the SVD of their values
        // there: null(C) = null(C_rest) + the zero columns.
        let zero = |j: usize| {
            j >= n
                && rows
                    .iter()
                    .all(|&(r, at)| self.value(j, r, at).abs() <= NULL)
        };
        let (alone, rest): (Vec<usize>, Vec<usize>) = (0..self.columns()).partition(|&j| zero(j));
        let mut nulls: Vec<BTreeMap<usize, f64>> = alone
            .iter()
            .map(|&j| {
                let m = self.sparse[j - n].iter();
                m.filter(|e| self.index(e.0).is_some()).copied().collect()
            })
            .collect();
        let k = rest.len();
        let c = DMatrix::from_fn(rows.len().max(k), k, |i, j| {
            rows.get(i)
                .map_or(0.0, |&(r, at)| self.value(rest[j], r, at))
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
        let lens: Vec<u64> = nulls.iter().map(|v| v.len() as u64).collect();
        let mut by_len: Vec<(u64, BTreeMap<usize, f64>)> =
            share.sums(&lens).into_iter().zip(nulls).collect();
        by_len.sort_by_key(|e| e.0);
        let mut nulls: Vec<BTreeMap<usize, f64>> = by_len.into_iter().map(|e| e.1).collect();
        let mut out = Vec::new();
        for j in 0..nulls.len() {
            let (head, tail) = nulls.split_at_mut(j + 1);
            let pivot = &head[j];
            let (pick, owner) = self.pin_of(pivot, share);
            let mut f = vec![0.0; tail.len()];
            if share.rank() == owner {
                for (f, other) in f.iter_mut().zip(tail.iter()) {
                    *f = other.get(&pick).copied().unwrap_or(0.0) / pivot[&pick];
                }
            }
            for (other, f) in tail.iter_mut().zip(share.from(owner, f)) {
                if f != 0.0 {
                    for (&i, &p) in pivot {
                        *other.entry(i).or_insert(0.0) -= f * p;
                    }
                }
            }
            out.push((pick / bs, self.dofs[pick % bs]));
        }
        out
    }

    /// Where to pin the null vector `v`, and the rank that holds it: among its DOFs of
    /// at least half its largest component (a safe pivot), one no mechanism moves (a
    /// support in sound lattice, not a soft spot that would slow the solver), nearest
    /// the centroid.
    fn pin_of(&self, v: &BTreeMap<usize, f64>, share: &impl Share) -> (usize, usize) {
        let free = || v.iter().filter(|(&i, _)| !self.prescribed(i));
        let top = share.max(free().fold(0.0f64, |m, (_, x)| m.max(x.abs())));
        let candidate = |i: usize| -> Candidate {
            let (moved, far) = self.place[self.index(i).expect("held here") / self.bs];
            (moved, far, i)
        };
        let mine = free()
            .filter(|(_, x)| x.abs() >= 0.5 * top && top > 0.0)
            .map(|(&i, _)| candidate(i))
            .min_by(preference);
        let (best, owner) = share.least(mine).expect("a nonzero null vector");
        (best.2, owner)
    }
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
