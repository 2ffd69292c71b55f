"""A third, independent P1 assembly of run/bench-peer's strip (numpy and scipy), solved
with PETSc's CG + GAMG (rigid near-null space, rtol 1e-12): how far each code's
displacement lies from it. Run by run/bench-peer:

    /usr/bin/python3 run/p1_check.py RESULT.h5 DOLFINX.npy SCENE.json OUT.json

RESULT.h5 is hlsm-par's output (its /mesh and /fields/displacement), DOLFINX.npy
DOLFINx's displacement per hlsm-par particle (run/peer.py), SCENE.json the strip's E,
nu, width, height and top traction. Writes OUT.json: the load's sum on the free DOFs
(the clamped edge x = 0 excluded), the independent solve's iterations, each code's
largest displacement difference from it (relative to the largest displacement), and the
rounding floor: the same matrix formed a second way (the arithmetic of a form compiler),
its largest entry difference from the first and the largest difference of its solution.

run/peer.py imports `p1_system` to compare DOLFINx's assembled matrix with this one.
"""
import json
import sys

import numpy as np
import scipy.sparse as sp


def element_matrices(p, tri, spec):
    """Plane-stress P1 element matrices from the corners' coordinate differences and
    E/(1-nu^2) [[1, nu, 0], [nu, 1, 0], [0, 0, (1-nu)/2]] (as hlsm-par forms them)."""
    E, nu = spec["E"], spec["nu"]
    D = E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    x, y = p[tri, 0], p[tri, 1]
    area = 0.5 * ((x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0]))
    dndx = np.stack([y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]], 1) / (2 * area[:, None])
    dndy = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], 1) / (2 * area[:, None])
    B = np.zeros((len(tri), 3, 6))
    B[:, 0, 0::2], B[:, 1, 1::2] = dndx, dndy
    B[:, 2, 0::2], B[:, 2, 1::2] = dndy, dndx  # engineering shear strain
    return np.einsum("tik,ij,tjl->tkl", B, D, B) * area[:, None, None]


def element_matrices_jacobian(p, tri, spec):
    """The same matrices formed another way, as a form compiler would: gradients through
    the inverse of the reference Jacobian, inner(lambda tr(e) I + 2 mu e, e) with
    plane-stress lambda = E nu/(1-nu^2) and mu = E/(2(1+nu)). Equal in exact arithmetic."""
    E, nu = spec["E"], spec["nu"]
    mu, lam = E / (2 * (1 + nu)), E * nu / (1 - nu**2)
    x0 = p[tri[:, 0]]
    J = np.stack([p[tri[:, 1]] - x0, p[tri[:, 2]] - x0], axis=2)  # J[t, i, j] = dx_i/dX_j
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    inv = np.stack([np.stack([J[:, 1, 1], -J[:, 0, 1]], 1), np.stack([-J[:, 1, 0], J[:, 0, 0]], 1)], 1) / det[:, None, None]
    G = np.einsum("aj,tji->tai", np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]]), inv)  # grad N_a
    K = np.zeros((len(tri), 6, 6))
    for a in range(3):
        for b in range(3):
            dot = (G[:, a] * G[:, b]).sum(1)
            for i in range(2):
                for k in range(2):
                    K[:, 2 * a + i, 2 * b + k] = lam * G[:, a, i] * G[:, b, k] + mu * (
                        G[:, a, k] * G[:, b, i] + (i == k) * dot)
    return K * (0.5 * np.abs(det))[:, None, None]


