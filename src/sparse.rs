//! Block compressed sparse rows: a sparse matrix of dense `bs x bs` blocks and its
//! product, and a rank's rows of a distributed matrix gathered into them
//! ([`SplitRows`]); the kernel of hlsm-par's own operator (`petsc::BlockOperator`, the
//! PETSc option `-hlsm_block_operator`). One column index per block and the block's
//! values in one contiguous run: PETSc's AIJ with I-nodes also reads one column index
//! per block row's nonzero column, but each of a block's rows from its own place, and its
//! product is the slower (`run/bench` compares the two; README, Performance).

/// A sparse matrix of `bs x bs` blocks, built row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockCsr {
    bs: usize,
    cols: usize,
    /// Start of each block row in `columns`, and the end.
    starts: Vec<usize>,
    /// Block column of each block.
    columns: Vec<u32>,
    /// Each block's values, column by column (`bs * bs` per block).
    values: Vec<f64>,
}

impl BlockCsr {
    /// An empty matrix of block size `bs` and `cols` block columns, with no rows yet.
    pub fn new(bs: usize, cols: usize) -> Self {
        assert!(bs > 0, "a block has at least one row");
        assert!(
            u32::try_from(cols).is_ok(),
            "{cols} block columns: more than a u32 numbers"
        );
        BlockCsr {
            bs,
            cols,
            starts: vec![0],
            columns: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Appends a block row of the blocks at block columns `columns` (increasing), each
    /// with its `bs * bs` values column by column in `values`.
    pub fn push_row(&mut self, columns: &[u32], values: &[f64]) {
        assert_eq!(
            values.len(),
            columns.len() * self.bs * self.bs,
            "values for {} blocks of size {}",
            columns.len(),
            self.bs
        );
        assert!(
            columns.windows(2).all(|w| w[0] < w[1]),
            "block columns increase along a row"
        );
        assert!(
            columns.last().is_none_or(|&c| (c as usize) < self.cols),
            "a block column past the {} columns",
            self.cols
        );
        self.columns.extend_from_slice(columns);
        self.values.extend_from_slice(values);
        self.starts.push(self.columns.len());
    }

    /// Block rows.
    pub fn rows(&self) -> usize {
        self.starts.len() - 1
    }

    /// Stored blocks.
    pub fn blocks(&self) -> usize {
        self.columns.len()
    }

    /// Block columns.
    pub fn columns(&self) -> usize {
        self.cols
    }

    /// The block size.
    pub fn block_size(&self) -> usize {
        self.bs
    }

    /// `y = A x` (`add`: `y += A x`).
    pub fn mult(&self, x: &[f64], y: &mut [f64], add: bool) {
        self.check_lengths(x, y);
        self.mult_checked(x, y, add);
    }

    /// [`BlockCsr::mult`] compiled for AVX2 (four doubles per vector instruction, where
    /// the portable build has two), which the shell chooses when the processor has it.
    ///
    /// # Safety
    /// The processor must have AVX2 (`is_x86_feature_detected!("avx2")`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub fn mult_avx2(&self, x: &[f64], y: &mut [f64], add: bool) {
        self.check_lengths(x, y);
        self.mult_checked(x, y, add);
    }

    fn check_lengths(&self, x: &[f64], y: &[f64]) {
        assert_eq!(x.len(), self.cols * self.bs, "x: one value per column");
        assert_eq!(y.len(), self.rows() * self.bs, "y: one value per row");
    }

    #[inline(always)]
    fn mult_checked(&self, x: &[f64], y: &mut [f64], add: bool) {
        match self.bs {
            1 => self.mult_fixed::<1>(x, y, add),
            2 => self.mult_fixed::<2>(x, y, add),
            3 => self.mult_fixed::<3>(x, y, add),
            4 => self.mult_fixed::<4>(x, y, add),
            _ => self.mult_any(x, y, add),
        }
    }

    /// The product for a block size known at compile time, so each block's product is
    /// unrolled and its row sums stay in registers.
    #[inline(always)]
    fn mult_fixed<const B: usize>(&self, x: &[f64], y: &mut [f64], add: bool) {
        for (r, yr) in y.chunks_exact_mut(B).enumerate() {
            let mut sum = [0.0; B];
            if add {
                sum.copy_from_slice(yr);
            }
            let (s, e) = (self.starts[r], self.starts[r + 1]);
            let blocks = self.values[s * B * B..e * B * B].chunks_exact(B * B);
            for (&c, a) in self.columns[s..e].iter().zip(blocks) {
                let xc = &x[c as usize * B..c as usize * B + B];
                for (j, &xj) in xc.iter().enumerate() {
                    for (i, s) in sum.iter_mut().enumerate() {
                        *s += a[i + B * j] * xj;
                    }
                }
            }
            yr.copy_from_slice(&sum);
        }
    }

    #[inline(always)]
    fn mult_any(&self, x: &[f64], y: &mut [f64], add: bool) {
        let b = self.bs;
        for (r, yr) in y.chunks_exact_mut(b).enumerate() {
            if !add {
                yr.fill(0.0);
            }
            for k in self.starts[r]..self.starts[r + 1] {
                let c = self.columns[k] as usize;
                let a = &self.values[k * b * b..(k + 1) * b * b];
                for j in 0..b {
                    for i in 0..b {
                        yr[i] += a[i + b * j] * x[c * b + j];
                    }
                }
            }
        }
    }
}

/// A rank's rows of a distributed matrix gathered into blocks, entry by entry, and split
/// as PETSc's MPIAIJ splits them: the blocks in this rank's own block columns `[first,
/// first + rows)` (numbered from `first`) and those in other ranks' (ghost) columns,
/// numbered in the order of their global block columns.
pub struct SplitRows {
    bs: usize,
    first: usize,
    owned: BlockCsr,
    /// Per block row, the ghost blocks' global block columns and values.
    ghost_starts: Vec<usize>,
    ghost_columns: Vec<usize>,
    ghost_values: Vec<f64>,
    row: RowBlocks,
    /// The own blocks of the current row.
    buffer: (Vec<u32>, Vec<f64>),
}

impl SplitRows {
    /// Rows of block size `bs` owning block columns `[first, first + rows)`, with room
    /// for `blocks` blocks in own columns.
    pub fn new(bs: usize, first: usize, rows: usize, blocks: usize) -> Self {
        let mut owned = BlockCsr::new(bs, rows);
        owned.starts.reserve(rows);
        owned.columns.reserve(blocks);
        owned.values.reserve(blocks * bs * bs);
        SplitRows {
            bs,
            first,
            owned,
            buffer: (Vec::new(), Vec::new()),
            ghost_starts: vec![0],
            ghost_columns: Vec::new(),
            ghost_values: Vec::new(),
            row: RowBlocks::new(bs),
        }
    }

