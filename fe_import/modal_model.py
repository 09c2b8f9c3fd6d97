"""The wheelset modal model: what fe_import hands to the simulation.

This is the contract between ``fe_import`` (which builds it) and ``app`` (which couples it).
Axes: x along the track (direction of travel), y along the axle (spin axis), z vertical up;
origin at the axle centre. SI units throughout.

With q the modal coordinates (mass-normalised free-free modes Phi, the first ``n_rigid`` rigid),
the Eulerian equations of motion at spin speed Omega (rad/s) are

    q'' + (Omega * gyroscopic + D) q'
        + (Lambda + Omega^2 (convective_stiffness + geometric_stiffness)) q
        = Omega^2 centrifugal_force + Phi(u_P)^T F_P

with gyroscopic = Phi^T (V - V^T) Phi (skew, so that 2 Omega G = Omega * gyroscopic),
convective_stiffness = Phi^T (A - C) Phi (symmetric negative semi-definite),
geometric_stiffness = Phi^T K_g Phi per unit Omega^2 (centrifugal pre-stress),
centrifugal_force = Phi^T c, Lambda = diag((2 pi f_i)^2), D = diag(2 zeta_i omega_i).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class StressSection:
    """Axial normal stress sigma_yy per unit modal coordinate at points of one axle section.

    Attributes
    ----------
    name: section label (e.g. "body_midway_discs").
    y_m: axial position of the section (m).
    radius_m: radius of the outer surface at the section (m).
    angles_rad: (n_points,) spatial angle theta of each point about +y, measured from +z towards
        +x, i.e. the point is at (R sin theta, y, R cos theta). The spin (Omega > 0 about +y for
        travel in +x) carries a material point from theta_0 to theta_0 + Omega t.
    points_m: (n_points, 3) spatial positions (x, y, z) of the points (m).
    stress_modes_pa: (n_points, n_modes) sigma_yy at each point per unit modal coordinate (Pa).
    """

    name: str
    y_m: float
    radius_m: float
    angles_rad: np.ndarray
    points_m: np.ndarray
    stress_modes_pa: np.ndarray


@dataclass(frozen=True)
class WheelsetModalModel:
    """Mass-normalised free-free modal model of the wheelset with its Eulerian matrices.

    Attributes
    ----------
    frequencies_hz: (n,) free-free natural frequencies (Hz); rigid modes ~0.
    nodal_diameters: (n,) circumferential harmonic n of each mode (0 = axisymmetric).
    mode_types: (n,) labels such as "rigid", "bending", "torsion", "axial", "umbrella", "wheel".
    n_rigid: number of rigid-body modes (6), stored first.
    mass_kg: total mass (kg).
    inertia_kg_m2: (3, 3) inertia tensor about the centre of mass (kg m^2).
    gyroscopic_per_omega: (n, n) Phi^T (V - V^T) Phi (kg-normalised, 1/1): damping term = Omega * this.
    convective_stiffness_per_omega2: (n, n) Phi^T (A - C) Phi; stiffness term = Omega^2 * this.
    geometric_stiffness_per_omega2: (n, n) Phi^T K_g Phi per unit Omega^2.
    centrifugal_force_per_omega2: (n,) Phi^T c; force = Omega^2 * this (m per modal mass).
    damping_ratio: (n,) modal damping ratio (0 on rigid modes by default, 0.01 on flexible).
    point_modes: name -> (3, n) displacement rows (x, y, z) at named spatial points (m per unit q).
        At least "contact_left", "contact_right" (bottom of each tread, y = -/+ s) and
        "journal_left", "journal_right" (journal centres on the axle axis).
    points_m: name -> (3,) position of each named point (m).
    sections: stress sections (see StressSection).
    static_correction: number of static-correction (attachment) shapes included in the basis.
        The augmented basis is re-orthogonalised (reduced eigen-solve), so every matrix above
        still refers to mass-normalised Ritz vectors with diagonal stiffness Lambda.
    metadata: free-form JSON-able facts (inputs hash, code version, mesh size, timings).
    """

    frequencies_hz: np.ndarray
    nodal_diameters: np.ndarray
    mode_types: tuple
    n_rigid: int
    mass_kg: float
    inertia_kg_m2: np.ndarray
    gyroscopic_per_omega: np.ndarray
    convective_stiffness_per_omega2: np.ndarray
    geometric_stiffness_per_omega2: np.ndarray
    centrifugal_force_per_omega2: np.ndarray
    damping_ratio: np.ndarray
    point_modes: dict
    points_m: dict
    sections: tuple
    static_correction: int = 0
    metadata: dict = field(default_factory=dict)

    @property
    def n_modes(self) -> int:
        return int(len(self.frequencies_hz))

    @property
    def omega_squared(self) -> np.ndarray:
        """Lambda = diag((2 pi f_i)^2) (1/s^2)."""
        return (2.0 * np.pi * np.asarray(self.frequencies_hz)) ** 2

    def subset(self, indices) -> "WheelsetModalModel":
        """The model restricted to the modes ``indices`` (e.g. range(n_rigid) for the rigid
        wheelset); every matrix, row and stress mode is sliced consistently."""
        idx = np.asarray(indices, int)
        ix = np.ix_(idx, idx)
        sections = tuple(
            StressSection(s.name, s.y_m, s.radius_m, s.angles_rad, s.points_m, np.asarray(s.stress_modes_pa)[:, idx])
            for s in self.sections)
        return WheelsetModalModel(
            frequencies_hz=np.asarray(self.frequencies_hz)[idx],
            nodal_diameters=np.asarray(self.nodal_diameters)[idx],
            mode_types=tuple(self.mode_types[i] for i in idx),
            n_rigid=int(np.count_nonzero(idx < self.n_rigid)),
            mass_kg=self.mass_kg,
            inertia_kg_m2=self.inertia_kg_m2,
            gyroscopic_per_omega=np.asarray(self.gyroscopic_per_omega)[ix],
            convective_stiffness_per_omega2=np.asarray(self.convective_stiffness_per_omega2)[ix],
            geometric_stiffness_per_omega2=np.asarray(self.geometric_stiffness_per_omega2)[ix],
            centrifugal_force_per_omega2=np.asarray(self.centrifugal_force_per_omega2)[idx],
            damping_ratio=np.asarray(self.damping_ratio)[idx],
            point_modes={k: np.asarray(v)[:, idx] for k, v in self.point_modes.items()},
            points_m=dict(self.points_m),
            sections=sections,
            static_correction=0 if idx.size <= self.n_rigid else self.static_correction,
            metadata=dict(self.metadata, subset_of=self.n_modes),
        )

    def rigid(self) -> "WheelsetModalModel":
        """The rigid wheelset: the same equations keeping only the rigid modes."""
        return self.subset(range(self.n_rigid))
