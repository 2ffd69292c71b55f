//! Splitting the particle graph over MPI ranks (METIS, PT-Scotch through PETSc, or a
//! coordinate split), the quality of a split, and the renumbering that gives every rank a
//! contiguous range of particles.

pub mod local;

use crate::lattice::Adjacency;
use crate::petsc::Int;

/// How the particles are split over the ranks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Partitioner {
    /// METIS k-way on the whole graph, on rank 0.
    Metis,
    /// PT-Scotch through PETSc's `MatPartitioning`, on the graph spread over the ranks.
    PtScotch,
    /// Recursive coordinate bisection of the coordinates, on every rank: no rank 0 and
    /// no METIS, the cheapest (the default: on the shipped scenes its edge cut is within
    /// 3 % of METIS's but for one, +12 %; README, Scaling).
    #[default]
    Geometric,
}

impl crate::names::Named for Partitioner {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Partitioner::Metis, "metis"),
        (Partitioner::PtScotch, "ptscotch"),
        (Partitioner::Geometric, "geometric"),
    ];
}

/// The order of the particles inside each rank's part, which is the order of the
/// solver's rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Ordering {
    /// The lattice's own order (rows of particles).
    #[default]
    Natural,
    /// Reverse Cuthill-McKee inside each part: a bandwidth-reducing order.
    Rcm,
}

impl crate::names::Named for Ordering {
    const NAMES: &'static [(Self, &'static str)] =
        &[(Ordering::Natural, "natural"), (Ordering::Rcm, "rcm")];
}

/// Part of each point from recursive coordinate bisection: the points are cut across
/// the longer side of their bounding box into two sets sized like the part counts on
/// each side, down to single parts. Deterministic (ties go by index).
pub fn geometric_parts(points: &[[f64; 2]], nparts: usize) -> Vec<usize> {
    let mut parts = vec![0; points.len()];
    let mut ids: Vec<usize> = (0..points.len()).collect();
    bisect(points, &mut ids, 0, nparts.max(1), &mut parts);
    parts
}

fn bisect(points: &[[f64; 2]], ids: &mut [usize], first: usize, count: usize, parts: &mut [usize]) {
    if count == 1 || ids.is_empty() {
        ids.iter().for_each(|&i| parts[i] = first);
        return;
    }
    let extent = |axis: usize| {
        let (lo, hi) = ids
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
                (lo.min(points[i][axis]), hi.max(points[i][axis]))
            });
        hi - lo
    };
    let axis = if extent(0) >= extent(1) { 0 } else { 1 };
    let left = count / 2;
    let cut = ids.len() * left / count;
    ids.select_nth_unstable_by(cut.min(ids.len() - 1), |&a, &b| {
        points[a][axis].total_cmp(&points[b][axis]).then(a.cmp(&b))
    });
    let (lo, hi) = ids.split_at_mut(cut);
    bisect(points, lo, first, left, parts);
    bisect(points, hi, first + left, count - left, parts);
}

/// This rank's block of the particle graph for PETSc's partitioners: rows `rows` (in
/// the original numbering), their neighbours sorted as the adjacency has them.
pub fn graph_rows(adjacency: &Adjacency, rows: std::ops::Range<usize>) -> (Vec<Int>, Vec<Int>) {
    let mut offsets = Vec::with_capacity(rows.len() + 1);
    let mut neighbours = Vec::new();
    offsets.push(0);
    for p in rows {
        neighbours.extend(adjacency.neighbours(p).iter().map(|&q| q as Int));
        offsets.push(neighbours.len() as Int);
    }
    (offsets, neighbours)
}

/// The first `n * r / ranks` style block split of `n` items: rank `r`'s range.
pub fn block(n: usize, ranks: usize, r: usize) -> std::ops::Range<usize> {
    n * r / ranks..n * (r + 1) / ranks
}

