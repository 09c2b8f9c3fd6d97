"""The coupled Exudyn system: Eulerian (or rigid) modal wheelset, primary suspension, cyclic
track(s) and the moving Hertz contacts.

Coordinates and objects (all linear parts are constant matrices inside Exudyn's C++ solver; the
only per-step Python work is one pre-step update of the moving contact rows and the Hertz law,
``app.contact.series``):

* wheel node, n modal coordinates q_w, one ObjectGenericODE2 with

      M_w = I,  D_w = diag(2 zeta_i omega_i) + Omega * Phi^T (V - V^T) Phi + D_susp,
      K_w = Lambda + Omega^2 Phi^T (A - C + K_g) Phi + K_susp,
      f_w = Omega^2 Phi^T c + Phi(journals)^T P_journal + Phi^T (rho g),

  where K_susp = sum_j R_j^T diag(k_x, k_y, k_z) R_j and R_j = Phi(journal_j) (3 x n) is the
  journal's displacement row block (spring to a fixed bogie frame).
* per modelled track, the exact cyclic blocks of its (M, C, K) (rail modal coordinates +
  sleepers in their DFT basis) gathered into ~10 groups of ~64 coordinates, one node and one
  ObjectGenericODE2 per group (no coupling between groups). In the symmetric case one track
  carries both wheels and its matrices are doubled: it stands for the two identical rails
  moving together (exactly the symmetric part of the motion).
* a contact node with coordinates [e_left, e_right, S_{j,g} ...] and zero mass:
  S_{j,g} = w_{j,g}(x_c)^T q_{j,g} is group g's share of the rail displacement under the
  wheels on track j (linear constraints whose rows are refreshed at the start of every step,
  x_c = x_0 + V t), and e_k = Phi_z(contact_k) q_w - sum_g S_{track(k),g} is the
  wheel-minus-rail displacement at contact k (a constant linear constraint). The Hertz force
  acts on e_k:

      F_k = C_H max(delta_k, 0)^1.5,   delta_k = r_k(x_c) - e_k - (c_rail(x_c) + c_wheel) F_k

  (r_k the irregularity; c_rail the track's truncated-mode flexibility under the load and
  c_wheel the wheelset's static correction, both in series, so F_k solves a scalar equation).
  The constraint reactions carry +F_k to the wheel (upwards, at the contact point) and -F_k to
  the rail: the Lagrange multipliers give an arrow-shaped sparse Jacobian instead of the dense
  rank-one block a direct force coupling would create.
* the spin perturbation (the rigid rotation about the axle) is held at zero: Omega is
  prescribed, and without tangential contact forces nothing else restrains it. This assembly
  (generalized-alpha) has normal contact only; the tangential (FASTSIM) contact with the free
  spin is coupled in the force assembly (app.coupled.system_explicit), and a case asking for it
  with generalized-alpha is refused (app.config.case).

Signs: z up; displacements positive up; delta > 0 is compression.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import exudyn as exu
import numpy as np
import scipy.sparse as sp
from exudyn.itemInterface import (
    MarkerNodeCoordinates,
    NodeGenericODE2,
    ObjectConnectorCoordinateVector,
    ObjectGenericODE2,
    SensorNode,
)

from app.config.parameters import IntegratorSettings, SuspensionParameters
from app.contact.series import SeriesHertzContacts
from app.coupled.track_form import CyclicTrackForm

WHEELS = ("left", "right")


@dataclass
class WheelsetOperators:
    """The wheel node's constant matrices and loads (modal units, see the module docstring):
    K_w, D_w, f_w (centrifugal + journal forces + gravity), K_susp, the journal force (N), the
    modal weights of a unit vertical translation and of the spin rotation."""

    stiffness: np.ndarray
    damping: np.ndarray
    force: np.ndarray
    suspension_stiffness: np.ndarray
    journal_force_n: float
    vertical_modal_weight: np.ndarray
    spin_coefficients: np.ndarray


@dataclass
class CoupledSystem:
    """Handles of an assembled coupled system (built by :func:`build_coupled_system`)."""

    SC: object
    mbs: object
    wheel_node: int
    wheel_object: int
    track_groups: list  # per track: [(node, block-coordinate indices), ...]
    contact_node: int
    n_tracks: int
    wheel_track: tuple  # track index of each wheel
    rail_constraints: list  # (object, track j, index array)
    tracks: list
    sensors: dict
    speed_m_per_s: float
    x0_m: float
    omega_rad_per_s: float
    contacts: SeriesHertzContacts
    operators: WheelsetOperators
    frozen: dict = field(default_factory=lambda: {"static": False})
    wheel_force_static: np.ndarray | None = None

    @property
    def cyclic_length_m(self) -> float:
        return self.tracks[0].params.cyclic_length_m

    @property
    def wheel_force(self) -> np.ndarray:
        return self.operators.force

    @property
    def suspension_stiffness_modal(self) -> np.ndarray:
        return self.operators.suspension_stiffness

    def update_rows(self, t: float) -> None:
        """Refresh the moving rail rows w_{j,g}(x_c) of the share constraints, x_c = x_0 + V t."""
        x = (self.x0_m + self.speed_m_per_s * t) % self.cyclic_length_m
        rows = [tr.rail_row(x) for tr in self.tracks]
        for obj, j, idx in self.rail_constraints:
            self.mbs.SetObjectParameter(obj, "scalingMarker0", rows[j][idx][None, :])

    def contact_position_m(self, t: float) -> float:
        """x_c = x_0 + V t (m); the static solver's "time" is a load parameter: x_c = x_0."""
        return self.x0_m if self.frozen["static"] else self.x0_m + self.speed_m_per_s * t

    # state access shared with the force-coupled assembly (app.coupled.system_explicit)
    def set_wheel_load(self, force_modal: np.ndarray) -> None:
        """The wheel object's load vector f_w (modal, n)."""
        self.mbs.SetObjectParameter(self.wheel_object, "forceVector", np.asarray(force_modal))

    def wheel_modal_coordinates(self) -> np.ndarray:
        """The wheelset modal coordinates q_w of the current state."""
        return np.asarray(self.mbs.GetNodeOutput(self.wheel_node, exu.OutputVariableType.Coordinates))

    def contact_approach(self) -> np.ndarray:
        """e_k (m), the wheel-minus-rail displacement at each contact, of the current state."""
        return np.asarray(self.mbs.GetNodeOutput(self.contact_node, exu.OutputVariableType.Coordinates))[:2]


