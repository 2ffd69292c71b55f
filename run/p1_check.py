"""A third, independent P1 assembly of run/bench-peer's strip (numpy and scipy, no
solver): the residual each code's displacement leaves in it says which one solves the
plain P1 problem. Run by run/bench-peer:

    /usr/bin/python3 run/p1_check.py RESULT.h5 DOLFINX.npy SCENE.json OUT.json

RESULT.h5 is hlsm-par's output (its /mesh and /fields/displacement), DOLFINX.npy
DOLFINx's displacement per hlsm-par particle (run/peer.py), SCENE.json the strip's E,
nu, width, height and top traction. Writes OUT.json: the load's sum on the free DOFs
(the clamped edge x = 0 excluded) and, per code, the residual's 2-norm over the load's
and its net force on the free DOFs.
"""
import json
import sys

import h5py
import numpy as np
import scipy.sparse as sp

h5_path, npy_path, scene_path, out_path = sys.argv[1:5]
spec = json.load(open(scene_path))
with h5py.File(h5_path, "r") as f:
    p = f["/mesh/points"][...]
    tri = f["/mesh/triangles"][...].astype(np.int64)
    ours = f["/fields/displacement"][...]
theirs = np.load(npy_path)

E, nu, width, height = spec["E"], spec["nu"], spec["width"], spec["height"]
D = E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])  # plane stress
x, y = p[tri, 0], p[tri, 1]
area = 0.5 * ((x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0]))
dndx = np.stack([y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]], 1) / (2 * area[:, None])
dndy = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], 1) / (2 * area[:, None])
B = np.zeros((len(tri), 3, 6))
B[:, 0, 0::2], B[:, 1, 1::2] = dndx, dndy
B[:, 2, 0::2], B[:, 2, 1::2] = dndy, dndx  # engineering shear strain
K = np.einsum("tik,ij,tjl->tkl", B, D, B) * area[:, None, None]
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
result = {"dofs": n, "top_length": float(load[1::2].sum() / spec["traction"][1]),
          "free_load": [float(load[free][0::2].sum()), float(load[free][1::2].sum())]}
for name, u in [("hlsm-par", ours), ("DOLFINx", theirs)]:
    r = (A @ u.ravel() - load)[free]
    result[name] = {"relative_residual": float(np.linalg.norm(r) / np.linalg.norm(load[free])),
                    "net_force": [float(r[0::2].sum()), float(r[1::2].sum())]}
json.dump(result, open(out_path, "w"), indent=1)
