//! A diagonal change of variables that gives every unknown a length. hlsm's strain DOFs
//! are dimensionless while displacements are lengths, so their rows of the stiffness are
//! about `l^2` times smaller than the displacement rows (`l` the bond length). Algebraic
//! multigrid measures connection strength on the entries, sees the strain DOFs as weakly
//! connected, and its iterations grow with refinement (CG + GAMG on the cantilever: 22 at
//! 961 particles, 76 at 9.8e5; 21-22 scaled, `study solvers`). The linear system is therefore solved for `l exx` and
//! `l eyy` (with `l` the root-mean-square bond-piece length): with `D = diag(1, 1, 1/l,
//! 1/l)` per particle, physical unknowns `u = D v`, the system is `D K D v = D f`. Every
//! value that enters or leaves a PETSc vector goes through this type; displacements are
//! unchanged, so reactions read on displacement rows are too.

use crate::lattice::Figures;
use crate::methods::{Dof, Method};
use crate::petsc::Petsc;
use nalgebra::DMatrix;

/// The PETSc option that turns the scaling off (to measure what it is for).
pub const NO_DOF_SCALING: &str = "-hlsm_no_dof_scaling";

/// The scale of each DOF of a particle block: physical = `factor` x system.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DofScale {
    factor: [f64; 4],
    bs: usize,
}

impl DofScale {
    /// The scaling `method` needs on `lattice`: strain DOFs times the root-mean-square
    /// bond-piece length for hlsm, none otherwise.
    pub fn new(method: Method, lattice: &Figures) -> Self {
        let bs = method.dofs_per_particle();
        if !method.has_strain_dofs() {
            return DofScale::identity(bs);
        }
        let length = (lattice.alpha2d * lattice.area / lattice.bond_pieces() as f64).sqrt();
        Self::with_strain_length(bs, length)
    }

    /// [`DofScale::new`], or none under the option [`NO_DOF_SCALING`].
    pub fn for_run(petsc: &Petsc, method: Method, lattice: &Figures) -> crate::petsc::Result<Self> {
        Ok(if petsc.has_option(NO_DOF_SCALING)? {
            DofScale::identity(method.dofs_per_particle())
        } else {
            DofScale::new(method, lattice)
        })
    }

    /// No scaling for block size `bs`.
    pub fn identity(bs: usize) -> Self {
        DofScale {
            factor: [1.0; 4],
            bs,
        }
    }

    /// Strain DOFs solved for as `length` x strain.
    pub fn with_strain_length(bs: usize, length: f64) -> Self {
        assert!(length.is_finite() && length > 0.0, "strain scale {length}");
        let mut factor = [1.0; 4];
        for dof in [Dof::Exx, Dof::Eyy] {
            factor[dof.index()] = 1.0 / length;
        }
        DofScale { factor, bs }
    }

    /// DOFs per particle block.
    pub fn block_size(&self) -> usize {
        self.bs
    }

    /// Physical value per unit system value of component `c` of a block.
    fn at(&self, c: usize) -> f64 {
        self.factor[c]
    }

    /// A matrix over whole particle blocks `K` becomes `D K D`.
    pub fn matrix(&self, k: &mut DMatrix<f64>) {
        if self.factor == [1.0; 4] {
            return; // fem, lsm: nothing to do on the assembly's hot path
        }
        let bs = self.bs;
        assert_eq!(k.nrows() % bs, 0);
        for j in 0..k.ncols() {
            for i in 0..k.nrows() {
                k[(i, j)] *= self.at(i % bs) * self.at(j % bs);
            }
        }
    }

    /// An unknown's physical value (a prescribed value, an initial guess) as the system's.
    pub fn unknown_to_system(&self, c: usize, value: f64) -> f64 {
        value / self.at(c)
    }

    /// A system unknown as its physical value.
    pub fn unknown_to_physical(&self, c: usize, value: f64) -> f64 {
        value * self.at(c)
    }

    /// A right-hand-side entry (a generalised force) as the system's.
    pub fn load_to_system(&self, c: usize, value: f64) -> f64 {
        value * self.at(c)
    }

    /// Whole blocks of unknowns, physical to system, in place.
    pub fn unknowns_to_system(&self, v: &mut [f64]) {
        let bs = self.bs;
        v.iter_mut()
            .enumerate()
            .for_each(|(i, x)| *x = self.unknown_to_system(i % bs, *x));
    }

    /// Whole blocks of unknowns, system to physical, in place.
    pub fn unknowns_to_physical(&self, v: &mut [f64]) {
        let bs = self.bs;
        v.iter_mut()
            .enumerate()
            .for_each(|(i, x)| *x = self.unknown_to_physical(i % bs, *x));
    }

    /// Whole blocks of loads, physical to system, in place.
    pub fn loads_to_system(&self, v: &mut [f64]) {
        let bs = self.bs;
        v.iter_mut()
            .enumerate()
            .for_each(|(i, x)| *x = self.load_to_system(i % bs, *x));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// The scaled system has the same solution and the same energy: with `u = D v`,
    /// `(D K D) v = D f` and `v' D K D v = u' K u`, for a random SPD `K` over two blocks.
    #[test]
    fn the_scaled_system_solves_to_the_same_physical_unknowns_and_energy() {
        let s = DofScale::with_strain_length(4, 0.01);
        let n = 8;
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let k = &a * a.transpose() + DMatrix::identity(n, n);
        let f = DVector::from_fn(n, |i, _| (i as f64 - 3.5) * 0.3);
        let u = k.clone().cholesky().unwrap().solve(&f);
        let mut ks = k.clone();
        s.matrix(&mut ks);
        let mut fs = f.as_slice().to_vec();
        s.loads_to_system(&mut fs);
        let v = ks.clone().cholesky().unwrap().solve(&DVector::from_vec(fs));
        let mut back = v.as_slice().to_vec();
        s.unknowns_to_physical(&mut back);
        for i in 0..n {
            assert!((back[i] - u[i]).abs() <= 1e-12 * u.amax(), "{i}");
        }
        let energy = |m: &DMatrix<f64>, x: &DVector<f64>| (x.transpose() * m * x)[(0, 0)];
        assert!((energy(&ks, &v) - energy(&k, &u)).abs() <= 1e-12 * energy(&k, &u));
        // Strain unknowns are the physical ones times the length; displacements unchanged.
        assert!((v[2] - u[2] * 0.01).abs() <= 1e-9 * v[2].abs());
        assert!((v[0] - u[0]).abs() <= 1e-12 * u.amax());
        let mut g = [1.0, 2.0, 300.0, 400.0];
        s.unknowns_to_system(&mut g);
        assert_eq!(g, [1.0, 2.0, 3.0, 4.0]);
    }

    /// hlsm's strain rows and columns scale by `1/l` each; fem and lsm are untouched.
    #[test]
    fn only_strain_entries_scale() {
        let mut k = DMatrix::from_element(4, 4, 1.0);
        DofScale::with_strain_length(4, 0.5).matrix(&mut k);
        assert_eq!(k[(0, 1)], 1.0);
        assert_eq!(k[(0, 2)], 2.0);
        assert_eq!(k[(3, 2)], 4.0);
        let mut k2 = DMatrix::from_element(6, 6, 1.0);
        DofScale::identity(2).matrix(&mut k2);
        assert!(k2.iter().all(|&x| x == 1.0));
    }
}
