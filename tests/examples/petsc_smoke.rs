//! A smoke test of the PETSc layer on its own, run under `mpirun` by `tests/petsc_layer.rs`:
//! a distributed 1D Laplacian `-u'' = 1` (h = 1, u = 0 beyond both ends) assembled through
//! `Matrix::add_blocked`, solved with CG, and checked against the discrete solution
//! `u_i = (i + 1)(n - i) / 2`; a duplicate and a copy of the same pattern keep their values
//! apart; a second `Petsc::init` is refused.

use hlsm_par::petsc::{Int, Ksp, KspSettings, Matrix, Petsc, Vector};
use mpi::traits::*;

fn main() {
    let universe = mpi::initialize().expect("MPI starts");
    let world = universe.world();
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    let args = vec!["petsc_smoke".to_string()];
    let petsc = Petsc::init(&world, &args).expect("PETSc starts");
    assert!(
        Petsc::init(&world, &args).is_err(),
        "a second init is refused"
    );
    let local = 10;
    let n = local * size;
    let (lo, hi) = (rank * local, (rank + 1) * local);
    let diag: Vec<Int> = (lo..hi)
        .map(|i| 1 + Int::from(i > lo) + Int::from(i + 1 < hi))
        .collect();
    let offdiag: Vec<Int> = (lo..hi)
        .map(|i| Int::from(i == lo && i > 0) + Int::from(i + 1 == hi && i + 1 < n))
        .collect();
    let mut a = Matrix::preallocated(&petsc, local, 1, &diag, &offdiag).expect("matrix");
    for i in lo..hi {
        let row = [i as Int];
        a.add_blocked(&row, &row, &[2.0]).expect("diagonal");
        for j in [i.wrapping_sub(1), i + 1].into_iter().filter(|&j| j < n) {
            a.add_blocked(&row, &[j as Int], &[-1.0])
                .expect("neighbour");
        }
    }
    a.assemble().expect("assembly");
    assert_eq!(a.info().expect("info").0, 0.0, "no mallocs");
    let (mut x, mut b) = Vector::pair_for(&a).expect("vectors");
    b.set_all(1.0).expect("rhs");
    let settings = KspSettings {
        ksp_type: "cg",
        pc_type: "jacobi",
        rtol: 1e-12,
        gamg_threshold: 0.0,
    };
    let mut ksp = Ksp::new(&petsc, &a, &settings).expect("solver");
    let outcome = ksp.solve(&b, &mut x).expect("solve");
    assert!(outcome.converged(), "{}", outcome.reason);
    let worst = x
        .read(|v| {
            v.iter()
                .enumerate()
                .map(|(k, u)| {
                    let i = (lo + k) as f64;
                    (u - (i + 1.0) * (n as f64 - i) / 2.0).abs()
                })
                .fold(0.0f64, f64::max)
        })
        .expect("read");
    assert!(worst < 1e-8, "rank {rank}: error {worst:e}");
    // A duplicate holds the values; adding to it leaves the original alone; copying it
    // back into a matrix of the same pattern gives (A + I) x = A x + x.
    let mut shifted = a.duplicate().expect("duplicate");
    for i in lo..hi {
        let row = [i as Int];
        shifted.add_blocked(&row, &row, &[1.0]).expect("shift");
    }
    shifted.assemble().expect("assembly");
    let mut copy = a.duplicate().expect("duplicate");
    copy.copy_values_from(&shifted).expect("copy");
    let (mut ax, mut cx) = Vector::pair_for(&a).expect("vectors");
    a.mult(&x, &mut ax).expect("A x");
    copy.mult(&x, &mut cx).expect("(A + I) x");
    let (ax, cx, xs) = (
        ax.read(|v| v.to_vec()).expect("read"),
        cx.read(|v| v.to_vec()).expect("read"),
        x.read(|v| v.to_vec()).expect("read"),
    );
    for k in 0..local {
        assert!(
            (ax[k] - 1.0).abs() < 1e-8,
            "A x = b after the copies: {}",
            ax[k]
        );
        assert!((cx[k] - ax[k] - xs[k]).abs() < 1e-9 * xs[k].abs().max(1.0));
    }
    assert_eq!(copy.info().expect("info").0, 0.0, "no mallocs");
    if rank == 0 {
        println!(
            "petsc smoke: {} ranks, {n} unknowns, {} CG iterations: ok",
            size, outcome.iterations
        );
    }
}
