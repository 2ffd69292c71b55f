//! A smoke test of the PETSc layer on its own, run under `mpirun` by `tests/petsc_layer.rs`:
//! a distributed 1D Laplacian `-u'' = 1` (h = 1, u = 0 beyond both ends) assembled through
//! `Matrix::add_blocked`, solved with CG, and checked against the discrete solution
//! `u_i = (i + 1)(n - i) / 2`; a duplicate and a copy of the same pattern keep their values
//! apart; a second `Petsc::init` is refused. A block copy (`BlockOperator`) of a matrix
//! of 2 x 2 blocks coupled across the ranks multiplies as the matrix does, and a solve
//! (and BiCG, which multiplies with the transpose too) with it as the operator gives
//! the solution with the matrix. PETSc options on the
//! command line apply (`-mat_type baij` takes the block copy's other path).

use hlsm_par::petsc::{BlockOperator, Int, Ksp, KspSettings, Matrix, Petsc, Vector};
use mpi::traits::*;

/// CG with Jacobi to 1e-12, for every solve here.
const CG_JACOBI: KspSettings<'static> = KspSettings {
    ksp_type: "cg",
    pc_type: "jacobi",
    rtol: 1e-12,
    gamg_threshold: 0.0,
};

fn main() {
    let universe = mpi::initialize().expect("MPI starts");
    let world = universe.world();
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    let args: Vec<String> = std::env::args().collect();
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
    assert_eq!(a.info().expect("info").0, 0, "no mallocs");
    let (mut x, mut b) = Vector::pair_for(&a).expect("vectors");
    b.set_all(1.0).expect("rhs");
    let mut ksp = Ksp::new(&petsc, &a, &CG_JACOBI).expect("solver");
    let outcome = ksp.solve(&mut b, &mut x, 0).expect("solve");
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
    assert_eq!(copy.info().expect("info").0, 0, "no mallocs");
    let block_iterations = block_copy(&petsc, rank, size);
    if rank == 0 {
        println!(
            "petsc smoke: {} ranks, {n} unknowns, {} CG iterations, {block_iterations} with the block copy: ok",
            size, outcome.iterations
        );
    }
}

/// A symmetric positive definite matrix of 2 x 2 blocks, 6 block rows per rank, each
/// coupled to its neighbours and to the block row half way round (on other ranks when
/// there are several), with every entry of a block distinct; its block copy's product
/// against the matrix's, then a CG solve with the copy as the operator against one with
/// the matrix. Returns the copy's CG iterations.
fn block_copy(petsc: &Petsc, rank: usize, size: usize) -> usize {
    let (local, bs) = (6, 2);
    let n = local * size;
    let (lo, hi) = (rank * local, (rank + 1) * local);
    let neighbours = |i: usize| {
        let mut js = vec![
            i,
            (i + 1) % n,
            (i + n - 1) % n,
            (i + n / 2) % n,
            (i + n - n / 2) % n,
        ];
        js.sort_unstable();
        js.dedup();
        js
    };
    let count = |inside: bool| -> Vec<Int> {
        (lo..hi)
            .map(|i| {
                neighbours(i)
                    .iter()
                    .filter(|&&j| (lo..hi).contains(&j) == inside)
                    .count() as Int
            })
            .collect()
    };
    let mut a =
        Matrix::preallocated(petsc, local, bs, &count(true), &count(false)).expect("matrix");
    // Block (i, j) for i != j: -(1 + entry / 10) with entry k of a symmetric pattern.
    let block = |i: usize, j: usize| -> [f64; 4] {
        if i == j {
            [20.0 + i as f64, 1.0, 1.0, 21.0 + i as f64]
        } else {
            let s = 1.0 + (i.min(j) * 7 + i.max(j)) as f64 / 100.0;
            let t = if i < j { 0.3 } else { 0.1 };
            let u = if i < j { 0.1 } else { 0.3 };
            [-s, -s * t, -s * u, -s * 0.5]
        }
    };
    for i in lo..hi {
        for j in neighbours(i) {
            a.add_blocked(&[i as Int], &[j as Int], &block(i, j))
                .expect("block");
        }
    }
    a.assemble().expect("assembly");
    let op = BlockOperator::copy_of(petsc, &a).expect("block copy");
    let (mut x, mut b) = Vector::pair_for(&a).expect("vectors");
    x.write(|v| {
        v.iter_mut()
            .enumerate()
            .for_each(|(k, x)| *x = 1.0 + ((lo * bs + k) % 7) as f64)
    })
    .expect("x");
    let (mut ax, mut opx) = Vector::pair_for(&a).expect("vectors");
    a.mult(&x, &mut ax).expect("A x");
    op.mult(&x, &mut opx).expect("copy x");
    let (ax, opx) = (
        ax.read(|v| v.to_vec()).unwrap(),
        opx.read(|v| v.to_vec()).unwrap(),
    );
    for (k, (p, q)) in ax.iter().zip(&opx).enumerate() {
        assert!(
            (p - q).abs() <= 1e-13 * p.abs().max(1.0),
            "row {}: {p} against {q}",
            lo * bs + k
        );
    }
    b.set_all(1.0).expect("rhs");
    let mut plain = Ksp::new(petsc, &a, &CG_JACOBI).expect("solver");
    let (mut x_plain, _) = Vector::pair_for(&a).expect("vectors");
    assert!(plain
        .solve(&mut b, &mut x_plain, 0)
        .expect("solve")
        .converged());
    let mut with_copy = Ksp::new(petsc, &a, &CG_JACOBI).expect("solver");
    with_copy.use_operator(&op, &a, true).expect("operator");
    let (mut x_copy, _) = Vector::pair_for(&a).expect("vectors");
    let outcome = with_copy.solve(&mut b, &mut x_copy, 0).expect("solve");
    assert!(outcome.converged(), "{}", outcome.reason);
    let (p, q) = (
        x_plain.read(|v| v.to_vec()).unwrap(),
        x_copy.read(|v| v.to_vec()).unwrap(),
    );
    for (p, q) in p.iter().zip(&q) {
        assert!((p - q).abs() <= 1e-9 * p.abs(), "{p} against {q}");
    }
    // BiCG multiplies with the transpose too.
    let bicg = KspSettings {
        ksp_type: "bicg",
        ..CG_JACOBI
    };
    let mut with_transpose = Ksp::new(petsc, &a, &bicg).expect("solver");
    with_transpose
        .use_operator(&op, &a, true)
        .expect("operator");
    let (mut x_bicg, _) = Vector::pair_for(&a).expect("vectors");
    let outcome_bicg = with_transpose.solve(&mut b, &mut x_bicg, 0).expect("solve");
    assert!(outcome_bicg.converged(), "{}", outcome_bicg.reason);
    let r = x_bicg.read(|v| v.to_vec()).unwrap();
    for (p, r) in p.iter().zip(&r) {
        assert!((p - r).abs() <= 1e-9 * p.abs(), "BiCG: {p} against {r}");
    }
    drop(op);
    outcome.iterations
}