def _matrix_container(A) -> "exu.MatrixContainer":
    mc = exu.MatrixContainer()
    A = sp.csr_matrix(A)
    A.eliminate_zeros()
    mc.SetWithSparseMatrix(A)
    return mc


def _add_linear_object(mbs, node, mass, damping, stiffness, force=None) -> int:
    """ObjectGenericODE2 M q'' + C q' + K q = f with constant sparse matrices.

    A jacobianUserFunction returning an empty matrix makes Exudyn add K and C to the Jacobian
    analytically instead of differentiating the object numerically over all its coordinates
    (2n + 1 residual evaluations): measured 58.8 -> 1.2 ms per Jacobian for the 626-dof track,
    identical results (benchmarks/README.md)."""
    n = mass.shape[0]
    empty = exu.MatrixContainer()
    empty.SetWithSparseMatrix(np.zeros((0, 3)), numberOfRows=n, numberOfColumns=n)

    def no_extra_jacobian(mbs_, t, item, q, q_t, f_ode2, f_ode2_t):
        return empty

    kw = {} if force is None else {"forceVector": np.asarray(force, float)}
    return mbs.AddObject(ObjectGenericODE2(nodeNumbers=[node], massMatrix=_matrix_container(mass),
                                           stiffnessMatrix=_matrix_container(stiffness),
                                           dampingMatrix=_matrix_container(damping),
                                           jacobianUserFunction=no_extra_jacobian, **kw))


