//! PETSc index sets.

use super::{check, ffi, Int, Petsc, Result};
use std::marker::PhantomData;

/// A distributed PETSc `IS` of global indices.
pub struct IndexSet<'p> {
    pub(crate) raw: ffi::IS,
    _p: PhantomData<&'p Petsc>,
}

impl<'p> IndexSet<'p> {
    /// The given global indices (this rank's share), copied.
    pub fn general(petsc: &'p Petsc, indices: &[Int]) -> Result<Self> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: PETSc copies the indices.
        check(unsafe {
            ffi::ISCreateGeneral(
                petsc.comm(),
                indices.len() as Int,
                indices.as_ptr(),
                ffi::PetscCopyMode_PETSC_COPY_VALUES,
                &mut raw,
            )
        })?;
        Ok(IndexSet {
            raw,
            _p: PhantomData,
        })
    }
}

impl Drop for IndexSet<'_> {
    fn drop(&mut self) {
        // SAFETY: we own the reference.
        unsafe { ffi::ISDestroy(&mut self.raw) };
    }
}
