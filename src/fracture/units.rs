//! What fails: bonds for the lattice models (all pieces of a bond at once), elements for
//! fem; each unit's pieces, the point it is drawn at, and its demand over its limit.

use crate::geom::Point;
use crate::lattice::Lattice;
use crate::methods::{max_principal, Method, Model};
use std::collections::HashMap;

/// Bonds or elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitKind {
    /// A bond fails when its largest piece elongation passes `l* sigma_t / E`.
    Bond,
    /// An element is deleted when its largest principal stress passes `sigma_t`.
    Element,
}

impl crate::names::Named for UnitKind {
    const NAMES: &'static [(Self, &'static str)] =
        &[(UnitKind::Bond, "bonds"), (UnitKind::Element, "elements")];
}

/// What a crack drawing shows of a broken unit: a bond (its first piece's two ends) or
/// an element (its triangle's corners).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// A broken bond.
    Bond([Point; 2]),
    /// A deleted element.
    Element([Point; 3]),
}

impl Mark {
    /// The mark of a unit of `kind` whose first piece is `piece` (`3 * triangle + edge`
    /// of `lattice`).
    pub fn of(kind: UnitKind, lattice: &Lattice, piece: usize) -> Self {
        let (t, e) = (lattice.triangles[piece / 3], piece % 3);
        let at = |k: usize| lattice.points[t[k]];
        match kind {
            UnitKind::Bond => Mark::Bond([at(e), at((e + 1) % 3)]),
            UnitKind::Element => Mark::Element([at(0), at(1), at(2)]),
        }
    }

    /// Its six numbers (a bond's ends, then zeros), to carry between ranks.
    pub fn numbers(&self) -> [f64; 6] {
        match self {
            Mark::Bond([p, q]) => [p[0], p[1], q[0], q[1], 0.0, 0.0],
            Mark::Element([a, b, c]) => [a[0], a[1], b[0], b[1], c[0], c[1]],
        }
    }

    /// The mark of `kind` that [`Mark::numbers`] gave `v`.
    pub fn from_numbers(kind: UnitKind, v: [f64; 6]) -> Self {
        match kind {
            UnitKind::Bond => Mark::Bond([[v[0], v[1]], [v[2], v[3]]]),
            UnitKind::Element => Mark::Element([[v[0], v[1]], [v[2], v[3]], [v[4], v[5]]]),
        }
    }
}

/// The broken bonds (segments) and deleted elements (triangles) that `marks` show.
pub fn cracks(marks: impl Iterator<Item = Mark>) -> (Vec<[Point; 2]>, Vec<[Point; 3]>) {
    let (mut segments, mut deleted) = (Vec::new(), Vec::new());
    for m in marks {
        match m {
            Mark::Bond(s) => segments.push(s),
            Mark::Element(t) => deleted.push(t),
        }
    }
    (segments, deleted)
}

/// The failure units of a lattice for one method.
#[derive(Clone, Debug)]
pub struct Units {
    /// Bonds or elements.
    pub kind: UnitKind,
    /// Each unit's bond pieces, as `3 * triangle + edge`.
    pub pieces: Vec<Vec<usize>>,
    /// Where each unit is drawn: a bond's midpoint, an element's centroid.
    pub at: Vec<Point>,
    /// The limit of the demand: an elongation (bonds) or a stress (elements).
    pub limit: f64,
}

impl Units {
    /// The units of `method` on `lattice` with tensile strength `sigma_t`.
    pub fn new(lattice: &Lattice, method: Method, e: f64, sigma_t: f64) -> Self {
        let limit = limit(method, lattice.mean_bond_length(), e, sigma_t);
        match method {
            Method::Fem => Self::elements(lattice, limit),
            _ => Self::bonds(lattice, limit),
        }
    }