def rigid_field_coefficients(point_modes: dict, points: dict, n_rigid: int, field_fn) -> np.ndarray:
    """Coefficients a (n_rigid,) with sum_k a_k phi_k(u_p) = field_fn(u_p) at all named points.

    Used to express a rigid displacement field (unit vertical translation, unit rotation about
    the axle) in the mass-normalised rigid modes; for a mass-normalised basis a_k equals
    int rho phi_k . field dV (the modal weight), so the field must be a rigid motion. Solved by
    least squares over all named points; a residual above 1e-6 relative raises."""
    rows, rhs = [], []
    for name, R in point_modes.items():
        rows.append(np.asarray(R)[:, :n_rigid])
        rhs.append(field_fn(np.asarray(points[name], float)))
    A = np.vstack(rows)
    b = np.concatenate(rhs)
    a, *_ = np.linalg.lstsq(A, b, rcond=None)
    resid = np.linalg.norm(A @ a - b) / max(np.linalg.norm(b), 1e-300)
    if resid > 1e-6:
        raise ValueError(f"rigid modes do not reproduce the rigid field (relative residual {resid:.2e})")
    return a


def rigid_rotation_rows(wheelset) -> np.ndarray:
    """(3, n) rigid rotation angles (rad about x, y, z, per unit modal coordinate) of the
    wheelset: with A (6, n_rigid) the coefficients of the six unit rigid fields (translations
    along x, y, z, rotations about x, y, z through the origin; ``rigid_field_coefficients``), a
    rigid motion theta (6,) has q = A^T theta, so theta = A^-T q_rigid. Zero on the flexible
    modes (their local rotations are not in the tangential contact's spin creepage)."""
    pm, nr = wheelset.point_modes, wheelset.n_rigid
    if nr != 6:
        raise ValueError(f"the rigid rotation rows need the 6 rigid modes, the model has {nr}")
    fields = [lambda u: np.array([1.0, 0.0, 0.0]), lambda u: np.array([0.0, 1.0, 0.0]),
              lambda u: np.array([0.0, 0.0, 1.0]), lambda u: np.array([0.0, -u[2], u[1]]),
              lambda u: np.array([u[2], 0.0, -u[0]]), lambda u: np.array([-u[1], u[0], 0.0])]
    A = np.vstack([rigid_field_coefficients(pm, wheelset.points_m, nr, f) for f in fields])
    out = np.zeros((3, wheelset.n_modes))
    out[:, :nr] = np.linalg.inv(A.T)[3:]
    return out


def wheelset_operators(wheelset, omega_rad_per_s: float, suspension: SuspensionParameters, axle_load_n: float,
                       gravity_m_per_s2: float, with_geometric: bool = True) -> WheelsetOperators:
    """K_w = K(Omega) + K_susp, D_w = D(Omega) + D_susp (the model's own Eulerian operators,
    fe_import.modal_model) and f_w = Omega^2 Phi^T c + Phi(journals)^T P_journal + Phi^T rho g.
    K_susp = sum_j R_j^T diag(k_x, k_y, k_z) R_j with R_j = Phi(journal_j) (3 x n).
    ``with_geometric=False`` drops Omega^2 K_g from K(Omega) (the FFRF comparison)."""
    n, nr, pm = wheelset.n_modes, wheelset.n_rigid, wheelset.point_modes
    kdiag, cdiag = suspension.stiffness_diag, suspension.damping_diag
    Ksus = np.zeros((n, n))
    Csus = np.zeros((n, n))
    for side in WHEELS:
        R = np.asarray(pm[f"journal_{side}"], float)
        Ksus += R.T @ (kdiag[:, None] * R)
        Csus += R.T @ (cdiag[:, None] * R)
    Kw = wheelset.stiffness_at(omega_rad_per_s, with_geometric=with_geometric) + Ksus
    Dw = wheelset.damping_at(omega_rad_per_s) + Csus
    # static loads: journal forces (axle load minus wheelset weight, shared equally) and gravity
    g = gravity_m_per_s2
    weight = wheelset.mass_kg * g
    journal_force = 0.5 * (axle_load_n - weight)
    if journal_force < 0:
        raise ValueError(f"axle_load_n = {axle_load_n}: must exceed the wheelset weight {weight:.0f} N")
    fw = wheelset.centrifugal_force_at(omega_rad_per_s)
    for side in WHEELS:
        fw = fw + np.asarray(pm[f"journal_{side}"], float)[2] * (-journal_force)
    a_vert = rigid_field_coefficients(pm, wheelset.points_m, nr, lambda u: np.array([0.0, 0.0, 1.0]))
    fw[:nr] += -g * a_vert  # int rho phi_k.(0,0,-g) dV = -g a_k (mass-normalised modes; sum a_k^2 = mass)
    spin = rigid_field_coefficients(pm, wheelset.points_m, nr, lambda u: np.array([u[2], 0.0, -u[0]]))
    return WheelsetOperators(stiffness=Kw, damping=Dw, force=fw, suspension_stiffness=Ksus,
                             journal_force_n=journal_force, vertical_modal_weight=a_vert, spin_coefficients=spin)


