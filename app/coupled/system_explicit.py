"""The coupled Exudyn system for an explicit integrator: the contacts as a force, not constraints.

Same model as :mod:`app.coupled.system` (wheelset operators, cyclic track groups, the Hertz law
in series with the residual flexibilities), assembled without algebraic equations, which
Exudyn's explicit solvers do not take:

* wheel node: the modal coordinates with the held spin perturbation eliminated, q_w = P z
  (P (n, n - 1) an orthonormal basis of {q : s^T q = 0}, s the spin coefficients of the rigid
  modes; exactly the constrained system of the Lagrange-multiplier assembly). One
  ObjectGenericODE2 with M = P^T P = I, D = P^T D_w P, K = P^T K_w P, f = P^T f_w.
* the track groups of :func:`app.coupled.system._add_track_groups` (unchanged).
* one ObjectGenericODE2 over [wheel node, all track group nodes] with no matrices and a force
  user function: per stage, at contact position x_c = x_0 + V t,

      e_k = X_k P z - w_j(x_c) . q_j,   F_k = C_H max(delta_H, 0)^1.5 (series law, see
      app.contact.series),   f = sum_k F_k [P^T X_k^T ; -w_j(x_c)^T]

  with the rail rows w_j and (r_k, c_k) evaluated once per distinct stage time (compiled,
  ``app.coupled.contact_kernels``) and the force law compiled.

The static equilibrium is solved by Exudyn's static solver on the constraint assembly of the
same model (``static_equivalent``; its sparse Jacobian is ~10x cheaper than the dense rank-two
contact Jacobian here) and adopted (``adopt_static_state``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import exudyn as exu
import numpy as np
import scipy.linalg
import scipy.sparse as sp
from exudyn.itemInterface import ObjectGenericODE2

from app.config.parameters import IntegratorSettings, SuspensionParameters
from app.contact.series import SeriesHertzContacts
from app.coupled.contact_kernels import CompiledRailRow, contact_approaches, contact_forces
from app.coupled.system import WHEELS, WheelsetOperators, _add_linear_object, _add_track_groups, _new_node, \
    build_coupled_system, series_contacts, track_forms, wheelset_operators


def spin_free_basis(spin_coefficients: np.ndarray, n: int) -> np.ndarray:
    """P (n, n - 1) with orthonormal columns spanning {q : s^T q = 0}, s = [spin, 0 ...]: the
    identity on the flexible modes and a null-space basis of s within the rigid modes (so the
    flexible modal coordinates stay themselves)."""
    nr = len(spin_coefficients)
    N = scipy.linalg.null_space(np.asarray(spin_coefficients, float)[None, :])  # (nr, nr - 1)
    P = np.zeros((n, n - 1))
    P[:nr, :nr - 1] = N
    P[nr:, nr - 1:] = np.eye(n - nr)
    return P


@dataclass
class _StageCache:
    """Rail rows and contact geometry at the last few distinct stage times (keyed by t / h on a
    1e-6 grid: Exudyn's stage times t_n + c_i h repeat within round-off)."""

    scale: float
    entries: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)


