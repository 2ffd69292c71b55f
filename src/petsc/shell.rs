//! hlsm-par's own operator: a copy of an assembled matrix's rows in block compressed
//! sparse rows ([`crate::sparse::BlockCsr`]) behind a PETSc `MATSHELL`, whose product
//! PETSc's Krylov methods and multigrid smoothers call like any matrix's.

use super::{check, ffi, Int, Matrix, Petsc, Result, Vector};
use crate::sparse::{BlockCsr, SplitRows};
use std::ffi::c_void;
use std::marker::PhantomData;

/// A `MATSHELL` whose product is that of a [`Matrix`] copied into blocks: the rows of
/// this rank split, as PETSc's own MPIAIJ does, into the block columns it owns and those
/// of the other ranks (ghosts), whose values a scatter brings while the first part is
/// multiplied.
pub struct BlockOperator<'p> {
    pub(crate) raw: ffi::Mat,
    /// The shell's context, alive as long as the shell (which this holds).
    context: *mut Context,
    _p: PhantomData<&'p Petsc>,
}

/// What the shell's product needs; owned by the shell (freed when PETSc destroys it).
struct Context {
    /// The copy.
    blocks: Blocks,
    /// From the input vector to `ghosts` (null on one rank).
    scatter: ffi::VecScatter,
    /// The other ranks' values of the input that `blocks.others` reads (null on one
    /// rank).
    ghosts: ffi::Vec,
    /// Whether the processor has AVX2 ([`BlockCsr::mult_avx2`]).
    avx2: bool,
    /// Floating-point operations of one product (2 per stored entry).
    flops: f64,
}

impl Context {
    /// The length of the ghost vector.
    fn ghost_len(&self) -> usize {
        self.blocks.others.columns() * self.blocks.others.block_size()
    }

    /// `y = m x` (`add`: `y += m x`) with the fastest product this processor runs.
    fn product(&self, m: &BlockCsr, x: &[f64], y: &mut [f64], add: bool) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the processor has AVX2 (detected when the shell was made).
            unsafe { m.mult_avx2(x, y, add) };
            return;
        }
        m.mult(x, y, add)
    }
}

impl<'p> BlockOperator<'p> {
    /// The operator of `a` (square and symmetric, its rows and columns split alike over
    /// the ranks): its local rows stored by blocks of `a`'s block size.
    pub fn copy_of(petsc: &'p Petsc, a: &Matrix<'p>) -> Result<Self> {
        let bs = a.block_size();
        let blocks = Blocks::of(a)?;
        let (scatter, ghosts) = if petsc.ranks() > 1 {
            ghost_scatter(a, bs, &blocks.ghost_columns)?
        } else {
            (std::ptr::null_mut(), std::ptr::null_mut())
        };
        let (local, global) = ((blocks.end - blocks.start) as Int, blocks.global);
        let flops = 2.0 * ((blocks.owned.blocks() + blocks.others.blocks()) * bs * bs) as f64;
        let context = Box::into_raw(Box::new(Context {
            blocks,
            scatter,
            ghosts,
            avx2: avx2_available(),
            flops,
        }));
        let mut raw = std::ptr::null_mut();
        // SAFETY: a new shell owns `context` from here: PETSc calls `destroy_context`
        // when the shell is destroyed (or at once below if it cannot be made).
        unsafe {
            let made = check(ffi::MatCreateShell(
                petsc.comm(),
                local,
                local,
                global,
                global,
                context as *mut c_void,
                &mut raw,
            ));
            if let Err(e) = made {
                destroy_context(context as *mut c_void);
                return Err(e);
            }
            let op = BlockOperator {
                raw,
                context,
                _p: PhantomData,
            };
            check(ffi::MatShellSetContextDestroy(raw, Some(destroy_context)))?;
            let mult: unsafe extern "C" fn(ffi::Mat, ffi::Vec, ffi::Vec) -> ffi::PetscErrorCode =
                shell_mult;
            let mult = std::mem::transmute::<
                unsafe extern "C" fn(ffi::Mat, ffi::Vec, ffi::Vec) -> ffi::PetscErrorCode,
                unsafe extern "C" fn(),
            >(mult);
            // The assembled matrices are symmetric (`Matrix` says so to PETSc): the
            // transpose product is the product.
            for operation in [
                ffi::MatOperation_MATOP_MULT,
                ffi::MatOperation_MATOP_MULT_TRANSPOSE,
            ] {
                check(ffi::MatShellSetOperation(raw, operation, Some(mult)))?;
            }
            check(ffi::MatSetBlockSize(raw, bs as Int))?;
            check(ffi::MatSetOption(raw, ffi::MatOption_MAT_SYMMETRIC, 1))?;
            check(ffi::MatSetOption(
                raw,
                ffi::MatOption_MAT_SYMMETRY_ETERNAL,
                1,
            ))?;
            Ok(op)
        }
    }