    /// Block rows.
    pub fn rows(&self) -> usize {
        self.owned.cols
    }

    /// Row `i` of the current block row: its entries at global columns `columns`
    /// (increasing within each run of a block's columns).
    pub fn add_row(&mut self, i: usize, columns: &[usize], values: &[f64]) {
        assert_eq!(columns.len(), values.len(), "a value per column");
        let (bs, row) = (self.bs, &mut self.row);
        let mut p = 0;
        while p < columns.len() {
            let c = columns[p];
            // A whole block's row in one run: one division for bs entries.
            if c.is_multiple_of(bs) && p + bs <= columns.len() && columns[p + bs - 1] == c + bs - 1
            {
                let k = row.block(c / bs);
                let block = &mut row.values[k * bs * bs..(k + 1) * bs * bs];
                for (j, &v) in values[p..p + bs].iter().enumerate() {
                    block[i + bs * j] = v;
                }
                p += bs;
            } else {
                let k = row.block(c / bs);
                row.values[k * bs * bs + i + bs * (c % bs)] = values[p];
                p += 1;
            }
        }
    }

    /// Ends the current block row.
    pub fn end_row(&mut self) {
        let (lo, hi) = (self.first, self.first + self.owned.cols);
        let bb = self.bs * self.bs;
        let row = &mut self.row;
        row.order.clear();
        row.order.extend(0..row.columns.len());
        let columns = &row.columns;
        row.order.sort_unstable_by_key(|&k| columns[k]);
        let (cols, vals) = &mut self.buffer;
        cols.clear();
        vals.clear();
        for &k in &row.order {
            let c = row.columns[k];
            let block = &row.values[k * bb..(k + 1) * bb];
            if (lo..hi).contains(&c) {
                cols.push((c - lo) as u32);
                vals.extend_from_slice(block);
            } else {
                self.ghost_columns.push(c);
                self.ghost_values.extend_from_slice(block);
            }
        }
        self.owned.push_row(cols, vals);
        self.ghost_starts.push(self.ghost_columns.len());
        row.clear();
    }