/// How good a split is for the solver: communication and balance.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Quality {
    /// Bonds between particles (graph edges).
    pub edges: usize,
    /// Bonds whose particles are on different ranks.
    pub edge_cut: usize,
    /// Ghost particles (a rank's neighbours of its particles that another rank owns,
    /// summed over ranks) per particle.
    pub ghost_fraction: f64,
    /// The largest rank's particles over the mean.
    pub imbalance: f64,
    /// Ranks that own no particle (a graph partitioner may leave some empty on a lattice
    /// of few particles per rank): they assemble and solve nothing.
    #[serde(default)]
    pub empty_parts: usize,
}

impl Quality {
    /// The quality of `parts` (one per particle, `0..nparts`) on `adjacency`.
    pub fn of(adjacency: &Adjacency, parts: &[usize], nparts: usize) -> Quality {
        let n = parts.len();
        let (mut edge_cut, mut ghosts) = (0, 0);
        let mut seen: Vec<usize> = Vec::new();
        for q in 0..n {
            seen.clear();
            for &p in adjacency.neighbours(q) {
                if parts[p] != parts[q] {
                    edge_cut += usize::from(p < q);
                    if !seen.contains(&parts[p]) {
                        seen.push(parts[p]);
                    }
                }
            }
            ghosts += seen.len();
        }
        let mut sizes = vec![0usize; nparts.max(1)];
        parts.iter().for_each(|&p| sizes[p] += 1);
        let largest = sizes.iter().copied().max().unwrap_or(0);
        Quality {
            edges: adjacency.adjncy.len() / 2,
            edge_cut,
            ghost_fraction: ghosts as f64 / n.max(1) as f64,
            imbalance: largest as f64 * nparts.max(1) as f64 / n.max(1) as f64,
            empty_parts: sizes.iter().filter(|&&s| s == 0).count(),
        }
    }
}

/// Part of each particle, from METIS k-way partitioning of the particle graph.
pub fn metis_parts(adjacency: &Adjacency, nparts: usize) -> Result<Vec<usize>, String> {
    let n = adjacency.xadj.len() - 1;
    if nparts <= 1 || n == 0 {
        return Ok(vec![0; n]);
    }
    if n < nparts {
        return Err(format!("{n} particles cannot be split over {nparts} ranks"));
    }
    let xadj: Vec<metis::Idx> = adjacency.xadj.iter().map(|&v| v as metis::Idx).collect();
    let adjncy: Vec<metis::Idx> = adjacency.adjncy.iter().map(|&v| v as metis::Idx).collect();
    let mut part = vec![0 as metis::Idx; n];
    metis::Graph::new(1, nparts as metis::Idx, &xadj, &adjncy)
        .map_err(|e| format!("METIS rejected the particle graph: {e}"))?
        .set_option(metis::option::Seed(1))
        .part_kway(&mut part)
        .map_err(|e| format!("METIS partitioning failed: {e}"))?;
    Ok(part.into_iter().map(|p| p as usize).collect())
}

/// Which rank owns which particles, and the renumbering that makes ownership contiguous.
#[derive(Clone, Debug)]
pub struct Distribution {
    /// New (solver) number of each original particle.
    pub new_of_old: Vec<usize>,
    /// Original number of each new particle.
    pub old_of_new: Vec<usize>,
    /// Rank `r` owns new particles `offsets[r]..offsets[r + 1]`.
    pub offsets: Vec<usize>,
}

impl Distribution {
    /// Orders particles by part, keeping their original order inside a part.
    pub fn from_parts(parts: &[usize], nparts: usize) -> Self {
        let mut old_of_new: Vec<usize> = (0..parts.len()).collect();
        old_of_new.sort_by_key(|&i| (parts[i], i));
        let mut new_of_old = vec![0; parts.len()];
        for (new, &old) in old_of_new.iter().enumerate() {
            new_of_old[old] = new;
        }
        let mut offsets = vec![0; nparts + 1];
        for &p in parts {
            offsets[p + 1] += 1;
        }
        for r in 0..nparts {
            offsets[r + 1] += offsets[r];
        }
        Distribution {
            new_of_old,
            old_of_new,
            offsets,
        }
    }