    /// Takes the values of `a` again, whose nonzero pattern is that of the matrix this
    /// was copied from (PETSc's objects holding this shell see the new values, as they
    /// see a matrix changed in place).
    pub fn refresh(&mut self, a: &Matrix<'p>) -> Result<()> {
        let b = Blocks::of(a)?;
        // SAFETY: the context lives as long as the shell this holds; PETSc reads it only
        // in a product, which cannot run during this call.
        let c = unsafe { &mut *self.context };
        assert!(
            b.ghost_columns == c.blocks.ghost_columns
                && b.owned.blocks() == c.blocks.owned.blocks()
                && b.others.blocks() == c.blocks.others.blocks(),
            "refresh: the pattern of the matrix copied first"
        );
        c.blocks = b;
        Ok(())
    }

    /// `y = A x`.
    pub fn mult(&self, x: &Vector<'p>, y: &mut Vector<'p>) -> Result<()> {
        // SAFETY: valid shell and vectors of its layout.
        check(unsafe { ffi::MatMult(self.raw, x.raw, y.raw) })
    }
}

impl Drop for BlockOperator<'_> {
    fn drop(&mut self) {
        // SAFETY: we own the reference; the context goes with the last one.
        unsafe { ffi::MatDestroy(&mut self.raw) };
    }
}

/// A matrix's local rows in blocks.
struct Blocks {
    /// This rank's rows, `[start, end)`, of `global`.
    start: usize,
    end: usize,
    global: Int,
    owned: BlockCsr,
    others: BlockCsr,
    ghost_columns: Vec<usize>,
}

impl Blocks {
    fn of(a: &Matrix<'_>) -> Result<Self> {
        let bs = a.block_size();
        let (mut start, mut end, mut global) = (0, 0, 0);
        // SAFETY: valid matrix; PETSc writes the three integers.
        unsafe {
            check(ffi::MatGetOwnershipRange(a.raw, &mut start, &mut end))?;
            check(ffi::MatGetSize(a.raw, &mut global, std::ptr::null_mut()))?;
        }
        let (start, end) = (start as usize, end as usize);
        assert!(
            start % bs == 0 && end % bs == 0,
            "rows split between ranks at block boundaries"
        );
        let reader = RowReader::new(a, start)?;
        let rows = (end - start) / bs;
        let blocks = reader.diagonal_entries(rows * bs) / (bs * bs);
        let mut split = SplitRows::new(bs, start / bs, rows, blocks);
        let (mut columns, mut values) = (Vec::new(), Vec::new());
        for r in 0..split.rows() {
            for i in 0..bs {
                columns.clear();
                values.clear();
                reader.row(r * bs + i, &mut columns, &mut values)?;
                split.add_row(i, &columns, &values);
            }
            split.end_row();
        }
        reader.finish()?;
        let (owned, others, ghost_columns) = split.finish();
        Ok(Blocks {
            start,
            end,
            global,
            owned,
            others,
            ghost_columns,
        })
    }
}

/// The local rows of a matrix, entry by entry with global column numbers: straight from
/// the compressed rows of an AIJ matrix (its diagonal and off-diagonal parts on more
/// than one rank), else through `MatGetRow`.
struct RowReader<'m> {
    a: &'m Matrix<'m>,
    /// The first global row of this rank.
    start: usize,
    /// The compressed parts and, for the off-diagonal one, its global columns.
    parts: Vec<(ffi::Mat, Compressed, Option<*const Int>)>,
}

/// One sequential AIJ matrix's rows as PETSc lends them (`MatGetRowIJ`,
/// `MatSeqAIJGetArrayRead`).
struct Compressed {
    rows: Int,
    starts: *const Int,
    columns: *const Int,
    values: *const f64,
}

impl<'m> RowReader<'m> {
    fn new(a: &'m Matrix<'m>, start: usize) -> Result<Self> {
        let mut kind: ffi::MatType = std::ptr::null();
        // SAFETY: valid matrix; PETSc returns its type name.
        check(unsafe { ffi::MatGetType(a.raw, &mut kind) })?;
        let mut reader = RowReader {
            a,
            start,
            parts: Vec::new(),
        };
        match super::read_cstr(kind).as_str() {
            "seqaij" => reader.lend(a.raw, None)?,
            "mpiaij" => {
                let (mut diag, mut off, mut colmap) =
                    (std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null());
                // SAFETY: an MPIAIJ matrix lends its two parts and the off-diagonal
                // part's global columns for as long as it lives unchanged.
                check(unsafe { ffi::MatMPIAIJGetSeqAIJ(a.raw, &mut diag, &mut off, &mut colmap) })?;
                reader.lend(diag, None)?;
                reader.lend(off, Some(colmap))?;
            }
            _ => {}
        }
        Ok(reader)
    }