    /// The blocks in own columns, those in ghost columns (numbered as in the list), and
    /// the ghosts' global block columns, increasing.
    pub fn finish(self) -> (BlockCsr, BlockCsr, Vec<usize>) {
        let mut ghosts = self.ghost_columns.clone();
        ghosts.sort_unstable();
        ghosts.dedup();
        let bb = self.bs * self.bs;
        let mut others = BlockCsr::new(self.bs, ghosts.len());
        for w in self.ghost_starts.windows(2) {
            let slots: Vec<u32> = self.ghost_columns[w[0]..w[1]]
                .iter()
                .map(|c| ghosts.binary_search(c).expect("listed above") as u32)
                .collect();
            others.push_row(&slots, &self.ghost_values[w[0] * bb..w[1] * bb]);
        }
        (self.owned, others, ghosts)
    }
}

/// One block row being gathered from its `bs` rows.
struct RowBlocks {
    bs: usize,
    /// Global block column of each block, in the order first met.
    columns: Vec<usize>,
    values: Vec<f64>,
    order: Vec<usize>,
}

impl RowBlocks {
    fn new(bs: usize) -> Self {
        RowBlocks {
            bs,
            columns: Vec::new(),
            values: Vec::new(),
            order: Vec::new(),
        }
    }

    fn clear(&mut self) {
        self.columns.clear();
        self.values.clear();
    }