def _new_node(mbs, n: int) -> int:
    return mbs.AddNode(NodeGenericODE2(numberOfODE2Coordinates=n, referenceCoordinates=[0.0] * n,
                                       initialCoordinates=[0.0] * n, initialCoordinates_t=[0.0] * n))


def _add_track_groups(mbs, tracks, group_size: int, scale: float) -> list:
    """The exact cyclic blocks of each track, gathered into groups of about ``group_size``
    coordinates; one node + one ObjectGenericODE2 (constant sparse matrices) per group.
    Exudyn's cost per item grows with the square of its coordinate count (a connector on a
    626-coordinate node costs ~2 ms per residual), so medium groups are the fast choice."""
    track_groups = []
    for tr in tracks:
        groups = []
        for idx in tr.groups(group_size):
            node = _new_node(mbs, len(idx))
            sub = np.ix_(idx, idx)
            _add_linear_object(mbs, node, scale * tr.mass_sparse[sub], scale * tr.damping_sparse[sub],
                               scale * tr.stiffness_sparse[sub])
            groups.append((node, idx))
        track_groups.append(groups)
    return track_groups


def _add_hertz_object(mbs, contact_node: int, nc: int, contacts: SeriesHertzContacts, position: Callable) -> int:
    """The Hertz law on the contact node's e_k coordinates: the user force F_k(x_c, e_k) and its
    analytic Jacobian dF/d(delta) = k_H / (1 + c k_H) (app.contact.series); the constraint
    reactions carry +F_k to the wheel and -F_k to the rail."""
    force = np.zeros(nc)

    def hertz_force(mbs_, t, item, q, q_t):
        F = contacts.forces(position(t), (q[0], q[1]))
        force[0] = F[0]
        force[1] = F[1]
        return force

    def hertz_jacobian(mbs_, t, item, q, q_t, f_ode2, f_ode2_t):
        J = np.zeros((nc, nc))
        k = contacts.tangent_stiffness(position(t), (q[0], q[1]))
        J[0, 0] = f_ode2 * k[0]
        J[1, 1] = f_ode2 * k[1]
        return J

    return mbs.AddObject(ObjectGenericODE2(nodeNumbers=[contact_node], massMatrix=np.zeros((nc, nc)),
                                           stiffnessMatrix=np.zeros((nc, nc)), forceUserFunction=hertz_force,
                                           jacobianUserFunction=hertz_jacobian))


def add_rail_share_constraints(mbs, m_contact: int, nc: int, share_index, track_groups, tracks, x_m: float) -> list:
    """The group shares S_{j,g} - w_{j,g}(x) q_{j,g} = 0 on the contact node (marker ``m_contact``,
    ``nc`` coordinates, S_{j,g} at 2 + i): one constraint per group, rows at x (m) refreshed every
    step. Returns [(object, track j, group indices), ...]."""
    out = []
    for i, (j, g) in enumerate(share_index):
        node, idx = track_groups[j][g]
        Xs = np.zeros((1, nc))
        Xs[0, 2 + i] = 1.0
        row = tracks[j].rail_row(x_m)
        obj = mbs.AddObject(ObjectConnectorCoordinateVector(
            markerNumbers=[mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=node)), m_contact],
            scalingMarker0=row[idx][None, :], scalingMarker1=Xs))
        out.append((obj, j, idx))
    return out