@dataclass
class ExplicitCoupledSystem:
    """Handles of the force-coupled system (built by :func:`build_explicit_system`)."""

    SC: object
    mbs: object
    wheel_node: int
    wheel_object: int
    contact_object: int
    track_groups: list
    n_tracks: int
    wheel_track: tuple
    tracks: list
    speed_m_per_s: float
    x0_m: float
    omega_rad_per_s: float
    contacts: SeriesHertzContacts
    operators: WheelsetOperators
    reduction: np.ndarray  # P: q_w = P z
    wheel_rows: np.ndarray  # (2, n - 1): X_k P
    row_functions: list  # per track: CompiledRailRow into the object's coordinate vector
    n_coordinates: int
    frozen: dict = field(default_factory=lambda: {"static": False})
    wheel_force_static: np.ndarray | None = None
    stage_cache: _StageCache = field(default_factory=lambda: _StageCache(1.0))
    counters: dict = field(default_factory=lambda: {"row_evaluations": 0, "force_calls": 0})
    #: lever "rail row once per step": rows evaluated at the step grid t_n only and
    #: interpolated linearly in time for the inner stages (off: exact rows at every stage time);
    #: set from solver.rail_rows_once_per_step (default on) by build_explicit_system
    rows_per_step: bool = False
    _time_step_s: float = 1.0
    _geometry_grid: tuple | None = None
    _omega_max: float | None = None
    _build_constraint_system: Callable | None = None

    @property
    def n_wheel(self) -> int:
        return self.reduction.shape[1]

    @property
    def cyclic_length_m(self) -> float:
        return self.tracks[0].params.cyclic_length_m

    @property
    def wheel_force(self) -> np.ndarray:
        return self.operators.force

    @property
    def suspension_stiffness_modal(self) -> np.ndarray:
        return self.operators.suspension_stiffness

    def contact_position_m(self, t: float) -> float:
        """x_c = x_0 + V t (m); the static solver's "time" is a load parameter: x_c = x_0."""
        return self.x0_m if self.frozen["static"] else self.x0_m + self.speed_m_per_s * t

    def update_rows(self, t: float) -> None:
        """Nothing to refresh: the rows are evaluated inside the force (interface of the
        constraint assembly)."""

    def stage_state(self, t: float):
        """(rail rows (n_tracks, n_coordinates), r (2,), c (2,)) at contact position x_c(t),
        evaluated once per distinct time (at most 8 kept); with ``rows_per_step`` the rows are
        interpolated linearly between the step's grid points t_n, t_n + h."""
        cache = self.stage_cache
        key = round(t * cache.scale)
        hit = cache.entries.get(key)
        if hit is not None:
            return hit
        x = self.contact_position_m(t)
        if self.rows_per_step and not self.frozen["static"]:
            u = t / self._time_step_s
            n = int(np.floor(u + 1e-6))
            w = u - n
            rows = self._grid_rows(n) if w < 1e-6 else (1.0 - w) * self._grid_rows(n) + w * self._grid_rows(n + 1)
        else:
            rows = self._rows_at(x)
        g = self._geometry_grid
        m = round(2.0 * t / self._time_step_s)
        if (g is not None and not self.frozen["static"] and 0 <= m < g[0].shape[0]
                and abs(2.0 * t / self._time_step_s - m) < 1e-6):
            r, c = g[0][m], g[1][m]
        else:
            r, c = self.contacts.geometry(x)
            r, c = np.array(r, float), np.array(c, float)
        hit = (rows, r, c)
        if len(cache.entries) >= 8:
            cache.entries.pop(next(iter(cache.entries)))
        cache.entries[key] = hit
        return hit

    def _rows_at(self, x: float) -> np.ndarray:
        rows = np.zeros((self.n_tracks, self.n_coordinates))
        L = self.cyclic_length_m
        for j, fn in enumerate(self.row_functions):
            fn(x % L, rows[j])
        self.counters["row_evaluations"] += 1
        return rows

    def _grid_rows(self, n: int) -> np.ndarray:
        """Rows at the step grid point t_n = n h (kept for the last few n)."""
        grid = self.stage_cache.grid
        hit = grid.get(n)
        if hit is None:
            hit = self._rows_at(self.contact_position_m(n * self._time_step_s))
            if len(grid) >= 4:
                grid.pop(next(iter(grid)))
            grid[n] = hit
        return hit

    def set_time_grid(self, time_step_s: float, n_steps: int | None = None) -> None:
        """Key the stage cache on t / h (1e-6 h resolution) and empty it. With n_steps, tabulate
        the irregularity r_k and the series flexibility c_k at every half step t = m h / 2,
        m = 0 .. 2 n_steps (RK44's stage times), in one vectorised call each (the scalar
        per-stage evaluation costs ~10 us twice a step)."""
        self._time_step_s = float(time_step_s)
        self.stage_cache = _StageCache(1e6 / float(time_step_s))
        self._geometry_grid = None
        if n_steps is not None:
            x = self.x0_m + self.speed_m_per_s * 0.5 * float(time_step_s) * np.arange(2 * int(n_steps) + 1)
            try:
                r = np.asarray(self.contacts.irregularity(x), float).T
            except (TypeError, ValueError):  # a scalar-only irregularity callable: per-stage evaluation
                r = None
            if r is not None and r.shape == (x.size, 2):
                c = np.ascontiguousarray(self.contacts.series_flexibility(x))
                self._geometry_grid = (np.ascontiguousarray(r), c)

    def max_angular_frequency(self) -> float:
        """omega_max (rad/s): the highest undamped frequency of the linear parts, max over the
        track groups of sqrt(lambda_max(K, M)) and over the wheel's first-order eigenvalues
        |lambda| (cached). The contact stiffness raises it by < 1 % (k_t ~ 1e9 N/m against the
        rail's local stiffness at 10 kHz); the schemes' limits keep that margin."""
        if self._omega_max is None:
            om = 0.0
            scale = 2.0 if self.n_tracks == 1 else 1.0
            for tr, groups in zip(self.tracks, self.track_groups):
                for _, idx in groups:
                    sub = np.ix_(idx, idx)
                    lam = scipy.linalg.eigvalsh(scale * tr.stiffness_sparse[sub].toarray(),
                                                scale * tr.mass_sparse[sub].toarray())
                    om = max(om, float(np.sqrt(max(lam.max(), 0.0))))
            P = self.reduction
            K = P.T @ self.operators.stiffness @ P
            D = P.T @ self.operators.damping @ P
            n = K.shape[0]
            A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -D]])
            om = max(om, float(np.abs(np.linalg.eigvals(A)).max()))
            self._omega_max = om
        return self._omega_max

    # ----------------------------------------------------------------- static state
    def static_equivalent(self):
        """The constraint assembly of the same model (app.coupled.system), on which the static
        equilibrium is solved (``app.coupled.solver.solve_static``)."""
        return self._build_constraint_system()

    def adopt_static_state(self, source) -> None:
        """Take the static state and the settled wheel load of the constraint assembly
        ``source``: z = P^T q_w (q_w satisfies s^T q_w = 0, so P z = q_w), the track
        coordinates unchanged (both layouts are [wheel, track groups ...])."""
        q = np.asarray(source.mbs.systemData.GetODE2Coordinates())
        n = self.reduction.shape[0]
        qw = q[:n]
        if abs(float(np.concatenate([self.operators.spin_coefficients, np.zeros(n - len(
                self.operators.spin_coefficients))]) @ qw)) > 1e-9 * max(np.linalg.norm(qw), 1e-300):
            raise AssertionError("static state violates the held spin")
        state = np.concatenate([self.reduction.T @ qw, q[n:n + self.n_coordinates - self.n_wheel]])
        sd = self.mbs.systemData
        for config in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            sd.SetODE2Coordinates(state.tolist(), configuration=config)
            sd.SetODE2Coordinates_t([0.0] * state.size, configuration=config)
        load = np.asarray(source.mbs.GetObjectParameter(source.wheel_object, "forceVector"))
        self.set_wheel_load(load)
        self.wheel_force_static = source.wheel_force_static

    # ----------------------------------------------------------------- state access
    def set_wheel_load(self, force_modal: np.ndarray) -> None:
        """Wheel node load f_w (modal, n) -> P^T f_w."""
        self.mbs.SetObjectParameter(self.wheel_object, "forceVector", self.reduction.T @ np.asarray(force_modal))

    def wheel_modal_coordinates(self) -> np.ndarray:
        """q_w = P z of the current state."""
        z = np.asarray(self.mbs.GetNodeOutput(self.wheel_node, exu.OutputVariableType.Coordinates))
        return self.reduction @ z

    def contact_approach(self, q: np.ndarray | None = None, t: float = 0.0) -> np.ndarray:
        """e_k (m) of the state q (all coordinates; default: the current state) at time t."""
        if q is None:
            q = np.asarray(self.mbs.systemData.GetODE2Coordinates())
        rows, _, _ = self.stage_state(t)
        return contact_approaches(q, self.n_wheel, self.wheel_rows, rows, np.asarray(self.wheel_track), np.zeros(2))


