"""DOLFINx on hlsm-par's own lattice: P1 elasticity with the same supports, load, near-null
space and PETSc options as hlsm-par's fem, timed per stage. Run by run/bench-peer:

    mpirun -n RANKS /usr/bin/python3 run/peer.py RESULT.h5 SCENE.json OUT.json [PETSc options]

RESULT.h5 is hlsm-par's output (its /mesh and its /fields/displacement's ux, uy, which the
DOLFINx displacement is compared with); SCENE.json holds E, nu, the strip's width and
height and the top traction. Writes OUT.json on rank 0: seconds per stage (the slowest
rank), iterations, the largest difference from hlsm-par's displacement relative to its
largest displacement, and (on one rank) the largest difference between DOLFINx's
stiffness and run/p1_check.py's independent assembly relative to its largest entry; and
OUT_displacement.npy, DOLFINx's displacement per hlsm-par particle.
"""
import json
import logging
import os
import sys
import time

import h5py
import numpy as np
import scipy.sparse as sp
import ufl
from mpi4py import MPI
import petsc4py
petsc4py.init(sys.argv)
from petsc4py import PETSc

import dolfinx
from dolfinx import fem, mesh as dmesh
from dolfinx.fem.petsc import apply_lifting, assemble_matrix, assemble_vector, set_bc

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from p1_check import p1_system

logging.getLogger().setLevel(logging.WARNING)  # not the form compiler's INFO lines
comm = MPI.COMM_WORLD
h5_path, scene_path, out_path = sys.argv[1:4]
spec = json.load(open(scene_path))
opts = PETSc.Options()

# hlsm-par's lattice, read on rank 0 and distributed by DOLFINx.
if comm.rank == 0:
    with h5py.File(h5_path, "r") as f:
        points = f["/mesh/points"][...]
        cells = f["/mesh/triangles"][...].astype(np.int64)
        reference = f["/fields/displacement"][:, :2]  # uz, a column of zeros, left out
else:
    points, cells, reference = np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64), None
domain = ufl.Mesh(ufl.VectorElement("Lagrange", "triangle", 1))
msh = dmesh.create_mesh(comm, cells, points, domain)
V = fem.VectorFunctionSpace(msh, ("Lagrange", 1))

E, nu = spec["E"], spec["nu"]
mu = E / (2 * (1 + nu))
lam = E * nu / (1 - nu**2)  # plane stress
def sigma(u):
    eps = ufl.sym(ufl.grad(u))
    return lam * ufl.tr(eps) * ufl.Identity(2) + 2 * mu * eps

tol = 1e-9 * spec["width"]
clamped = dmesh.locate_entities_boundary(msh, 1, lambda x: np.isclose(x[0], 0.0, atol=tol))
bc = fem.dirichletbc(np.zeros(2, dtype=PETSc.ScalarType),
                     fem.locate_dofs_topological(V, 1, clamped), V)
top = dmesh.locate_entities_boundary(msh, 1, lambda x: np.isclose(x[1], spec["height"], atol=tol))
tags = dmesh.meshtags(msh, 1, np.sort(top), np.ones(len(top), dtype=np.int32))
ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)
u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
t = fem.Constant(msh, np.array(spec["traction"], dtype=PETSc.ScalarType))
a = fem.form(ufl.inner(sigma(u), ufl.sym(ufl.grad(v))) * ufl.dx)
L = fem.form(ufl.inner(t, v) * ds(1))

def timed(f):
    comm.Barrier()
    start = time.perf_counter()
    value = f()
    comm.Barrier()
    return value, comm.allreduce(time.perf_counter() - start, op=MPI.MAX)

def assemble():
    A = assemble_matrix(a, bcs=[bc])
    A.assemble()
    b = assemble_vector(L)
    apply_lifting(b, [a], bcs=[[bc]])
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    set_bc(b, [bc])
    return A, b
(A, b), t_assemble = timed(assemble)