def _add_constraints(mbs, wheel_node, contact_node, pm, share_index, track_groups, tracks, wheel_track, x0_m,
                     spin, n, nr) -> list:
    """The linear constraints: wheel rows e_k + sum_g S_{track(k),g} - Phi_z(contact_k) q_w = 0,
    group shares S_{j,g} - w_{j,g}(x_c) q_{j,g} = 0 (rows refreshed every step), and the held
    spin perturbation spin^T q_w = 0. Returns the share constraints (object, track, indices)."""
    nc = 2 + len(share_index)
    L = tracks[0].params.cyclic_length_m
    m_wheel = mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=wheel_node))
    m_contact = mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=contact_node))
    X_wheel = np.vstack([np.asarray(pm[f"contact_{s}"], float)[2] for s in WHEELS])
    X_c = contact_share_rows(wheel_track, share_index)
    mbs.AddObject(ObjectConnectorCoordinateVector(markerNumbers=[m_wheel, m_contact],
                                                  scalingMarker0=X_wheel, scalingMarker1=X_c))
    rail_constraints = add_rail_share_constraints(mbs, m_contact, nc, share_index, track_groups, tracks, x0_m % L)
    # spin perturbation held (the second marker is the contact node with a zero scaling row: a
    # ground marker gives no equation here)
    mbs.AddObject(ObjectConnectorCoordinateVector(
        markerNumbers=[m_wheel, m_contact], scalingMarker1=np.zeros((1, nc)),
        scalingMarker0=np.concatenate([spin, np.zeros(n - nr)])[None, :]))
    return rail_constraints


def track_forms(tracks: Sequence, symmetric: bool):
    """(track forms, wheel_track): the tracks in their cyclic block form and the track index of
    each wheel; one track (both wheels, symmetric) or two (left, right)."""
    forms = [t if isinstance(t, CyclicTrackForm) else CyclicTrackForm(t) for t in tracks]
    if len(forms) != (1 if symmetric else 2):
        raise ValueError("symmetric=True takes exactly one track model, symmetric=False two (left, right)")
    return forms, ((0, 0) if symmetric else (0, 1))


def contact_share_rows(wheel_track, share_index) -> np.ndarray:
    """X_c (2, 2 + n_shares): the contact node's rows of the constraint w_k = e_k + sum_g S_{j(k),g}
    (the approach e_k plus the rail shares of the groups of wheel k's track j(k))."""
    X_c = np.zeros((2, 2 + len(share_index)))
    for k in range(2):
        X_c[k, k] = 1.0
        for i, (j, g) in enumerate(share_index):
            if j == wheel_track[k]:
                X_c[k, 2 + i] = 1.0
    return X_c


def series_contacts(tracks, wheel_track, hertz_constant_n_per_m15: float, irregularities: Callable,
                    residual_flexibility: bool, wheel_residual_flexibility_m_per_n) -> SeriesHertzContacts:
    """The two contacts' Hertz law in series with the residual flexibilities. In the symmetric
    case the rail under wheel k deflects by c F_k (exact for symmetric motion, the only motion the
    one-rail model represents; asymmetric cases use two rails)."""
    rail_flex = ([tracks[wheel_track[k]].load_point_flexibility for k in range(2)]
                 if residual_flexibility else None)
    return SeriesHertzContacts(float(hertz_constant_n_per_m15), irregularities, rail_flex,
                               tuple(float(v) for v in wheel_residual_flexibility_m_per_n),
                               tracks[0].params.cyclic_length_m)


