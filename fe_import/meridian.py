"""Meridian (r, y) mesh of the axisymmetric wheelset: the 2-D section that is revolved.

Contract shared by the semi-analytic (Fourier-harmonic) model and the 3-D revolved mesh:
``MeridianMesh.mesh`` is a scikit-fem ``MeshQuad1`` with straight-sided quadrilaterals whose
point coordinates are p[0] = r (radius, m, >= 0) and p[1] = y (axial position, m).
``material_index[e]`` selects ``materials[...]`` for element e.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic material (SI)."""

    name: str
    youngs_modulus_pa: float
    poisson_ratio: float
    density_kg_m3: float


STEEL = Material("steel", 210e9, 0.3, 7850.0)


@dataclass(frozen=True)
class MeridianMesh:
    """Quadrilateral mesh of the meridian half-plane r >= 0 (see module docstring)."""

    mesh: object  # skfem.MeshQuad1, p[0] = r (m), p[1] = y (m)
    material_index: np.ndarray
    materials: tuple
