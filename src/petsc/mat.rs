//! Distributed sparse matrices (AIJ with a block size).

use super::{check, ffi, IndexSet, Int, NullSpace, Petsc, Result, Vector};
use std::marker::PhantomData;

/// A distributed PETSc `Mat`.
pub struct Matrix<'p> {
    pub(crate) raw: ffi::Mat,
    bs: usize,
    _p: PhantomData<&'p Petsc>,
}

impl<'p> Matrix<'p> {
    /// A square AIJ matrix with `local_blocks` block rows of size `bs` on this rank,
    /// preallocated with exactly `diag[i]` / `offdiag[i]` blocks in block row `i` inside
    /// / outside this rank's column range. `-mat_type` may override AIJ. Inserting
    /// outside the preallocated pattern is an error, not a malloc.
    pub fn preallocated(
        petsc: &'p Petsc,
        local_blocks: usize,
        bs: usize,
        diag: &[Int],
        offdiag: &[Int],
    ) -> Result<Self> {
        assert_eq!(diag.len(), local_blocks, "one diagonal count per block row");
        assert_eq!(
            offdiag.len(),
            local_blocks,
            "one off-diagonal count per block row"
        );
        let n = (local_blocks * bs) as Int;
        let mut raw = std::ptr::null_mut();
        // SAFETY: creates a new matrix (owned by `m` at once, so an error destroys it).
        check(unsafe { ffi::MatCreate(petsc.comm(), &mut raw) })?;
        let m = Matrix {
            raw,
            bs,
            _p: PhantomData,
        };
        // SAFETY: configures the new matrix; the count arrays outlive the call.
        unsafe {
            check(ffi::MatSetSizes(raw, n, n, -1, -1))?;
            check(ffi::MatSetType(raw, ffi::MATAIJ.as_ptr() as *const _))?;
            check(ffi::MatSetBlockSize(raw, bs as Int))?;
            check(ffi::MatSetFromOptions(raw))?;
            check(ffi::MatXAIJSetPreallocation(
                raw,
                bs as Int,
                diag.as_ptr(),
                offdiag.as_ptr(),
                std::ptr::null(),
                std::ptr::null(),
            ))?;
        }
        m.set_pattern_options()?;
        Ok(m)
    }

    /// No allocation outside the preallocated pattern; symmetric for good.
    fn set_pattern_options(&self) -> Result<()> {
        // SAFETY: valid matrix.
        unsafe {
            check(ffi::MatSetOption(
                self.raw,
                ffi::MatOption_MAT_NEW_NONZERO_ALLOCATION_ERR,
                1,
            ))?;
            check(ffi::MatSetOption(self.raw, ffi::MatOption_MAT_SYMMETRIC, 1))?;
            check(ffi::MatSetOption(
                self.raw,
                ffi::MatOption_MAT_SYMMETRY_ETERNAL,
                1,
            ))
        }
    }

    /// `y = A x`.
    pub fn mult(&self, x: &Vector<'p>, y: &mut Vector<'p>) -> Result<()> {
        // SAFETY: valid matrix and vectors of its layout (made by `Vector::pair_for`).
        check(unsafe { ffi::MatMult(self.raw, x.raw, y.raw) })
    }

    /// Makes an insertion outside the nonzero pattern an error even where it would
    /// need no allocation (`MAT_NEW_NONZERO_LOCATION_ERR`): reassembly must hit the
    /// first assembly's pattern exactly.
    pub fn freeze_pattern(&mut self) -> Result<()> {
        // SAFETY: valid matrix.
        check(unsafe {
            ffi::MatSetOption(self.raw, ffi::MatOption_MAT_NEW_NONZERO_LOCATION_ERR, 1)
        })
    }

    /// Promises that this rank adds values to its own rows only
    /// (`MAT_NO_OFF_PROC_ENTRIES`): an assembly then sends nothing, and PETSc refuses an
    /// entry of another rank's row.
    pub fn own_rows_only(&mut self) -> Result<()> {
        // SAFETY: valid matrix.
        check(unsafe { ffi::MatSetOption(self.raw, ffi::MatOption_MAT_NO_OFF_PROC_ENTRIES, 1) })
    }

    /// The block size.
    pub fn block_size(&self) -> usize {
        self.bs
    }

    /// Adds a dense row-major block of values at block rows `rows` and block columns
    /// `cols` (global block indices): `values` holds `rows * cols * bs^2` entries.
    pub fn add_blocked(&mut self, rows: &[Int], cols: &[Int], values: &[f64]) -> Result<()> {
        assert_eq!(
            values.len(),
            rows.len() * cols.len() * self.bs * self.bs,
            "MatSetValuesBlocked: values for {} x {} blocks of size {}",
            rows.len(),
            cols.len(),
            self.bs
        );
        // SAFETY: index and value arrays sized as PETSc reads them (checked above).
        check(unsafe {
            ffi::MatSetValuesBlocked(
                self.raw,
                rows.len() as Int,
                rows.as_ptr(),
                cols.len() as Int,
                cols.as_ptr(),
                values.as_ptr(),
                ffi::InsertMode_ADD_VALUES,
            )
        })
    }

