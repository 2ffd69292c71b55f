//! Null spaces and near-null spaces.

use super::{check, ffi, Petsc, Result, Vector};
use std::marker::PhantomData;

/// A PETSc `MatNullSpace`.
pub struct NullSpace<'p> {
    pub(crate) raw: ffi::MatNullSpace,
    _p: PhantomData<&'p Petsc>,
}

impl<'p> NullSpace<'p> {
    /// Rigid-body modes from particle coordinates (a vector of block size 2).
    pub fn rigid_body(coords: &Vector<'p>) -> Result<Self> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid coordinate vector.
        check(unsafe { ffi::MatNullSpaceCreateRigidBody(coords.raw, &mut raw) })?;
        Ok(NullSpace {
            raw,
            _p: PhantomData,
        })
    }

    /// The span of `vectors`, orthonormalised here (modified Gram-Schmidt).
    pub fn from_vectors(petsc: &'p Petsc, mut vectors: Vec<Vector<'p>>) -> Result<Self> {
        for i in 0..vectors.len() {
            let (done, rest) = vectors.split_at_mut(i);
            let v = &mut rest[0];
            for q in done.iter() {
                let d = v.dot(q)?;
                v.axpy(-d, q)?;
            }
            v.normalize()?;
        }
        let raws: Vec<ffi::Vec> = vectors.iter().map(|v| v.raw).collect();
        let mut raw = std::ptr::null_mut();
        // SAFETY: PETSc takes its own references to the vectors.
        check(unsafe {
            ffi::MatNullSpaceCreate(
                petsc.comm(),
                ffi::PetscBool_PETSC_FALSE,
                raws.len() as ffi::PetscInt,
                raws.as_ptr(),
                &mut raw,
            )
        })?;
        Ok(NullSpace {
            raw,
            _p: PhantomData,
        })
    }
}

impl Drop for NullSpace<'_> {
    fn drop(&mut self) {
        // SAFETY: we own the reference.
        unsafe { ffi::MatNullSpaceDestroy(&mut self.raw) };
    }
}