    /// One unit per bond (shared by one or two triangles), limit `elongation`.
    pub fn bonds(lattice: &Lattice, elongation: f64) -> Self {
        let mut id: HashMap<(usize, usize), usize> = HashMap::new();
        let (mut pieces, mut at) = (Vec::new(), Vec::new());
        for (t, tri) in lattice.triangles.iter().enumerate() {
            for e in 0..3 {
                let (a, b) = (tri[e], tri[(e + 1) % 3]);
                let k = *id.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let (p, q) = (lattice.points[a], lattice.points[b]);
                    at.push([(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0]);
                    pieces.push(Vec::with_capacity(2));
                    pieces.len() - 1
                });
                pieces[k].push(3 * t + e);
            }
        }
        Units {
            kind: UnitKind::Bond,
            pieces,
            at,
            limit: elongation,
        }
    }

    /// One unit per triangle, limit `stress`.
    pub fn elements(lattice: &Lattice, stress: f64) -> Self {
        let n = lattice.triangles.len();
        Units {
            kind: UnitKind::Element,
            pieces: (0..n).map(|t| vec![3 * t, 3 * t + 1, 3 * t + 2]).collect(),
            at: (0..n)
                .map(|t| lattice.triangle(t).at([1.0 / 3.0; 3]))
                .collect(),
            limit: stress,
        }
    }

    /// Number of units.
    pub fn len(&self) -> usize {
        self.pieces.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.pieces.is_empty()
    }

    /// The intact flags per triangle piece with the `broken` units' pieces removed.
    pub fn intact(&self, triangles: usize, broken: &super::Broken) -> Vec<[bool; 3]> {
        let mut intact = vec![[true; 3]; triangles];
        for &u in broken {
            for &p in &self.pieces[u] {
                intact[p / 3][p % 3] = false;
            }
        }
        intact
    }

    /// Replays a run's breakings ([`replay`]) with these units' pieces.
    #[cfg(test)]
    pub fn replay(
        &self,
        triangles: usize,
        order: &[usize],
        breakings: &[usize],
        f: impl FnMut(&[[bool; 3]], &[usize]),
    ) {
        replay(
            triangles,
            order,
            breakings,
            |u| self.pieces[u].iter().copied(),
            f,
        )
    }

    /// The particle whose owner measures unit `u`: an end of a bond (every triangle of the
    /// bond holds it, so the owner's part holds them all), an element's first corner.
    pub fn measured_at(&self, lattice: &Lattice, u: usize) -> usize {
        let p = self.pieces[u][0];
        lattice.triangles[p / 3][p % 3]
    }

    /// The particles of unit `u`'s triangles, sorted.
    pub fn particles(&self, lattice: &Lattice, u: usize) -> Vec<usize> {
        particles(lattice, &self.pieces[u])
    }
}

