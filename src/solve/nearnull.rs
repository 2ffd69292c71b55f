//! Near-null space for algebraic multigrid. For 2 DOFs per particle: the rigid-body
//! modes. For hlsm: the rigid-body modes with zeros in the strain DOFs, plus the two
//! linear-dependence vectors (uniform `exx`, uniform `eyy`). Pinning one particle's
//! strain DOFs makes those two nonsingular but leaves them almost without energy
//! everywhere else; without them GAMG's iterations double with every refinement.

use crate::partition::local::LocalLattice;
use crate::petsc::{NullSpace, Petsc, Result, Vector};

/// The PETSc option that leaves hlsm's two dependence vectors out (to measure what they
/// are for).
pub const RIGID_ONLY: &str = "-hlsm_near_null_rigid_only";

/// The near-null space for block size 2 (3 modes) or 4 (5 modes); with `loose` (per
/// owned particle), zero on the particles of loose bodies (taken out of the solve), so it
/// spans the modes of the bodies that remain. Each rank gives its owned rows.
pub fn rigid_body_modes<'p>(
    petsc: &'p Petsc,
    local: &LocalLattice,
    bs: usize,
    loose: Option<&[bool]>,
) -> Result<NullSpace<'p>> {
    let owned = 0..local.owned;
    let coords_of = |k: usize| local.lattice.points[k];
    let live = |k: usize| loose.is_none_or(|l| !l[k]);
    let rigid_only = petsc.has_option(RIGID_ONLY)?;
    if bs == 2 && loose.is_none() {
        let mut coords = Vector::new(petsc, owned.len() * 2, 2)?;
        coords.write(|v| {
            for k in 0..owned.len() {
                v[2 * k..2 * k + 2].copy_from_slice(&coords_of(k));
            }
        })?;
        return NullSpace::rigid_body(&coords);
    }
    let count = if bs == 2 || rigid_only { 3 } else { 5 };
    let mut modes = Vec::with_capacity(count);
    for mode in 0..count {
        let mut m = Vector::new(petsc, owned.len() * bs, bs)?;
        m.write(|v| {
            v.fill(0.0);
            for k in (0..owned.len()).filter(|&k| live(k)) {
                let [x, y] = coords_of(k);
                let d = match mode {
                    0 => [1.0, 0.0, 0.0, 0.0],
                    1 => [0.0, 1.0, 0.0, 0.0],
                    2 => [-y, x, 0.0, 0.0],
                    3 => [0.0, 0.0, 1.0, 0.0],
                    _ => [0.0, 0.0, 0.0, 1.0],
                };
                v[bs * k..bs * (k + 1)].copy_from_slice(&d[..bs]);
            }
        })?;
        modes.push(m);
    }
    NullSpace::from_vectors(petsc, modes)
}