    /// Borrows the compressed rows of the sequential AIJ matrix `m`.
    fn lend(&mut self, m: ffi::Mat, colmap: Option<*const Int>) -> Result<()> {
        let mut c = Compressed {
            rows: 0,
            starts: std::ptr::null(),
            columns: std::ptr::null(),
            values: std::ptr::null(),
        };
        let mut done: ffi::PetscBool = 0;
        // SAFETY: valid sequential AIJ matrix; PETSc lends its arrays until `finish`.
        unsafe {
            check(ffi::MatGetRowIJ(
                m,
                0,
                0,
                0,
                &mut c.rows,
                &mut c.starts,
                &mut c.columns,
                &mut done,
            ))?;
            assert!(done != 0, "an AIJ matrix lends its compressed rows");
            check(ffi::MatSeqAIJGetArrayRead(m, &mut c.values))?;
        }
        self.parts.push((m, c, colmap));
        Ok(())
    }

    /// The entries stored in the first `rows` rows' diagonal part (0 if not lent).
    fn diagonal_entries(&self, rows: usize) -> usize {
        self.parts.first().map_or(0, |(_, c, _)| {
            assert!(rows <= c.rows as usize, "local rows");
            // SAFETY: the row starts lent by `lend`, `c.rows + 1` of them.
            unsafe { *c.starts.add(rows) as usize }
        })
    }

    /// Appends the global columns and values of local row `row`'s stored entries.
    fn row(&self, row: usize, columns: &mut Vec<usize>, values: &mut Vec<f64>) -> Result<()> {
        if self.parts.is_empty() {
            return read_row(self.a, (self.start + row) as Int, |c, v| {
                columns.push(c as usize);
                values.push(v);
            });
        }
        for (_, c, colmap) in &self.parts {
            assert!(row < c.rows as usize, "a local row");
            // SAFETY: the arrays lent by `lend`, of `rows + 1` starts and as many columns
            // and values as the last start says; `colmap` numbers every off-diagonal
            // column.
            unsafe {
                let (s, e) = (*c.starts.add(row) as usize, *c.starts.add(row + 1) as usize);
                let js = std::slice::from_raw_parts(c.columns.add(s), e - s);
                values.extend_from_slice(std::slice::from_raw_parts(c.values.add(s), e - s));
                match colmap {
                    None => columns.extend(js.iter().map(|&j| self.start + j as usize)),
                    Some(map) => columns.extend(js.iter().map(|&j| *map.add(j as usize) as usize)),
                }
            }
        }
        Ok(())
    }

    /// Hands the lent arrays back.
    fn finish(mut self) -> Result<()> {
        for (m, mut c, _) in self.parts.drain(..) {
            let mut done: ffi::PetscBool = 0;
            // SAFETY: returns what `lend` borrowed from `m`.
            unsafe {
                check(ffi::MatSeqAIJRestoreArrayRead(m, &mut c.values))?;
                check(ffi::MatRestoreRowIJ(
                    m,
                    0,
                    0,
                    0,
                    &mut c.rows,
                    &mut c.starts,
                    &mut c.columns,
                    &mut done,
                ))?;
            }
        }
        Ok(())
    }
}

/// Whether this processor runs [`BlockCsr::mult_avx2`].
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    return is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Calls `f(column, value)` for every stored entry of global row `row` of `a`.
fn read_row(a: &Matrix<'_>, row: Int, mut f: impl FnMut(Int, f64)) -> Result<()> {
    let mut n: Int = 0;
    let mut cols: *const Int = std::ptr::null();
    let mut vals: *const f64 = std::ptr::null();
    // SAFETY: a locally owned row; PETSc lends `n` columns and values until the restore.
    unsafe {
        check(ffi::MatGetRow(a.raw, row, &mut n, &mut cols, &mut vals))?;
        if n > 0 {
            let cols = std::slice::from_raw_parts(cols, n as usize);
            let vals = std::slice::from_raw_parts(vals, n as usize);
            cols.iter().zip(vals).for_each(|(&c, &v)| f(c, v));
        }
        check(ffi::MatRestoreRow(a.raw, row, &mut n, &mut cols, &mut vals))
    }
}

