//! Rows of per-particle (or per-triangle) values moved between ranks: ghost updates (an
//! owner's rows to the ranks that hold copies), rows to the rank whose block of the
//! original numbering holds them (the result file, a fracture checkpoint's files) and
//! back, and rows joined on rank 0.

use crate::partition::{self, local::LocalLattice, Distribution};
use mpi::datatype::{Partition, PartitionMut};
use mpi::traits::*;

fn displacements(counts: &[i32]) -> Vec<i32> {
    counts
        .iter()
        .scan(0i32, |at, &c| {
            let here = *at;
            *at = at
                .checked_add(c)
                .expect("a rank's message exceeds MPI's 2^31 counts");
            Some(here)
        })
        .collect()
}

fn count(n: usize) -> i32 {
    i32::try_from(n).expect("a message exceeds MPI's 2^31 counts")
}

/// Sends `send[r]` to rank `r` for every rank; returns what each rank sent here, in
/// rank order, and how many items came from each.
pub fn exchange<C, T>(world: &C, send: &[Vec<T>]) -> (Vec<T>, Vec<usize>)
where
    C: Communicator,
    T: Equivalence + Copy + Default,
{
    assert_eq!(send.len(), world.size() as usize, "one message per rank");
    let counts: Vec<i32> = send.iter().map(|v| count(v.len())).collect();
    let mut received = vec![0i32; send.len()];
    world.all_to_all_into(&counts[..], &mut received[..]);
    let flat: Vec<T> = send.concat();
    let total = received.iter().map(|&c| c as usize).sum();
    let mut recv = vec![T::default(); total];
    {
        let (sd, rd) = (displacements(&counts), displacements(&received));
        let s = Partition::new(&flat[..], &counts[..], &sd[..]);
        let mut r = PartitionMut::new(&mut recv[..], &received[..], &rd[..]);
        world.all_to_all_varcount_into(&s, &mut r);
    }
    (recv, received.into_iter().map(|c| c as usize).collect())
}

/// Which owned rows each other rank holds as ghosts: fills a rank's ghost rows from
/// their owners.
pub struct Halo {
    /// Per rank: the owned local particles whose rows it holds as ghosts.
    send: Vec<Vec<usize>>,
    owned: usize,
    ghosts: usize,
}

impl Halo {
    /// The halo of `local`, cut from the lattice split by `dist`.
    pub fn new<C: Communicator>(world: &C, local: &LocalLattice, dist: &Distribution) -> Self {
        let ranks = world.size() as usize;
        let mut wanted: Vec<Vec<u64>> = vec![Vec::new(); ranks];
        for &new in &local.new[local.owned..] {
            wanted[dist.owner(new)].push(new as u64);
        }
        let (asked, counts) = exchange(world, &wanted);
        let first = local.first_new();
        let mut asked = asked.into_iter().map(|n| n as usize - first);
        let send = counts
            .iter()
            .map(|&c| asked.by_ref().take(c).collect())
            .collect();
        Halo {
            send,
            owned: local.owned,
            ghosts: local.new.len() - local.owned,
        }
    }

    /// Fills the ghost rows of `rows` (`width` values per local particle) from their
    /// owners. Ghosts are ordered by solver number, so by owner, as they arrive.
    pub fn update<C, T>(&self, world: &C, rows: &mut [T], width: usize)
    where
        C: Communicator,
        T: Equivalence + Copy + Default,
    {
        assert_eq!(
            rows.len(),
            (self.owned + self.ghosts) * width,
            "rows of every local particle"
        );
        let send: Vec<Vec<T>> = self
            .send
            .iter()
            .map(|ks| {
                ks.iter()
                    .flat_map(|&k| rows[k * width..(k + 1) * width].iter().copied())
                    .collect()
            })
            .collect();
        let (got, _) = exchange(world, &send);
        rows[self.owned * width..].copy_from_slice(&got);
    }
}

/// The rank whose block `partition::block(n, ranks, r)` holds a key below `n`: the last
/// block starting at or before it (empty blocks share a start).
fn block_owner(n: usize, ranks: usize) -> impl Fn(usize) -> usize {
    let starts: Vec<usize> = (0..ranks)
        .map(|r| partition::block(n, ranks, r).start)
        .collect();
    move |key| starts.partition_point(|&s| s <= key) - 1
}