/// The particles of the triangles of `pieces` (`3 * triangle + edge` of `lattice`),
/// sorted.
pub fn particles(lattice: &Lattice, pieces: &[usize]) -> Vec<usize> {
    let mut out: Vec<usize> = pieces
        .iter()
        .flat_map(|&piece| lattice.triangles[piece / 3])
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Replays a run's breakings on a lattice (or a part) of `triangles` triangles: `f`
/// gets, per breaking, the pieces intact after it and the units it broke (`order` in the
/// groups `breakings`, as a fracture state holds them); `pieces` gives a unit's pieces
/// there.
pub fn replay<I: IntoIterator<Item = usize>>(
    triangles: usize,
    order: &[usize],
    breakings: &[usize],
    pieces: impl Fn(usize) -> I,
    mut f: impl FnMut(&[[bool; 3]], &[usize]),
) {
    let mut intact = vec![[true; 3]; triangles];
    let mut done = 0;
    for &count in breakings {
        let group = &order[done..count];
        for p in group.iter().flat_map(|&u| pieces(u)) {
            intact[p / 3][p % 3] = false;
        }
        f(&intact, group);
        done = count;
    }
}

/// The limit of `method`'s demand on a lattice of mean bond length `mean_bond`, with
/// Young's modulus `e` and tensile strength `sigma_t`: a bond's elongation `l* sigma_t /
/// E`, an element's stress `sigma_t`.
pub fn limit(method: Method, mean_bond: f64, e: f64, sigma_t: f64) -> f64 {
    match method {
        Method::Fem => sigma_t,
        _ => mean_bond * sigma_t / e,
    }
}

/// The demand of a unit of `kind` made of `pieces` (`3 * triangle + edge` of `lattice`)
/// under the solution `dofs` (per particle block of `lattice`): a bond's largest piece
/// elongation, an element's largest principal stress at its centroid.
pub fn demand(
    kind: UnitKind,
    lattice: &Lattice,
    model: &Model,
    dofs: &[f64],
    pieces: &[usize],
) -> f64 {
    let bs = model.method.dofs_per_particle();
    let n = 3 * bs;
    let block = |t: usize| -> [f64; 12] {
        let mut b = [0.0; 12];
        for (v, &p) in lattice.triangles[t].iter().enumerate() {
            b[v * bs..(v + 1) * bs].copy_from_slice(&dofs[p * bs..(p + 1) * bs]);
        }
        b
    };
    match kind {
        UnitKind::Bond => pieces
            .iter()
            .map(|&piece| {
                let (t, e) = (piece / 3, piece % 3);
                model.piece_elongation(&lattice.triangle(t), e, &block(t)[..n])
            })
            .fold(f64::NEG_INFINITY, f64::max),
        UnitKind::Element => {
            let t = pieces[0] / 3;
            let tri = lattice.triangle(t);
            let centroid = tri.at([1.0 / 3.0; 3]);
            max_principal(model.stress(model.strain_at(&tri, &block(t)[..n], centroid)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::material::{Material, Plane};

    fn square() -> Lattice {
        Lattice {
            points: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn a_shared_bond_is_one_unit_with_two_pieces() {
        let u = Units::bonds(&square(), 1.0);
        assert_eq!(u.len(), 5);
        let diagonal = u.pieces.iter().position(|p| p.len() == 2).unwrap();
        // Edge 2 of triangle 0 (2 -> 0) and edge 0 of triangle 1 (0 -> 2).
        assert_eq!(u.pieces[diagonal], vec![2, 3]);
        assert_eq!(u.at[diagonal], [0.5, 0.5]);
        let broken = super::super::Broken::from([diagonal]);
        assert_eq!(
            u.intact(2, &broken),
            vec![[true, true, false], [false, true, true]]
        );
    }

    #[test]
    fn bond_and_element_limits() {
        let l = square();
        let hlsm = Method::Hlsm(crate::methods::hlsm::SubSprings {
            layout: crate::methods::hlsm::Layout::D,
            count: 2,
        });
        for method in [Method::Lsm, hlsm] {
            let u = Units::new(&l, method, 4.0, 2.0);
            assert_eq!(u.kind, UnitKind::Bond);
            // l* sigma_t / E: the elongation of a mean bond at the strain sigma_t / E.
            assert_eq!(u.limit, l.mean_bond_length() * 2.0 / 4.0);
        }
        let fem = Units::new(&l, Method::Fem, 4.0, 2.0);
        assert_eq!(
            (fem.kind, fem.limit, fem.len()),
            (UnitKind::Element, 2.0, 2)
        );
    }

    #[test]
    fn demands_of_a_uniform_stretch() {
        // ux = 0.01 x: the horizontal bonds stretch by 0.01, the diagonal (length
        // sqrt 2, strain 0.005 along it) by 0.005 sqrt 2, the vertical ones not at all.
        let l = square();
        let m = Model::new(
            Method::Lsm,
            Material {
                e: 1.0,
                nu: 0.2,
                plane: Plane::Stress,
            },
            l.alpha2d(),
        );
        let dofs: Vec<f64> = l.points.iter().flat_map(|p| [0.01 * p[0], 0.0]).collect();
        let u = Units::bonds(&l, 0.01);
        let r: Vec<f64> = (0..u.len())
            .map(|k| demand(u.kind, &l, &m, &dofs, &u.pieces[k]) / u.limit)
            .collect();
        let mut sorted = r.clone();
        sorted.sort_by(f64::total_cmp);
        for (got, expect) in sorted.iter().zip([0.0, 0.0, 0.5f64.sqrt(), 1.0, 1.0]) {
            assert!((got - expect).abs() < 1e-12, "{sorted:?}");
        }
        // A part of the lattice in another numbering gives the same demands: triangle 1
        // alone, its corners renumbered, for the units of its three edges (the shared
        // diagonal by its piece in triangle 1 only).
        let part = Lattice {
            points: vec![l.points[3], l.points[0], l.points[2]],
            triangles: vec![[1, 2, 0]],
        };
        let part_dofs: Vec<f64> = part
            .points
            .iter()
            .flat_map(|p| [0.01 * p[0], 0.0])
            .collect();
        let mut compared = 0;
        for (k, (pieces, whole)) in u.pieces.iter().zip(&r).enumerate() {
            // Edge e of triangle [0, 2, 3] is edge e of [1, 2, 0] in the part.
            if let Some(edge) = pieces.iter().find(|&&p| p / 3 == 1).map(|&p| p % 3) {
                let got = demand(u.kind, &part, &m, &part_dofs, &[edge]) / u.limit;
                assert!(
                    (got - whole).abs() < 1e-15,
                    "unit {k}: {got} against {whole}"
                );
                compared += 1;
            }
        }
        assert_eq!(compared, 3, "the part's three edges");
        // The particle that measures a bond is one of its ends.
        for k in 0..u.len() {
            let p = u.measured_at(&l, k);
            assert!(u.pieces[k].iter().all(|&q| l.triangles[q / 3].contains(&p)));
        }
        // Elements: sxx = E/(1-nu^2) 0.01, the largest principal stress.
        let fem = Model::new(Method::Fem, m.material, l.alpha2d());
        let e = Units::elements(&l, 0.01 / (1.0 - 0.04));
        for k in 0..2 {
            let got = demand(e.kind, &l, &fem, &dofs, &e.pieces[k]) / e.limit;
            assert!((got - 1.0).abs() < 1e-12, "element {k}: {got}");
        }
    }
}