/// A scatter from `a`'s column vectors to a sequential vector of the block columns
/// `columns` (global block numbers), and that vector.
fn ghost_scatter(
    a: &Matrix<'_>,
    bs: usize,
    columns: &[usize],
) -> Result<(ffi::VecScatter, ffi::Vec)> {
    let blocks: Vec<Int> = columns.iter().map(|&c| c as Int).collect();
    let (mut is, mut ghosts, mut template) = (
        std::ptr::null_mut(),
        std::ptr::null_mut(),
        std::ptr::null_mut(),
    );
    let mut scatter = std::ptr::null_mut();
    // SAFETY: PETSc copies the block indices; the index set and the template vector are
    // destroyed before returning, the scatter and ghost vector handed to the caller.
    unsafe {
        let self_comm = mpi::ffi::RSMPI_COMM_SELF;
        let made = check(ffi::ISCreateBlock(
            self_comm,
            bs as Int,
            blocks.len() as Int,
            blocks.as_ptr(),
            ffi::PetscCopyMode_PETSC_COPY_VALUES,
            &mut is,
        ))
        .and_then(|()| {
            check(ffi::VecCreateSeq(
                self_comm,
                (blocks.len() * bs) as Int,
                &mut ghosts,
            ))
        })
        .and_then(|()| {
            check(ffi::MatCreateVecs(
                a.raw,
                &mut template,
                std::ptr::null_mut(),
            ))
        })
        .and_then(|()| {
            check(ffi::VecScatterCreate(
                template,
                is,
                ghosts,
                std::ptr::null_mut(),
                &mut scatter,
            ))
        });
        ffi::ISDestroy(&mut is);
        ffi::VecDestroy(&mut template);
        if let Err(e) = made {
            ffi::VecDestroy(&mut ghosts);
            return Err(e);
        }
    }
    Ok((scatter, ghosts))
}

/// Frees a shell's [`Context`] (PETSc calls it when the shell is destroyed).
unsafe extern "C" fn destroy_context(context: *mut c_void) -> ffi::PetscErrorCode {
    // SAFETY: `context` came from `Box::into_raw` in `copy_of`, and PETSc calls this once.
    let mut c = unsafe { Box::from_raw(context as *mut Context) };
    // SAFETY: the scatter and vector belong to the context alone (null on one rank, which
    // the destroy functions accept).
    unsafe {
        ffi::VecScatterDestroy(&mut c.scatter);
        ffi::VecDestroy(&mut c.ghosts);
    }
    0
}

/// Returns PETSc's error code from the callback unless it is 0.
macro_rules! checked {
    ($call:expr) => {{
        let code = $call;
        if code != 0 {
            return code;
        }
    }};
}

/// The shell's product `y = A x`: this rank's own columns while the scatter brings the
/// others', then theirs.
unsafe extern "C" fn shell_mult(mat: ffi::Mat, x: ffi::Vec, y: ffi::Vec) -> ffi::PetscErrorCode {
    let mut context: *mut c_void = std::ptr::null_mut();
    // SAFETY: PETSc calls this with the shell made by `copy_of`, whose context is a live
    // `Context`, and vectors of its layout; the arrays are lent until their restore.
    unsafe {
        checked!(ffi::MatShellGetContext(
            mat,
            &mut context as *mut *mut c_void as *mut c_void
        ));
        let c = &*(context as *const Context);
        let (insert, forward) = (
            ffi::InsertMode_INSERT_VALUES,
            ffi::ScatterMode_SCATTER_FORWARD,
        );
        if !c.scatter.is_null() {
            checked!(ffi::VecScatterBegin(
                c.scatter, x, c.ghosts, insert, forward
            ));
        }
        let (owned, others) = (&c.blocks.owned, &c.blocks.others);
        let n = owned.rows() * owned.block_size();
        let (mut xa, mut ya): (*const f64, *mut f64) = (std::ptr::null(), std::ptr::null_mut());
        checked!(ffi::VecGetArrayRead(x, &mut xa));
        checked!(ffi::VecGetArray(y, &mut ya));
        let ys = std::slice::from_raw_parts_mut(ya, n);
        c.product(owned, std::slice::from_raw_parts(xa, n), ys, false);
        checked!(ffi::VecRestoreArrayRead(x, &mut xa));
        if !c.scatter.is_null() {
            checked!(ffi::VecScatterEnd(c.scatter, x, c.ghosts, insert, forward));
            let mut ga: *const f64 = std::ptr::null();
            checked!(ffi::VecGetArrayRead(c.ghosts, &mut ga));
            let g = std::slice::from_raw_parts(ga, c.ghost_len());
            c.product(others, g, ys, true);
            checked!(ffi::VecRestoreArrayRead(c.ghosts, &mut ga));
        }
        checked!(ffi::VecRestoreArray(y, &mut ya));
        // What PetscLogFlops (a C inline) does, so -log_view rates the product.
        ffi::petsc_TotalFlops += c.flops;
    }
    0
}