def _add_contact_object(mbs, system: ExplicitCoupledSystem, nodes: list) -> int:
    """The contact force user function (explicit solvers need no Jacobian; the static state is
    solved on the constraint assembly)."""
    N = system.n_coordinates
    nw = system.n_wheel
    out = np.zeros(N)
    forces = np.zeros(2)
    wt = np.asarray(system.wheel_track, np.int64)
    Xw = np.ascontiguousarray(system.wheel_rows)
    CH = float(system.contacts.hertz_constant_n_per_m1_5)
    state = system.stage_state
    counters = system.counters
    current = mbs.systemData.GetODE2Coordinates
    check = {"left": 4}

    def contact_force(mbs_, t, item, q, q_t):
        # the object spans every ODE2 coordinate in system order, and during a stage Exudyn's
        # current configuration is the stage state: the numpy read (~1 us) replaces converting
        # the list q (7-20 us); checked against q on the first calls
        rows, r, c = state(t)
        counters["force_calls"] += 1
        qs = current()
        if check["left"]:
            check["left"] -= 1
            if not np.array_equal(qs, np.asarray(q, float)):
                raise AssertionError("current ODE2 coordinates differ from the user function's q")
        return contact_forces(qs, nw, Xw, rows, wt, r, c, CH, out, forces)

    return mbs.AddObject(ObjectGenericODE2(nodeNumbers=nodes, forceUserFunction=contact_force))