def p1_system(p, tri, spec, elements=element_matrices):
    """The plane-stress P1 stiffness (CSR, 2 DOFs per particle, x then y) from
    `elements`, the top traction's nodal loads and the free DOFs (every particle off x = 0)."""
    width, height = spec["width"], spec["height"]
    K = elements(p, tri, spec)
    dofs = np.repeat(2 * tri, 2, axis=1) + np.tile([0, 1], 3)
    n = 2 * len(p)
    A = sp.csr_matrix((K.ravel(), (np.repeat(dofs, 6, axis=1).ravel(), np.tile(dofs, (1, 6)).ravel())),
                      shape=(n, n))
    # The traction on the top edges (both ends at y = height): t L / 2 to each end.
    load = np.zeros(n)
    tol = 1e-9 * width
    for e in range(3):
        a, b = tri[:, e], tri[:, (e + 1) % 3]
        top = (np.abs(p[a, 1] - height) < tol) & (np.abs(p[b, 1] - height) < tol)
        length = np.hypot(*(p[b[top]] - p[a[top]]).T)
        for c in range(2):
            np.add.at(load, 2 * a[top] + c, spec["traction"][c] * length / 2)
            np.add.at(load, 2 * b[top] + c, spec["traction"][c] * length / 2)
    free = np.repeat(np.abs(p[:, 0]) > tol, 2)
    return A, load, free


def solve(A, load, free, p):
    """The free DOFs' system solved by CG + GAMG with the rigid modes, rtol 1e-12."""
    from petsc4py import PETSc
    serial = PETSc.COMM_SELF
    idx = np.flatnonzero(free)
    Af = A[idx][:, idx].tocsr()
    M = PETSc.Mat().createAIJ(size=Af.shape, csr=(Af.indptr, Af.indices, Af.data), comm=serial)
    M.setBlockSize(2)
    xy = p[free[0::2]]
    modes = np.zeros((3, len(idx)))
    modes[0, 0::2], modes[1, 1::2] = 1.0, 1.0
    modes[2, 0::2], modes[2, 1::2] = -xy[:, 1], xy[:, 0]
    q, _ = np.linalg.qr(modes.T)
    vecs = [PETSc.Vec().createWithArray(q[:, k].copy(), comm=serial) for k in range(3)]
    M.setNearNullSpace(PETSc.NullSpace().create(vectors=vecs, comm=serial))
    ksp = PETSc.KSP().create(serial)
    ksp.setOperators(M)
    ksp.setType("cg")
    ksp.getPC().setType("gamg")
    ksp.setTolerances(rtol=1e-12)
    b = PETSc.Vec().createWithArray(load[idx].copy(), comm=serial)
    x = b.duplicate()
    ksp.solve(b, x)
    if ksp.getConvergedReason() <= 0:
        sys.exit(f"p1_check: the solve diverged ({ksp.getConvergedReason()})")
    u = np.zeros(len(load))
    u[idx] = x.getArray()
    return u, ksp.getIterationNumber()


if __name__ == "__main__":
    import h5py
    import petsc4py
    petsc4py.init([])
    h5_path, npy_path, scene_path, out_path = sys.argv[1:5]
    spec = json.load(open(scene_path))
    with h5py.File(h5_path, "r") as f:
        p = f["/mesh/points"][...]
        tri = f["/mesh/triangles"][...].astype(np.int64)
        ours = f["/fields/displacement"][:, :2].ravel()  # uz, zeros, left out
    theirs = np.load(npy_path).ravel()
    A, load, free = p1_system(p, tri, spec)
    u, iterations = solve(A, load, free, p)
    # The same matrix formed another way: how far rounding alone moves the answer.
    other, _, _ = p1_system(p, tri, spec, element_matrices_jacobian)
    entries = float(abs(other - A).max() / abs(A).max())
    u_other, _ = solve(other, load, free, p)
    del other
    scale = np.abs(u).max()
    result = {"dofs": len(load), "top_length": float(load[1::2].sum() / spec["traction"][1]),
              "free_load": [float(load[free][0::2].sum()), float(load[free][1::2].sum())],
              "iterations": iterations,
              "difference": {name: float(np.abs(v - u).max() / scale)
                             for name, v in [("hlsm-par", ours), ("DOLFINx", theirs)]},
              "rounding": {"entries": entries, "displacement": float(np.abs(u_other - u).max() / scale)}}
    json.dump(result, open(out_path, "w"), indent=1)