    /// Finishes assembly (communicates off-rank contributions).
    pub fn assemble(&mut self) -> Result<()> {
        // SAFETY: valid matrix.
        unsafe {
            check(ffi::MatAssemblyBegin(
                self.raw,
                ffi::MatAssemblyType_MAT_FINAL_ASSEMBLY,
            ))?;
            check(ffi::MatAssemblyEnd(
                self.raw,
                ffi::MatAssemblyType_MAT_FINAL_ASSEMBLY,
            ))
        }
    }

    /// A second matrix with the same layout, pattern and values.
    pub fn duplicate(&self) -> Result<Matrix<'p>> {
        let mut raw: ffi::Mat = std::ptr::null_mut();
        // SAFETY: valid matrix; PETSc creates the copy.
        check(unsafe {
            ffi::MatDuplicate(self.raw, ffi::MatDuplicateOption_MAT_COPY_VALUES, &mut raw)
        })?;
        let m = Matrix {
            raw,
            bs: self.bs,
            _p: PhantomData,
        };
        m.set_pattern_options()?;
        Ok(m)
    }

    /// Overwrites the values with those of `other`, which has the same nonzero pattern
    /// (a [`Matrix::duplicate`] of this one or of the same origin).
    pub fn copy_values_from(&mut self, other: &Matrix<'p>) -> Result<()> {
        assert_eq!(self.bs, other.bs, "MatCopy: block sizes differ");
        // SAFETY: valid matrices; SAME_NONZERO_PATTERN is the caller's promise (PETSc
        // compares the nonzero counts, not the column indices).
        check(unsafe { ffi::MatCopy(other.raw, self.raw, ffi::MatStructure_SAME_NONZERO_PATTERN) })
    }

    /// Zeroes all values, keeping the nonzero pattern.
    pub fn zero_entries(&mut self) -> Result<()> {
        // SAFETY: valid matrix.
        check(unsafe { ffi::MatZeroEntries(self.raw) })
    }

    /// Global `(mallocs during assembly, nonzeros used)`: counts, which PETSc gives as
    /// doubles (exact below 2^53).
    pub fn info(&self) -> Result<(u64, u64)> {
        let mut info = std::mem::MaybeUninit::<ffi::MatInfo>::zeroed();
        // SAFETY: PETSc fills the struct.
        check(unsafe {
            ffi::MatGetInfo(self.raw, ffi::MatInfoType_MAT_GLOBAL_SUM, info.as_mut_ptr())
        })?;
        // SAFETY: initialised by the call above (and zeroed before).
        let info = unsafe { info.assume_init() };
        Ok((info.mallocs as u64, info.nz_used as u64))
    }

    /// Eliminates the rows and columns `rows` symmetrically: `diag` on their diagonal,
    /// `b[rows] = diag * x[rows]` and `b -= A[:, rows] x[rows]` elsewhere.
    pub fn zero_rows_columns(
        &mut self,
        rows: &IndexSet<'p>,
        diag: f64,
        x: &Vector<'p>,
        b: &mut Vector<'p>,
    ) -> Result<()> {
        // SAFETY: valid matrix, index set and vectors of matching layout.
        check(unsafe { ffi::MatZeroRowsColumnsIS(self.raw, rows.raw, diag, x.raw, b.raw) })
    }

    /// Mean of the diagonal entries.
    pub fn diagonal_mean(&self) -> Result<f64> {
        let d = self.diagonal()?;
        Ok(d.sum()? / d.global_len()? as f64)
    }

    /// Multiplies every entry by `2^k`, exactly ([`crate::pow2`]).
    pub fn scale_by_power_of_two(&mut self, k: i32) -> Result<()> {
        if k != 0 {
            for f in crate::pow2::factors(k) {
                // SAFETY: valid assembled matrix.
                check(unsafe { ffi::MatScale(self.raw, f) })?;
            }
        }
        Ok(())
    }

    /// The largest absolute diagonal entry.
    pub fn diagonal_max_abs(&self) -> Result<f64> {
        self.diagonal()?.max_abs()
    }

    /// The diagonal as a vector of the row layout.
    fn diagonal(&self) -> Result<Vector<'p>> {
        let (d, _) = Vector::pair_for(self)?;
        // SAFETY: valid matrix and vector of its row layout.
        check(unsafe { ffi::MatGetDiagonal(self.raw, d.raw) })?;
        Ok(d)
    }

    /// Gives algebraic multigrid its near-null space.
    pub fn set_near_null_space(&mut self, sp: &NullSpace<'p>) -> Result<()> {
        // SAFETY: PETSc takes a reference.
        check(unsafe { ffi::MatSetNearNullSpace(self.raw, sp.raw) })
    }
}

impl Drop for Matrix<'_> {
    fn drop(&mut self) {
        // SAFETY: we own the reference.
        unsafe { ffi::MatDestroy(&mut self.raw) };
    }
}
