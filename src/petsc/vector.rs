//! Distributed PETSc vectors.

use super::{check, ffi, Int, Matrix, Petsc, Result};
use std::marker::PhantomData;

/// A distributed PETSc `Vec`.
pub struct Vector<'p> {
    pub(crate) raw: ffi::Vec,
    _p: PhantomData<&'p Petsc>,
}

impl<'p> Vector<'p> {
    pub(crate) fn wrap(raw: ffi::Vec) -> Self {
        Vector {
            raw,
            _p: PhantomData,
        }
    }

    /// A vector with `local` entries on this rank and block size `bs`.
    pub fn new(petsc: &'p Petsc, local: usize, bs: usize) -> Result<Self> {
        let mut raw: ffi::Vec = std::ptr::null_mut();
        // SAFETY: creates a new object on PETSc's communicator.
        unsafe {
            check(ffi::VecCreate(petsc.comm(), &mut raw))?;
            let v = Vector::wrap(raw);
            check(ffi::VecSetSizes(raw, local as Int, -1))?;
            check(ffi::VecSetBlockSize(raw, bs as Int))?;
            check(ffi::VecSetType(raw, ffi::VECMPI.as_ptr() as *const _))?;
            Ok(v)
        }
    }

    /// Two vectors laid out like the columns and rows of `mat`.
    pub fn pair_for(mat: &Matrix<'p>) -> Result<(Self, Self)> {
        let (mut x, mut b) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: valid assembled matrix.
        check(unsafe { ffi::MatCreateVecs(mat.raw, &mut x, &mut b) })?;
        Ok((Vector::wrap(x), Vector::wrap(b)))
    }

    /// Sets every entry to `value`.
    pub fn set_all(&mut self, value: f64) -> Result<()> {
        // SAFETY: valid vector.
        check(unsafe { ffi::VecSet(self.raw, value) })
    }

    /// First global index owned here and one past the last.
    pub fn ownership_range(&self) -> Result<(usize, usize)> {
        let (mut lo, mut hi) = (0, 0);
        // SAFETY: valid vector.
        check(unsafe { ffi::VecGetOwnershipRange(self.raw, &mut lo, &mut hi) })?;
        Ok((lo as usize, hi as usize))
    }

    /// Reads this rank's entries.
    pub fn read<T>(&self, f: impl FnOnce(&[f64]) -> T) -> Result<T> {
        let (lo, hi) = self.ownership_range()?;
        let mut p: *const f64 = std::ptr::null();
        // SAFETY: PETSc hands out hi - lo contiguous entries until the restore.
        unsafe {
            check(ffi::VecGetArrayRead(self.raw, &mut p))?;
            let out = f(std::slice::from_raw_parts(p, hi - lo));
            check(ffi::VecRestoreArrayRead(self.raw, &mut p))?;
            Ok(out)
        }
    }

    /// Writes this rank's entries.
    pub fn write<T>(&mut self, f: impl FnOnce(&mut [f64]) -> T) -> Result<T> {
        let (lo, hi) = self.ownership_range()?;
        let mut p: *mut f64 = std::ptr::null_mut();
        // SAFETY: exclusive access to hi - lo contiguous entries until the restore.
        unsafe {
            check(ffi::VecGetArray(self.raw, &mut p))?;
            let out = f(std::slice::from_raw_parts_mut(p, hi - lo));
            check(ffi::VecRestoreArray(self.raw, &mut p))?;
            Ok(out)
        }
    }

    /// Global dot product.
    pub fn dot(&self, other: &Vector<'p>) -> Result<f64> {
        let mut d = 0.0;
        // SAFETY: two valid vectors of the same layout.
        check(unsafe { ffi::VecDot(self.raw, other.raw, &mut d) })?;
        Ok(d)
    }

    /// `self += a * x`.
    pub fn axpy(&mut self, a: f64, x: &Vector<'p>) -> Result<()> {
        // SAFETY: two valid vectors of the same layout.
        check(unsafe { ffi::VecAXPY(self.raw, a, x.raw) })
    }

    /// Scales to unit 2-norm and returns the former norm.
    pub fn normalize(&mut self) -> Result<f64> {
        let mut n = 0.0;
        // SAFETY: valid vector.
        check(unsafe { ffi::VecNormalize(self.raw, &mut n) })?;
        Ok(n)
    }

    /// The largest absolute entry: the max norm, which no sum of squares under- or
    /// overflows.
    pub fn max_abs(&self) -> Result<f64> {
        let mut n = 0.0;
        // SAFETY: valid vector.
        check(unsafe { ffi::VecNorm(self.raw, ffi::NormType_NORM_INFINITY, &mut n) })?;
        Ok(n)
    }

    /// Multiplies every entry by `2^k`, exactly ([`crate::pow2`]).
    pub fn scale_by_power_of_two(&mut self, k: i32) -> Result<()> {
        if k != 0 {
            for f in crate::pow2::factors(k) {
                // SAFETY: valid vector.
                check(unsafe { ffi::VecScale(self.raw, f) })?;
            }
        }
        Ok(())
    }

    /// Global sum of the entries.
    pub fn sum(&self) -> Result<f64> {
        let mut s = 0.0;
        // SAFETY: valid vector.
        check(unsafe { ffi::VecSum(self.raw, &mut s) })?;
        Ok(s)
    }

    /// Global length.
    pub fn global_len(&self) -> Result<usize> {
        let mut n = 0;
        // SAFETY: valid vector.
        check(unsafe { ffi::VecGetSize(self.raw, &mut n) })?;
        Ok(n as usize)
    }
}

impl Drop for Vector<'_> {
    fn drop(&mut self) {
        // SAFETY: we own the reference.
        unsafe { ffi::VecDestroy(&mut self.raw) };
    }
}
