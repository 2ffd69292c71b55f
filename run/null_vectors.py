"""The smallest eigenvalues of a solver matrix that hlsm-par dumped, where their vectors
lie, and what pinning them does to CG + GAMG. How the damaged fracture lattices were
found singular (README, Fracture):

    mpirun -n 2 target/release/hlsm-par fracture_3pb --lattice-size 1.36 --method hlsm \\
        --strategy event --out DIR -ksp_view_mat binary:A.bin -ksp_view_rhs binary:b.bin
    /usr/bin/python3 run/null_vectors.py A.bin b.bin K [PINS]

K is the solve (1 = the first); the matrix is the constrained, DOF-scaled one in
PETSc's numbering (blocks of 4 DOFs for hlsm). Prints the 10 smallest eigenvalues
(scipy's shift-invert Lanczos), the largest diagonal entry, each of the lowest PINS
vectors' support, and CG + GAMG (threshold 0.01, rtol 1e-8, no near-null space)
iterations as it is and with the largest component of each of those PINS vectors
pinned. Needs Debian's petsc4py and scipy (/usr/bin/python3).
"""
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from petsc4py import PETSc


def nth(path, k, kind):
    """The k-th (1-based) matrix or vector of a PETSc binary file."""
    viewer = PETSc.Viewer().createBinary(path, "r", comm=PETSc.COMM_SELF)
    for _ in range(k):
        obj = kind().create(comm=PETSc.COMM_SELF)
        if kind is PETSc.Mat:
            obj.setType("aij")
        obj.load(viewer)
    return obj


def cg_iterations(s, b, pins):
    s = s.tolil(copy=True)
    b = b.copy()
    for r in pins:
        s[r, :] = 0
        s[:, r] = 0
        s[r, r] = 1.0
        b[r] = 0.0
    s = s.tocsr()
    a = PETSc.Mat().createAIJ(size=s.shape, csr=(s.indptr, s.indices, s.data), comm=PETSc.COMM_SELF)
    a.setBlockSize(4)
    a.assemble()
    ksp = PETSc.KSP().create(comm=PETSc.COMM_SELF)
    ksp.setOperators(a)
    ksp.setType("cg")
    ksp.getPC().setType("gamg")
    PETSc.Options()["pc_gamg_threshold"] = 0.01
    ksp.setTolerances(rtol=1e-8)
    ksp.setFromOptions()
    x, rhs = a.createVecs()
    rhs.setArray(b)
    ksp.solve(rhs, x)
    return ksp.getIterationNumber(), ksp.getConvergedReason()


def main():
    a_path, b_path, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
    pins = int(sys.argv[4]) if len(sys.argv) > 4 else 0
    m = nth(a_path, k, PETSc.Mat)
    ai, aj, av = m.getValuesCSR()
    n = m.getSize()[0]
    s = sp.csr_matrix((av, aj, ai), shape=(n, n))
    b = nth(b_path, k, PETSc.Vec).getArray().copy()
    top = s.diagonal().max()
    vals, vecs = sla.eigsh(s.tocsc(), k=10, sigma=-1e-6 * top, which="LM")
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    print(f"solve {k}: {n} DOFs, largest diagonal {top:.4g}")
    print("smallest eigenvalues:", " ".join(f"{v:.3g}" for v in vals))
    chosen = []
    for j in range(pins):
        e = np.abs(vecs[:, j])
        big = np.where(e > 1e-2 * e.max())[0]
        print(f"vector {j}: {len(big)} DOFs above 1 % of its largest, by DOF {np.bincount(big % 4, minlength=4).tolist()}")
        chosen.append(int(np.argmax(e)))
    print("CG + GAMG iterations, reason:", *cg_iterations(s, b, []))
    if chosen:
        print(f"pinned at {chosen}:", *cg_iterations(s, b, chosen))


main()