    /// Orders particles by part, each part in `ordering`.
    pub fn new(parts: &[usize], nparts: usize, ordering: Ordering, adjacency: &Adjacency) -> Self {
        match ordering {
            Ordering::Natural => Distribution::from_parts(parts, nparts),
            Ordering::Rcm => Distribution::from_parts_rcm(parts, nparts, adjacency),
        }
    }

    /// Orders particles by part, each part in reverse Cuthill-McKee order of its own
    /// graph (from a pseudo-peripheral particle; ties by degree, then number): a
    /// bandwidth-reducing order, the same on every rank.
    fn from_parts_rcm(parts: &[usize], nparts: usize, adjacency: &Adjacency) -> Self {
        let natural = Distribution::from_parts(parts, nparts);
        let mut old_of_new = Vec::with_capacity(parts.len());
        for r in 0..nparts {
            let members = &natural.old_of_new[natural.owned(r)];
            let first = natural.offsets[r];
            let local_of = |q: usize| (parts[q] == r).then(|| natural.new_of_old[q] - first);
            old_of_new.extend(rcm(members, local_of, adjacency));
        }
        let mut new_of_old = vec![0; parts.len()];
        for (new, &old) in old_of_new.iter().enumerate() {
            new_of_old[old] = new;
        }
        Distribution {
            new_of_old,
            old_of_new,
            ..natural
        }
    }

    /// Rank owning new particle `p`.
    pub fn owner(&self, p: usize) -> usize {
        self.offsets.partition_point(|&o| o <= p) - 1
    }

    /// New particles owned by `rank`.
    pub fn owned(&self, rank: usize) -> std::ops::Range<usize> {
        self.offsets[rank]..self.offsets[rank + 1]
    }
}

