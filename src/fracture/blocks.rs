//! Rows in the original order between the ranks' blocks (`partition::block`) and rank
//! 0's files in the checkpoint folder: rank 0 writes or reads each rank's block in
//! turn, and holds one block at a time, never the whole (the checkpoints are rank 0's:
//! each rank may not see the same file system).

use super::checkpoint::{BlockReader, BlockWriter};
use mpi::datatype::Equivalence;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// Appends every rank's `rows` (its block) to rank 0's file `to`, in rank order, each
/// block as `bytes` gives it. Every rank calls it; `to` is rank 0's.
pub fn write<T: Equivalence + Clone>(
    world: &SimpleCommunicator,
    rows: &[T],
    to: Option<&mut BlockWriter>,
    bytes: impl Fn(&[T]) -> Vec<u8>,
) {
    if world.rank() != 0 {
        world.process_at_rank(0).send(rows);
        return;
    }
    let to = to.expect("rank 0's file");
    to.write(&bytes(rows));
    for r in 1..world.size() {
        let (block, _) = world.process_at_rank(r).receive_vec::<T>();
        to.write(&bytes(&block));
    }
}

/// The next `count` rows of rank 0's file `from`, read a block at a time by `read` (a
/// reader and a number of rows) and each block sent to its rank; returns this rank's.
/// Every rank calls it; `from` is rank 0's. After a failure, kept in `failed` (the
/// first only), rank 0 reads no more and the rows are zeros of `width` values each.
pub fn read<T: Equivalence + Default + Clone>(
    world: &SimpleCommunicator,
    count: usize,
    width: usize,
    from: &mut Option<BlockReader>,
    failed: &mut Option<String>,
    read: impl Fn(&mut BlockReader, usize) -> Result<Vec<T>, String>,
) -> Vec<T> {
    if world.rank() != 0 {
        return world.process_at_rank(0).receive_vec::<T>().0;
    }
    let ranks = world.size() as usize;
    let mut own = Vec::new();
    for r in 0..ranks {
        let rows = crate::partition::block(count, ranks, r).len();
        let block = match from.as_mut().map(|f| read(f, rows)) {
            Some(Ok(block)) => block,
            Some(Err(e)) => {
                failed.get_or_insert(e);
                *from = None;
                vec![T::default(); width * rows]
            }
            None => vec![T::default(); width * rows],
        };
        match r {
            0 => own = block,
            _ => world.process_at_rank(r as i32).send(&block[..]),
        }
    }
    own
}

/// Opens rank 0's reader with `open` (none on the other ranks), keeping a failure in
/// `failed`.
pub fn open(
    world: &SimpleCommunicator,
    failed: &mut Option<String>,
    open: impl FnOnce() -> Result<BlockReader, String>,
) -> Option<BlockReader> {
    if world.rank() != 0 {
        return None;
    }
    open()
        .map_err(|e| {
            failed.get_or_insert(e);
        })
        .ok()
}

/// Ends rank 0's `reader` (if it read to the end without a failure): a failure of its
/// checksum goes into `failed`.
pub fn close(reader: Option<BlockReader>, failed: &mut Option<String>) {
    if let Some(Err(e)) = reader.map(BlockReader::finish) {
        failed.get_or_insert(e);
    }
}