/// Rows keyed by original number (`keys[i]` owns `rows[i * width..(i + 1) * width]`),
/// every key in `0..n` held by exactly one rank, moved to the rank whose block
/// `partition::block(n, ranks, r)` holds the key, in key order there.
pub fn to_blocks<C, T>(world: &C, n: usize, keys: &[usize], rows: &[T], width: usize) -> Vec<T>
where
    C: Communicator,
    T: Equivalence + Copy + Default,
{
    assert_eq!(rows.len(), keys.len() * width, "one row per key");
    let (ranks, rank) = (world.size() as usize, world.rank() as usize);
    let block_of = block_owner(n, ranks);
    let mut send_keys: Vec<Vec<u64>> = vec![Vec::new(); ranks];
    let mut send_rows: Vec<Vec<T>> = vec![Vec::new(); ranks];
    for (i, &key) in keys.iter().enumerate() {
        let r = block_of(key);
        send_keys[r].push(key as u64);
        send_rows[r].extend_from_slice(&rows[i * width..(i + 1) * width]);
    }
    let (got_keys, _) = exchange(world, &send_keys);
    let (got_rows, _) = exchange(world, &send_rows);
    let mine = partition::block(n, ranks, rank);
    assert_eq!(got_keys.len(), mine.len(), "every key of the block once");
    let mut out = vec![T::default(); mine.len() * width];
    for (i, &key) in got_keys.iter().enumerate() {
        let at = key as usize - mine.start;
        out[at * width..(at + 1) * width].copy_from_slice(&got_rows[i * width..(i + 1) * width]);
    }
    out
}

/// The rows of `keys` (original numbers, each below `n`) from the blocks that hold them:
/// `block` is this rank's block of rows (`partition::block(n, ranks, rank)`, `width`
/// values a row) of rows in key order, as [`to_blocks`] leaves them. Returns a row per
/// key, in the order of `keys`.
pub fn from_blocks<C, T>(world: &C, n: usize, keys: &[usize], block: &[T], width: usize) -> Vec<T>
where
    C: Communicator,
    T: Equivalence + Copy + Default,
{
    let (ranks, rank) = (world.size() as usize, world.rank() as usize);
    let mine = partition::block(n, ranks, rank);
    assert_eq!(
        block.len(),
        mine.len() * width,
        "the rows of this rank's block"
    );
    let block_of = block_owner(n, ranks);
    let mut asked: Vec<Vec<u64>> = vec![Vec::new(); ranks];
    let mut at: Vec<Vec<usize>> = vec![Vec::new(); ranks];
    for (i, &key) in keys.iter().enumerate() {
        let r = block_of(key);
        asked[r].push(key as u64);
        at[r].push(i);
    }
    let (questions, counts) = exchange(world, &asked);
    let mut rest = &questions[..];
    let replies: Vec<Vec<T>> = counts
        .iter()
        .map(|&c| {
            let (head, tail) = rest.split_at(c);
            rest = tail;
            head.iter()
                .flat_map(|&k| {
                    let row = k as usize - mine.start;
                    block[row * width..(row + 1) * width].iter().copied()
                })
                .collect()
        })
        .collect();
    let (rows, _) = exchange(world, &replies);
    let mut out = vec![T::default(); keys.len() * width];
    let order = at.iter().flatten();
    for (&i, row) in order.zip(rows.chunks(width.max(1))) {
        out[i * width..(i + 1) * width].copy_from_slice(row);
    }
    out
}

/// Every rank's `rows` joined on rank 0, in rank order (none on the other ranks).
pub fn gather_to_root<C: Communicator>(world: &C, rows: &[f64]) -> Option<Vec<f64>> {
    let root = world.process_at_rank(0);
    let mine = count(rows.len());
    if world.rank() != 0 {
        root.gather_into(&mine);
        root.gather_varcount_into(rows);
        return None;
    }
    let mut counts = vec![0i32; world.size() as usize];
    root.gather_into_root(&mine, &mut counts[..]);
    let d = displacements(&counts);
    let mut all = vec![0.0; counts.iter().map(|&c| c as usize).sum()];
    {
        let mut part = PartitionMut::new(&mut all[..], &counts[..], &d[..]);
        root.gather_varcount_into_root(rows, &mut part);
    }
    Some(all)
}

