"""Small axisymmetric test bodies meshed through the MeridianMesh contract (shared by the
tests of the 3-D path)."""
import numpy as np
from skfem import MeshQuad1

from fe_import.meridian import Material, MeridianMesh, STEEL

SOFT = Material("soft_disc", 90e9, 0.3, 3400.0)


def cylinder(radius_m=0.1, length_m=0.4, n_r=2, n_y=3, r_inner_m=0.0):
    """Solid (r_inner = 0) or hollow steel cylinder centred at y = 0."""
    m = MeshQuad1.init_tensor(np.linspace(r_inner_m, radius_m, n_r + 1),
                              np.linspace(-length_m / 2, length_m / 2, n_y + 1))
    return MeridianMesh(m, np.zeros(m.t.shape[1], dtype=int), (STEEL,))


def disc_on_shaft(n_radial_shaft=1, n_radial_disc=2):
    """Steel shaft (r 0.06 m, length 0.6 m) carrying a softer, lighter disc (r 0.06..0.25 m,
    0.04 m thick) at its centre: two materials, one material interface."""
    r = np.concatenate([np.linspace(0, 0.06, n_radial_shaft + 1),
                        np.linspace(0.06, 0.25, n_radial_disc + 1)[1:]])
    y = np.array([-0.3, -0.15, -0.02, 0.02, 0.15, 0.3])
    m = MeshQuad1.init_tensor(r, y)
    rc = m.p[0, m.t].mean(axis=0)
    yc = m.p[1, m.t].mean(axis=0)
    keep = (rc < 0.06) | (np.abs(yc) < 0.02)
    t = m.t[:, keep]
    used, inv = np.unique(t, return_inverse=True)
    mesh = MeshQuad1(m.p[:, used], inv.reshape(t.shape))
    mat = (mesh.p[0, mesh.t].mean(axis=0) > 0.06).astype(int)
    return MeridianMesh(mesh, mat, (STEEL, SOFT))