    /// The index of the block at block column `bc`, added if new.
    fn block(&mut self, bc: usize) -> usize {
        match self.columns.iter().rposition(|&c| c == bc) {
            Some(k) => k,
            None => {
                self.columns.push(bc);
                self.values
                    .resize(self.values.len() + self.bs * self.bs, 0.0);
                self.columns.len() - 1
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{BlockCsr, SplitRows};

    /// A dense `n x m` matrix (row-major) and its block rows.
    fn blocked(dense: &[f64], n: usize, m: usize, bs: usize) -> BlockCsr {
        let mut a = BlockCsr::new(bs, m / bs);
        for br in 0..n / bs {
            let (mut cols, mut vals) = (Vec::new(), Vec::new());
            for bc in 0..m / bs {
                let block: Vec<f64> = (0..bs * bs)
                    .map(|k| dense[(br * bs + k % bs) * m + bc * bs + k / bs])
                    .collect();
                if block.iter().any(|&v| v != 0.0) {
                    cols.push(bc as u32);
                    vals.extend(block);
                }
            }
            a.push_row(&cols, &vals);
        }
        a
    }

    fn dense_product(dense: &[f64], m: usize, x: &[f64]) -> Vec<f64> {
        dense
            .chunks_exact(m)
            .map(|row| row.iter().zip(x).map(|(a, b)| a * b).sum())
            .collect()
    }

    #[test]
    fn the_block_product_is_the_dense_one_for_every_block_size() {
        for bs in 1..=5 {
            let (n, m) = (4 * bs, 3 * bs);
            // Some blocks zero (left out), every entry of the others distinct.
            let dense: Vec<f64> = (0..n * m)
                .map(|k| {
                    let (r, c) = (k / m, k % m);
                    if (r / bs + c / bs) % 3 == 1 {
                        0.0
                    } else {
                        1.0 + k as f64 + 0.5 * (r as f64 - c as f64)
                    }
                })
                .collect();
            let a = blocked(&dense, n, m, bs);
            assert!(a.blocks() < (n / bs) * (m / bs), "some blocks left out");
            let x: Vec<f64> = (0..m).map(|j| 1.0 / (1.0 + j as f64)).collect();
            let want = dense_product(&dense, m, &x);
            let mut y = vec![f64::NAN; n];
            a.mult(&x, &mut y, false);
            for (got, want) in y.iter().zip(&want) {
                assert!((got - want).abs() <= 1e-12 * want.abs(), "bs {bs}");
            }
            let mut z = vec![1.0; n];
            a.mult(&x, &mut z, true);
            for (got, want) in z.iter().zip(&want) {
                assert!((got - (want + 1.0)).abs() <= 1e-12 * want.abs(), "bs {bs}");
            }
        }
    }

    #[test]
    fn an_entry_lands_at_its_row_and_column() {
        // One nonzero at (row 1, column 2) of a 2 x 2 block at block (0, 1): y[1] = 7 x[2].
        let mut a = BlockCsr::new(2, 2);
        let mut block = [0.0; 4];
        block[1] = 7.0; // row 1, column 0: stored column by column
        a.push_row(&[1], &block);
        let mut y = [0.0; 2];
        a.mult(&[0.0, 0.0, 3.0, 5.0], &mut y, false);
        assert_eq!(y, [0.0, 21.0]);
    }

    #[test]
    fn split_rows_keep_every_entry_at_its_place_in_own_or_ghost_columns() {
        // 3 block rows of size 2 owning block columns 1..4 of 6; entries in any order,
        // some runs broken, some blocks partly stored.
        let (bs, first, rows, cols) = (2, 1, 3, 6);
        let entry = |r: usize, c: usize| -> Option<f64> {
            let (br, bc) = (r / bs, c / bs);
            let stored = (br + 2 * bc) % 3 != 0 || (r + c).is_multiple_of(5);
            stored.then(|| 1.0 + (r * 10 + c) as f64)
        };
        let mut split = SplitRows::new(bs, first, rows, 0);
        for br in 0..rows {
            for i in 0..bs {
                let r = br * bs + i;
                // Ghost columns after own ones, as MPIAIJ gives them; reversed in odd rows.
                let mut order: Vec<usize> = (first * bs..(first + rows) * bs)
                    .chain((0..first * bs).chain((first + rows) * bs..cols * bs))
                    .collect();
                if r % 2 == 1 {
                    order.reverse();
                }
                let (cols, vals): (Vec<usize>, Vec<f64>) = order
                    .into_iter()
                    .filter_map(|c| entry(first * bs + r, c).map(|v| (c, v)))
                    .unzip();
                // In two calls, as from the two parts of an MPIAIJ row.
                let half = cols.len() / 2;
                split.add_row(i, &cols[..half], &vals[..half]);
                split.add_row(i, &cols[half..], &vals[half..]);
            }
            split.end_row();
        }
        let (owned, others, ghosts) = split.finish();
        assert!(ghosts.windows(2).all(|w| w[0] < w[1]));
        assert!(ghosts.iter().all(|g| !(first..first + rows).contains(g)));
        // The product with x = e_c picks column c: compare every column.
        for c in 0..cols * bs {
            let mut x_own = vec![0.0; rows * bs];
            let mut x_ghost = vec![0.0; ghosts.len() * bs];
            let bc = c / bs;
            if (first..first + rows).contains(&bc) {
                x_own[c - first * bs] = 1.0;
            } else if let Ok(slot) = ghosts.binary_search(&bc) {
                x_ghost[slot * bs + c % bs] = 1.0;
            }
            let mut y = vec![0.0; rows * bs];
            owned.mult(&x_own, &mut y, false);
            others.mult(&x_ghost, &mut y, true);
            for (r, &got) in y.iter().enumerate() {
                assert_eq!(got, entry(first * bs + r, c).unwrap_or(0.0), "({r}, {c})");
            }
        }
    }

    #[test]
    #[should_panic(expected = "block columns increase")]
    fn columns_out_of_order_are_refused() {
        BlockCsr::new(1, 3).push_row(&[2, 1], &[1.0, 1.0]);
    }
}