/// The reverse Cuthill-McKee order of `members` in the graph `adjacency` restricted to
/// them (`local_of`: a particle's index in `members`, if it is one), one connected piece
/// after another.
fn rcm(
    members: &[usize],
    local_of: impl Fn(usize) -> Option<usize>,
    adjacency: &Adjacency,
) -> Vec<usize> {
    // The part's own graph, in local numbers.
    let mut xadj = Vec::with_capacity(members.len() + 1);
    let mut adj = Vec::new();
    xadj.push(0);
    for &p in members {
        adj.extend(adjacency.neighbours(p).iter().filter_map(|&q| local_of(q)));
        xadj.push(adj.len());
    }
    let n = members.len();
    let nbrs = |i: usize| &adj[xadj[i]..xadj[i + 1]];
    let degree = |i: usize| xadj[i + 1] - xadj[i];
    let mut placed = vec![false; n];
    // Breadth-first levels from `start` over the unplaced: (depth, last level's lowest
    // degree particle).
    let (mut seen, mut sweeps) = (vec![0usize; n], 0);
    let mut sweep = |start: usize, placed: &[bool]| {
        let (mut frontier, mut depth) = (vec![start], 1);
        sweeps += 1;
        seen[start] = sweeps;
        loop {
            let mut next = Vec::new();
            for &i in &frontier {
                for &j in nbrs(i) {
                    if !placed[j] && seen[j] != sweeps {
                        seen[j] = sweeps;
                        next.push(j);
                    }
                }
            }
            if next.is_empty() {
                let far = *frontier
                    .iter()
                    .min_by_key(|&&j| (degree(j), j))
                    .expect("one");
                return (depth, far);
            }
            (frontier, depth) = (next, depth + 1);
        }
    };
    let mut order = Vec::with_capacity(n);
    for seed in 0..n {
        if placed[seed] {
            continue;
        }
        // A pseudo-peripheral start (George and Liu): the far end of the last sweep,
        // while the sweeps get deeper.
        let (mut start, (mut depth, mut far)) = (seed, sweep(seed, &placed));
        loop {
            let (d, f) = sweep(far, &placed);
            if d <= depth {
                break;
            }
            (start, depth, far) = (far, d, f);
        }
        let mut head = order.len();
        order.push(start);
        placed[start] = true;
        while head < order.len() {
            let i = order[head];
            head += 1;
            let mut next: Vec<usize> = nbrs(i).iter().copied().filter(|&j| !placed[j]).collect();
            next.sort_unstable_by_key(|&j| (degree(j), j));
            for j in next {
                placed[j] = true;
                order.push(j);
            }
        }
    }
    order.reverse();
    order.into_iter().map(|i| members[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::regular;

    #[test]
    fn coordinate_bisection_splits_a_strip_into_equal_slabs_along_its_length() {
        // 12 x 2 points on a grid, 3 parts: the strip is cut across x into 8-point slabs.
        let points: Vec<[f64; 2]> = (0..24).map(|i| [(i / 2) as f64, (i % 2) as f64]).collect();
        let parts = geometric_parts(&points, 3);
        for (i, &p) in parts.iter().enumerate() {
            assert_eq!(p, i / 8, "point {i} at {:?}", points[i]);
        }
        // 4 parts of a square: quadrants.
        let square: Vec<[f64; 2]> = (0..16).map(|i| [(i % 4) as f64, (i / 4) as f64]).collect();
        let q = geometric_parts(&square, 4);
        let quadrant = |x: f64, y: f64| q[square.iter().position(|p| *p == [x, y]).unwrap()];
        let corners = [
            quadrant(0.0, 0.0),
            quadrant(3.0, 0.0),
            quadrant(0.0, 3.0),
            quadrant(3.0, 3.0),
        ];
        let mut sorted = corners.to_vec();
        sorted.sort();
        assert_eq!(sorted, vec![0, 1, 2, 3], "{q:?}");
        assert_eq!(quadrant(1.0, 1.0), corners[0]);
        assert_eq!(quadrant(2.0, 2.0), corners[3]);
    }

    #[test]
    fn quality_counts_cut_bonds_ghosts_and_imbalance_of_a_hand_split() {
        // A path 0-1-2-3-4 split {0,1,2} | {3,4}: one cut bond, one ghost on each side.
        let adjacency = Adjacency {
            xadj: vec![0, 1, 3, 5, 7, 8],
            adjncy: vec![1, 0, 2, 1, 3, 2, 4, 3],
        };
        let q = Quality::of(&adjacency, &[0, 0, 0, 1, 1], 2);
        assert_eq!(q.edges, 4);
        assert_eq!(q.edge_cut, 1);
        assert!((q.ghost_fraction - 2.0 / 5.0).abs() < 1e-15);
        assert!((q.imbalance - 3.0 / 2.5).abs() < 1e-15);
        // A star's centre is a ghost once per other part, not once per bond.
        let star = Adjacency {
            xadj: vec![0, 3, 4, 5, 6],
            adjncy: vec![1, 2, 3, 0, 0, 0],
        };
        let q = Quality::of(&star, &[0, 1, 1, 0], 2);
        assert_eq!(q.edge_cut, 2);
        assert!((q.ghost_fraction - 3.0 / 4.0).abs() < 1e-15);
        assert_eq!(q.empty_parts, 0);
        // Parts 1 and 3 of four hold nothing.
        let q = Quality::of(&star, &[0, 2, 2, 0], 4);
        assert_eq!((q.empty_parts, q.imbalance), (2, 2.0));
    }

    #[test]
    fn graph_rows_are_a_block_with_sorted_neighbours() {
        let l = regular::rectangle(4.0, 2.0, 1.0).unwrap();
        let a = l.adjacency();
        let n = l.points.len();
        let (mut total, mut offsets_seen) = (0, 0);
        for r in 0..3 {
            let (offsets, nbrs) = graph_rows(&a, block(n, 3, r));
            assert_eq!(offsets.len(), block(n, 3, r).len() + 1);
            for (k, p) in block(n, 3, r).enumerate() {
                let row = &nbrs[offsets[k] as usize..offsets[k + 1] as usize];
                assert!(row.windows(2).all(|w| w[0] < w[1]));
                assert_eq!(row.len(), a.neighbours(p).len());
            }
            total += nbrs.len();
            offsets_seen += offsets.len() - 1;
        }
        assert_eq!((total, offsets_seen), (a.adjncy.len(), n));
    }

    /// The largest distance in solver numbers between bonded particles.
    fn bandwidth(adjacency: &Adjacency, d: &Distribution) -> usize {
        (0..d.new_of_old.len())
            .flat_map(|p| adjacency.neighbours(p).iter().map(move |&q| (p, q)))
            .map(|(p, q)| d.new_of_old[p].abs_diff(d.new_of_old[q]))
            .max()
            .unwrap_or(0)
    }

    #[test]
    fn rcm_orders_each_part_across_a_strip_and_keeps_the_parts() {
        // A 40 x 4 strip: its rows run along x (37 particles apart in the lattice's
        // order), RCM's fronts across it (about 5).
        let l = regular::rectangle(40.0, 4.0, 1.0).unwrap();
        let a = l.adjacency();
        let n = l.points.len();
        for ranks in [1, 3] {
            let parts = geometric_parts(&l.points, ranks);
            let natural = Distribution::new(&parts, ranks, Ordering::Natural, &a);
            let rcm = Distribution::new(&parts, ranks, Ordering::Rcm, &a);
            assert_eq!(rcm.offsets, natural.offsets);
            let mut seen = vec![false; n];
            for (old, &part) in parts.iter().enumerate() {
                let new = rcm.new_of_old[old];
                assert_eq!(rcm.old_of_new[new], old);
                assert_eq!(rcm.owner(new), part);
                assert!(!std::mem::replace(&mut seen[new], true));
            }
            let (wn, wr) = (bandwidth(&a, &natural), bandwidth(&a, &rcm));
            if ranks == 1 {
                assert!(
                    wn >= 30 && wr <= 12,
                    "{ranks} ranks: natural {wn}, rcm {wr}"
                );
            }
            // Inside each part (bonds across parts keep the parts' distance).
            let inner = |d: &Distribution| {
                (0..n)
                    .flat_map(|p| a.neighbours(p).iter().map(move |&q| (p, q)))
                    .filter(|&(p, q)| parts[p] == parts[q])
                    .map(|(p, q)| d.new_of_old[p].abs_diff(d.new_of_old[q]))
                    .max()
                    .unwrap()
            };
            let (inn, inr) = (inner(&natural), inner(&rcm));
            assert!(
                inr < inn,
                "{ranks} ranks: inside the parts natural {inn}, rcm {inr}"
            );
        }
    }

    #[test]
    fn rcm_orders_every_piece_of_a_disconnected_part() {
        // Two separate paths 0-1-2 and 3-4: each piece from an end, all placed once.
        let adjacency = Adjacency {
            xadj: vec![0, 1, 3, 4, 5, 6],
            adjncy: vec![1, 0, 2, 1, 4, 3],
        };
        let order = rcm(&[0, 1, 2, 3, 4], Some, &adjacency);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, vec![0, 1, 2, 3, 4]);
        let at = |p: usize| order.iter().position(|&q| q == p).unwrap();
        assert_eq!(at(1).abs_diff(at(0)), 1);
        assert_eq!(at(1).abs_diff(at(2)), 1);
        assert_eq!(at(3).abs_diff(at(4)), 1);
    }

    #[test]
    fn renumbering_is_a_permutation_with_contiguous_ownership() {
        let l = regular::rectangle(20.0, 4.0, 1.0).unwrap();
        let parts = metis_parts(&l.adjacency(), 3).unwrap();
        let d = Distribution::from_parts(&parts, 3);
        let n = l.points.len();
        assert_eq!(d.offsets[3], n);
        for (old, &part) in parts.iter().enumerate() {
            let new = d.new_of_old[old];
            assert_eq!(d.old_of_new[new], old);
            assert_eq!(d.owner(new), part);
        }
        for r in 0..3 {
            let size = d.owned(r).len() as f64;
            assert!(
                (size - n as f64 / 3.0).abs() < 0.1 * n as f64,
                "unbalanced part {r}"
            );
        }
    }
}