def build_coupled_system(
    wheelset,
    tracks: Sequence,
    hertz_constant_n_per_m15: float,
    irregularities: Callable,
    speed_m_per_s: float,
    axle_load_n: float,
    wheel_radius_m: float,
    suspension: SuspensionParameters = SuspensionParameters(),
    integrator: IntegratorSettings = IntegratorSettings(),
    symmetric: bool = True,
    x0_m: float = 0.0,
    gravity_m_per_s2: float = 9.81,
    residual_flexibility: bool = True,
    wheel_residual_flexibility_m_per_n=(0.0, 0.0),
    geometric_stiffness: bool = True,
) -> CoupledSystem:
    """Assemble the coupled Exudyn system (see the module docstring for the equations).

    wheelset: a :class:`fe_import.modal_model.WheelsetModalModel` (its first n_rigid modes rigid).
    tracks: one track model (symmetric=True, both wheels on it, matrices doubled) or two
        (left, right) with ``mass_sparse``, ``damping_sparse``, ``stiffness_sparse``,
        ``rail_displacement_rows(x)`` and ``load_point_flexibility(x)``.
    irregularities: r(x_m) -> (2,) irregularity under the left and right wheel (m, + raises
        the rail surface / lowers the wheel centre path: it increases compression).
    speed_m_per_s: V > 0; the wheelset spins at Omega = V / wheel_radius_m (m).
    axle_load_n: total vertical load of the wheelset on the rails (wheelset weight included).
    residual_flexibility: add the track's truncated-mode flexibility under the contact in series
        with the Hertz spring.
    wheel_residual_flexibility_m_per_n: (left, right) quasi-static vertical flexibility of the
        wheelset modes left out of the model at each contact point (m/N), also in series (the
        static correction of the wheel at the load point; see Simulation).
    geometric_stiffness: include Omega^2 K_g (centrifugal pre-stress) in K_w.
    """
    if speed_m_per_s < 0:
        raise ValueError(f"speed_m_per_s = {speed_m_per_s}: must be >= 0")
    tracks, wheel_track = track_forms(tracks, symmetric)
    n_tracks = len(tracks)
    omega = speed_m_per_s / wheel_radius_m
    n, nr = wheelset.n_modes, wheelset.n_rigid
    ops = wheelset_operators(wheelset, omega, suspension, axle_load_n, gravity_m_per_s2, geometric_stiffness)

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    wheel_node = _new_node(mbs, n)
    wheel_object = _add_linear_object(mbs, wheel_node, sp.identity(n), ops.damping, ops.stiffness, ops.force)
    # In the symmetric case one track with doubled matrices carries both wheels: the two
    # identical rails moving together (exactly the symmetric part of the motion).
    track_groups = _add_track_groups(mbs, tracks, integrator.track_group_size, 2.0 if symmetric else 1.0)
    # contact node [e_left, e_right, S_{j,g} ...]; S_{j,g} is group g's share of the rail
    # displacement of track j under the wheels
    share_index = [(j, g) for j, groups in enumerate(track_groups) for g in range(len(groups))]
    nc = 2 + len(share_index)
    contact_node = _new_node(mbs, nc)
    contacts = series_contacts(tracks, wheel_track, hertz_constant_n_per_m15, irregularities, residual_flexibility,
                               wheel_residual_flexibility_m_per_n)
    system = CoupledSystem(SC=SC, mbs=mbs, wheel_node=wheel_node, wheel_object=wheel_object, track_groups=track_groups,
                           contact_node=contact_node, n_tracks=n_tracks, wheel_track=wheel_track, rail_constraints=[],
                           tracks=tracks, sensors={}, speed_m_per_s=speed_m_per_s, x0_m=x0_m, omega_rad_per_s=omega,
                           contacts=contacts, operators=ops)
    _add_hertz_object(mbs, contact_node, nc, contacts, system.contact_position_m)
    system.rail_constraints = _add_constraints(mbs, wheel_node, contact_node, wheelset.point_modes, share_index,
                                               track_groups, tracks, wheel_track, x0_m, ops.spin_coefficients, n, nr)
    system.sensors = {
        "wheel": mbs.AddSensor(SensorNode(nodeNumber=wheel_node, storeInternal=True, writeToFile=False,
                                          outputVariableType=exu.OutputVariableType.Coordinates)),
        "contact": mbs.AddSensor(SensorNode(nodeNumber=contact_node, storeInternal=True, writeToFile=False,
                                            outputVariableType=exu.OutputVariableType.Coordinates)),
    }
    mbs.Assemble()
    return system