def build_explicit_system(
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
) -> ExplicitCoupledSystem:
    """Assemble the force-coupled system (module docstring); arguments as
    :func:`app.coupled.system.build_coupled_system`."""
    if speed_m_per_s < 0:
        raise ValueError(f"speed_m_per_s = {speed_m_per_s}: must be >= 0")
    tracks, wheel_track = track_forms(tracks, symmetric)
    n_tracks = len(tracks)
    omega = speed_m_per_s / wheel_radius_m
    n = wheelset.n_modes
    ops = wheelset_operators(wheelset, omega, suspension, axle_load_n, gravity_m_per_s2,
                             with_geometric=geometric_stiffness)
    P = spin_free_basis(ops.spin_coefficients, n)
    nw = n - 1

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    wheel_node = _new_node(mbs, nw)
    wheel_object = _add_linear_object(mbs, wheel_node, sp.identity(nw), P.T @ ops.damping @ P,
                                      P.T @ ops.stiffness @ P, P.T @ ops.force)
    track_groups = _add_track_groups(mbs, tracks, integrator.track_group_size, 2.0 if symmetric else 1.0)
    # the contact object's coordinates: [z, track 0 groups ..., track 1 groups ...]
    offset = nw
    row_functions = []
    nodes = [wheel_node]
    positions = []
    for j, groups in enumerate(track_groups):
        pos = np.zeros(tracks[j].n_coordinates, np.int64)
        for node, idx in groups:
            pos[idx] = offset + np.arange(len(idx))
            offset += len(idx)
            nodes.append(node)
        positions.append(pos)
    N = offset
    for j, tr in enumerate(tracks):
        row_functions.append(CompiledRailRow(tr._row_evaluator, positions[j], N))
    contacts = series_contacts(tracks, wheel_track, hertz_constant_n_per_m15, irregularities, residual_flexibility,
                               wheel_residual_flexibility_m_per_n)
    X = np.vstack([np.asarray(wheelset.point_modes[f"contact_{s}"], float)[2] for s in WHEELS])
    system = ExplicitCoupledSystem(
        SC=SC, mbs=mbs, wheel_node=wheel_node, wheel_object=wheel_object, contact_object=-1,
        track_groups=track_groups, n_tracks=n_tracks, wheel_track=wheel_track, tracks=tracks,
        speed_m_per_s=speed_m_per_s, x0_m=x0_m, omega_rad_per_s=omega, contacts=contacts, operators=ops,
        reduction=P, wheel_rows=np.ascontiguousarray(X @ P), row_functions=row_functions, n_coordinates=N)
    system.set_time_grid(integrator.time_step_s)
    system.rows_per_step = bool(integrator.rail_rows_once_per_step)
    system._build_constraint_system = lambda: build_coupled_system(
        wheelset, tracks, hertz_constant_n_per_m15, irregularities, speed_m_per_s, axle_load_n, wheel_radius_m,
        suspension, integrator, symmetric, x0_m, gravity_m_per_s2, residual_flexibility,
        wheel_residual_flexibility_m_per_n, geometric_stiffness=geometric_stiffness)
    system.contact_object = _add_contact_object(mbs, system, nodes)
    mbs.Assemble()
    if mbs.systemData.ODE2Size() != N:
        raise AssertionError("coordinate layout of the explicit system is not [wheel, track groups]")
    return system