/// The position of each of this rank's `keys` in the sorted list of every rank's keys
/// (distinct over the ranks, each below `n`): numbers a set spread over the ranks in
/// the order of its keys without any rank holding it whole. Each key goes to the rank
/// whose block `partition::block(n, ranks, r)` holds it, which sorts what it gets.
pub fn rank_keys<C: Communicator>(world: &C, n: usize, keys: &[usize]) -> Vec<usize> {
    let ranks = world.size() as usize;
    let block_of = block_owner(n, ranks);
    let mut send: Vec<Vec<u64>> = vec![Vec::new(); ranks];
    let at: Vec<(usize, usize)> = keys
        .iter()
        .map(|&k| {
            assert!(k < n, "key {k} not below {n}");
            let r = block_of(k);
            send[r].push(k as u64);
            (r, send[r].len() - 1)
        })
        .collect();
    let (got, counts) = exchange(world, &send);
    let mut sorted = got.clone();
    sorted.sort_unstable();
    assert!(sorted.windows(2).all(|w| w[0] < w[1]), "a key given twice");
    let here = sorted.len() as u64;
    let mut through = 0u64;
    world.scan_into(&here, &mut through, mpi::collective::SystemOperation::sum());
    let offset = through - here;
    let ids: Vec<u64> = got
        .iter()
        .map(|k| offset + sorted.binary_search(k).expect("a received key") as u64)
        .collect();
    answer_back(world, &ids, &counts, &at)
        .into_iter()
        .map(|id| id as usize)
        .collect()
}

/// Sends `answers` (one per item received, in the order received from the ranks that
/// sent `counts` items each) back to their senders, and returns this rank's: item `i`
/// of the asker went to rank `at[i].0` as its `at[i].1`-th item.
fn answer_back<C: Communicator>(
    world: &C,
    answers: &[u64],
    counts: &[usize],
    at: &[(usize, usize)],
) -> Vec<u64> {
    let mut rest = answers;
    let back: Vec<Vec<u64>> = counts
        .iter()
        .map(|&c| {
            let (head, tail) = rest.split_at(c);
            rest = tail;
            head.to_vec()
        })
        .collect();
    let (replies, from) = exchange(world, &back);
    let firsts = displacements(&from.iter().map(|&c| count(c)).collect::<Vec<_>>());
    at.iter()
        .map(|&(r, i)| replies[firsts[r] as usize + i])
        .collect()
}

/// Asks each rank `r` the questions `ask[r]` (each `width` numbers) and returns the
/// answers in the same order: `answer` is called on the rank asked, once per question.
pub fn ask<C: Communicator>(
    world: &C,
    ask: &[Vec<u64>],
    width: usize,
    answer: impl Fn(&[u64]) -> u64,
) -> Vec<Vec<u64>> {
    let (got, counts) = exchange(world, ask);
    let answers: Vec<u64> = got.chunks(width).map(answer).collect();
    let counts: Vec<usize> = counts.iter().map(|&c| c / width).collect();
    let at: Vec<(usize, usize)> = ask
        .iter()
        .enumerate()
        .flat_map(|(r, q)| (0..q.len() / width).map(move |i| (r, i)))
        .collect();
    let flat = answer_back(world, &answers, &counts, &at);
    let mut rest = &flat[..];
    ask.iter()
        .map(|q| {
            let (head, tail) = rest.split_at(q.len() / width);
            rest = tail;
            head.to_vec()
        })
        .collect()
}

/// Every rank's `rows` joined on every rank, in rank order.
pub fn all_gather<C, T>(world: &C, rows: &[T]) -> Vec<T>
where
    C: Communicator,
    T: Equivalence + Copy + Default,
{
    let mut counts = vec![0i32; world.size() as usize];
    world.all_gather_into(&count(rows.len()), &mut counts[..]);
    let d = displacements(&counts);
    let mut all = vec![T::default(); counts.iter().map(|&c| c as usize).sum()];
    {
        let mut part = PartitionMut::new(&mut all[..], &counts[..], &d[..]);
        world.all_gather_varcount_into(rows, &mut part);
    }
    all
}

/// The rank that owns each local particle of `local` (its solver numbers are
/// contiguous per rank, in rank order).
pub fn owners<C: Communicator>(world: &C, local: &LocalLattice) -> Vec<usize> {
    let mut owned = vec![0u64; world.size() as usize];
    world.all_gather_into(&(local.owned as u64), &mut owned[..]);
    let mut starts = Vec::with_capacity(owned.len());
    let mut at = 0u64;
    for &o in &owned {
        starts.push(at);
        at += o;
    }
    local
        .new
        .iter()
        .map(|&n| starts.partition_point(|&s| s <= n as u64) - 1)
        .collect()
}