# The rigid-body modes, as hlsm-par gives GAMG.
def rigid_modes():
    index_map, bs = V.dofmap.index_map, V.dofmap.index_map_bs
    n = index_map.size_local
    x = V.tabulate_dof_coordinates()[:n]
    basis = [dolfinx.la.create_petsc_vector(index_map, bs) for _ in range(3)]
    with basis[0].localForm() as b0, basis[1].localForm() as b1, basis[2].localForm() as b2:
        arr = [np.asarray(b0), np.asarray(b1), np.asarray(b2)]
        for q in arr:
            q[:] = 0.0
        arr[0][0:bs * n:2] = 1.0
        arr[1][1:bs * n:2] = 1.0
        arr[2][0:bs * n:2] = -x[:, 1]
        arr[2][1:bs * n:2] = x[:, 0]
    dolfinx.la.orthonormalize(basis)
    return PETSc.NullSpace().create(vectors=basis)
null_space, t_null_space = timed(rigid_modes)
A.setNearNullSpace(null_space)
t_assemble += t_null_space

ksp = PETSc.KSP().create(comm)
ksp.setOperators(A)
ksp.setFromOptions()
_, t_setup = timed(ksp.setUp)
uh = fem.Function(V)
_, t_solve = timed(lambda: ksp.solve(b, uh.vector))
uh.x.scatter_forward()
if ksp.getConvergedReason() <= 0:
    if comm.rank == 0:
        print(f"peer.py: DOLFINx's solve diverged ({ksp.getConvergedReason()})", file=sys.stderr)
    sys.exit(1)

# Back to hlsm-par's particle numbering: per cell, geometry nodes and P1 dofs share an order.
n_owned = V.dofmap.index_map.size_local
# The hlsm-par particle of each of this rank's DOF blocks (owned first, then ghosts).
particle = np.empty(n_owned + V.dofmap.index_map.num_ghosts, dtype=np.int64)
particle[V.dofmap.list.array] = np.asarray(msh.geometry.input_global_indices)[msh.geometry.dofmap.array]

# DOLFINx's stiffness against run/p1_check.py's independent numpy assembly of the same
# lattice, entry by entry in hlsm-par's particle numbering (one rank: the whole matrix).
matrix_difference = None
if comm.size == 1:
    K0 = assemble_matrix(a)
    K0.assemble()
    indptr, indices, data = K0.getValuesCSR()
    n = K0.getSize()[0]
    to_ours = np.empty(n, dtype=np.int64)
    to_ours[0::2], to_ours[1::2] = 2 * particle, 2 * particle + 1
    P = sp.csr_matrix((np.ones(n), (to_ours, np.arange(n))), shape=(n, n))
    theirs_k = P @ sp.csr_matrix((data, indices, indptr), shape=(n, n)) @ P.T
    independent, _, _ = p1_system(points, cells, spec)
    matrix_difference = float(abs(theirs_k - independent).max() / abs(independent).max())
    del K0, theirs_k, independent, P
load_sum = comm.allreduce(b.getArray().reshape(-1, 2)[: n_owned].sum(axis=0), op=MPI.SUM)
values = uh.x.array.reshape(-1, 2)[:n_owned]
ids = particle[:n_owned]
all_ids, all_values = comm.gather(ids, root=0), comm.gather(values, root=0)
if comm.rank == 0:
    mine = np.zeros_like(reference)
    mine[np.concatenate(all_ids)] = np.concatenate(all_values)
    # Kept for the bench's comparison of each code with itself on another rank count.
    np.save(out_path[:-len(".json")] + "_displacement.npy", mine)
    gap = np.abs(mine - reference).max(axis=1)
    worst = int(gap.argmax())
    diff = gap[worst] / np.abs(reference).max()
    json.dump({
        "ranks": comm.size,
        "dofs": int(A.getSize()[0]),
        "assemble_s": t_assemble,  # with the load, the supports and the near-null space
        "setup_s": t_setup,
        "solve_s": t_solve,
        "iterations": ksp.getIterationNumber(),
        "min_uy": float(mine[:, 1].min()),
        "max_relative_difference": float(diff),
        "matrix_difference": matrix_difference,
        "free_load_sum": [float(c) for c in load_sum],
        "where": [float(c) for c in points[worst]],
        "hlsm_par_there": [float(c) for c in reference[worst]],
        "dolfinx_there": [float(c) for c in mine[worst]],
        "dolfinx": dolfinx.__version__,
    }, open(out_path, "w"), indent=1)
