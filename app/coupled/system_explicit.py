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

With tangential contact (``tangential`` given and enabled, app.contact.tangential) the spin
perturbation is free (P = I: a trailer axle, no torque; the longitudinal creep forces hold it),
the rail rows of the lateral and torsion directions join the vertical ones (one row per
direction and track, the residual-flexibility-corrected rows of the track model), and the force
user function is ``app.coupled.contact_kernels.tangential_contact_forces``: the normal force
along the contact normal, FASTSIM's creep forces from the creepages of the motion (with the
Eulerian convective velocity Omega dPhi/dtheta at the tread) and their reactions on the rail
about its shear centre, compiled and evaluated at every stage. Transient creep adds six ODE2
relaxation coordinates G after wheel and track (mass tau, damping 1: tau G'' + G' = F_steady,
the relaxed creep forces F = G'; :func:`_add_tangential_contact_object`), driven by the same
force call.

Per step (benchmarks/README.md, "Issue 14, third round"): the rows of ROW_BATCH consecutive
step-grid points are evaluated together (matrix-matrix products), the force is returned to
Exudyn as a list (its conversion of an array costs twice the ``tolist``), and the state recorded
at each step's start is the step's first force evaluation (``record_contact``).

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
from app.coupled.contact_kernels import CompiledRailRow, contact_approaches, contact_forces, \
    tangential_contact_forces
from app.coupled.system import WHEELS, WheelsetOperators, _add_linear_object, _add_track_groups, _new_node, \
    build_coupled_system, rigid_rotation_rows, series_contacts, track_forms, wheelset_operators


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


#: grid points of the step grid whose rail rows are evaluated together (``_grid_rows``)
ROW_BATCH = 32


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
    _last_half_step: tuple = (-1, None)
    _omega_max: float | None = None
    _build_constraint_system: Callable | None = None
    #: tangential contact data (None: normal contact only), see :func:`_tangential_data`
    tangential: dict | None = None
    #: (2, 8) contact state of the steady tangential static state (``contact_state`` columns)
    static_contact_state: np.ndarray | None = None
    #: steady spin perturbation rate of free rolling at the settled state (rad/s)
    steady_spin_rate_rad_per_s: float = 0.0
    #: transient creep: the ODE2 node of the relaxation coordinates G = [Gx, Gy, Gmz] x 2
    #: contacts, tau G'' + G' = F_steady, whose velocities are the relaxed creep forces F = G'
    #: (:func:`_add_tangential_contact_object`); -1: steady creep, the forces follow FASTSIM
    #: instantaneously. Its 6 coordinates follow the n_coordinates of wheel and track.
    relaxation_node: int = -1
    #: the contact state recorded at a step's start (tangential contact): "probe" (first record
    #: of a solve: computed, and compared with the step's first force evaluation), "deferred"
    #: (copied from that evaluation, equal bit for bit: the probe), "direct" (computed in the
    #: pre-step function; when the first evaluation is not at the step's start state)
    record_mode: str = "probe"
    _pending_record: tuple | None = None

    def __post_init__(self):
        # the recording's kernel arguments: wheel_track as int64, force and steady-force scratch
        self._wheel_track_array = np.asarray(self.wheel_track, np.int64)
        self._record_scratch = np.zeros(self.n_coordinates)
        self._record_steady = np.zeros((2, 3))

    @property
    def n_relaxation(self) -> int:
        """Number of relaxation coordinates after the wheel and track ones (6 or 0)."""
        return 6 if self.relaxation_node >= 0 else 0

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
        interpolated linearly between the step's grid points t_n, t_n + h.

        Fast path (rows once per step, the half-step geometry grid set: a dynamic solve): at
        t = m h / 2 (RK44's stage times) the grid rows (m even) or their mean (m odd: the linear
        interpolation at w = 1/2) and the tabulated r, c, with the last m kept (stages 2 and 3
        share it; the pre-step record and stage 1 too)."""
        g = self._geometry_grid
        if g is not None and self.rows_per_step and not self.frozen["static"]:
            u = 2.0 * t / self._time_step_s
            m = int(round(u))
            if m == self._last_half_step[0] and abs(u - m) < 1e-6:
                return self._last_half_step[1]
            if 0 <= m < g[0].shape[0] and abs(u - m) < 1e-6:
                n, odd = divmod(m, 2)
                rows = 0.5 * (self._grid_rows(n) + self._grid_rows(n + 1)) if odd else self._grid_rows(n)
                hit = (rows, g[0][m], g[1][m])
                self._last_half_step = (m, hit)
                return hit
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
        rows = np.zeros((len(self.row_functions), self.n_coordinates))
        L = self.cyclic_length_m
        for j, fn in enumerate(self.row_functions):
            fn(x % L, rows[j])
        self.counters["row_evaluations"] += 1
        return rows

    def _grid_rows(self, n: int) -> np.ndarray:
        """Rows at the step grid point t_n = n h, evaluated for ROW_BATCH consecutive grid points
        at once (one matrix-matrix product per direction instead of ROW_BATCH matrix-vector
        products: benchmarks/README.md); the last two batches are kept."""
        b, i = divmod(int(n), ROW_BATCH)
        grid = self.stage_cache.grid
        block = grid.get(b)
        if block is None:
            x0 = (self.x0_m + self.speed_m_per_s * (b * ROW_BATCH) * self._time_step_s) % self.cyclic_length_m
            block = np.zeros((ROW_BATCH, len(self.row_functions), self.n_coordinates))
            for j, fn in enumerate(self.row_functions):
                fn.rows_at(x0, self.speed_m_per_s * self._time_step_s, block, j)
            self.counters["row_evaluations"] += ROW_BATCH
            if len(grid) >= 2:
                grid.pop(next(iter(grid)))
            grid[b] = block
        return block[i]

    def set_time_grid(self, time_step_s: float, n_steps: int | None = None) -> None:
        """Key the stage cache on t / h (1e-6 h resolution) and empty it. With n_steps, tabulate
        the irregularity r_k and the series flexibility c_k at every half step t = m h / 2,
        m = 0 .. 2 n_steps (RK44's stage times), in one vectorised call each (the scalar
        per-stage evaluation costs ~10 us twice a step)."""
        self._time_step_s = float(time_step_s)
        self.stage_cache = _StageCache(1e6 / float(time_step_s))
        self._geometry_grid = None
        self._last_half_step = (-1, None)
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
            if self.tangential is not None:
                om = max(om, self._creep_rate())
            self._omega_max = om
        return self._omega_max

    def _creep_rate(self) -> float:
        """The fastest rate (1/s) the linearised creep forces add, to be resolved by an explicit
        step like a frequency (RK44's real-axis bound 2.78 is close to its imaginary-axis bound).

        Steady creep: the creep damping's largest decay rate, the largest eigenvalue lambda_c
        of M^-1 sum_k (c_x g_x g_x^T + c_y g_y g_y^T) with g the generalised directions of the
        longitudinal and lateral creep force at each contact (wheel rows and rail rows at x_0)
        and c = G a b C_ii / V the linear creep coefficients (N s/m, Kalker) at twice the static
        wheel load: lambda_c grows like 1 / V.

        Transient creep (tau F' + F = c v, tau = sigma / V: a spring k = c / tau = f / sigma in
        series with the damper c): the roots of m tau s^2 + m s + c = 0 per direction have
        |s| <= max(1 / tau, sqrt(c / (m tau))) = max(V / sigma, sqrt(lambda_c / tau)), the
        second independent of V (the contact's tangential stiffness on the light masses)."""
        d = self.tangential
        rows = self._rows_at(self.x0_m)
        minv = np.zeros(self.n_coordinates)
        minv[:self.n_wheel] = 1.0
        scale = 2.0 if self.n_tracks == 1 else 1.0
        for tr, groups in zip(self.tracks, self.track_groups):
            md = np.asarray(tr.mass_sparse.diagonal(), float)
            for node, idx in groups:
                pos = self._positions_of(node)
                minv[pos] = 1.0 / (scale * md[idx])
        nt = self.n_tracks
        ry, rz = d["geometry"][5], d["geometry"][6]
        cd, sd = d["geometry"][3], d["geometry"][4]
        cols = []
        for k in range(2):
            s, j = d["side"][k], self.wheel_track[k]
            for t_vec, coef in ((np.array([1.0, 0.0, 0.0]), d["creep_coefficients"][0]),
                                (np.array([0.0, cd, s * sd]), d["creep_coefficients"][1])):
                g = np.zeros(self.n_coordinates)
                g[:self.n_wheel] = t_vec @ d["wheel_rows"][k]
                g -= rows[j] * t_vec[2] + rows[nt + j] * s * t_vec[1] + rows[2 * nt + j] * (
                    ry * t_vec[2] - s * rz * t_vec[1])
                cols.append(np.sqrt(coef) * g)
        Gm = np.column_stack(cols)
        lam = float(np.linalg.eigvalsh(Gm.T @ (minv[:, None] * Gm)).max())
        if not d["relaxation"]:
            return lam
        tau = d["relaxation_time_s"]
        return max(1.0 / tau, float(np.sqrt(lam / tau)))

    def _positions_of(self, node) -> np.ndarray:
        return self.tangential["positions"][node]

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
        self._set_state(state, np.zeros(state.size))
        load = np.asarray(source.mbs.GetObjectParameter(source.wheel_object, "forceVector"))
        self.set_wheel_load(load)
        self.wheel_force_static = source.wheel_force_static
        if self.tangential is not None:
            self._settle_tangential_static(state, self.reduction.T @ load)

    def _settle_tangential_static(self, state: np.ndarray, wheel_load: np.ndarray, tolerance: float = 1e-10,
                                  max_iterations: int = 30) -> None:
        """The steady state of the tangential contact model at rest coordinates (q' = 0, the
        contact at x_0): the constraint assembly's static state has the normal force vertical
        and no tangential forces; here K q = f_w + f_c(q, 0) is solved with the normal along n
        and FASTSIM's steady forces (the spin creepage -s sin(delta) Omega / V and the
        convective creepages of the static deformation), starting from that state. Newton with
        J = K + sum_k k_k g_k g_k^T (the normal contacts' series tangent stiffness along their
        generalised directions g_k; the tangential forces' weak dependence on q is iterated),
        the spin perturbation held (a cyclic coordinate: no force depends on it). Stops at
        |residual| < tolerance |f_contact| (the generalised contact force of the start state);
        raises SimulationError otherwise."""
        from app.errors import SimulationError

        import scipy.sparse.linalg as spla

        N = self.n_coordinates
        nw = self.n_wheel
        # K of the whole force assembly, sparse (wheel block dense, track groups block-diagonal);
        # sparse products and SuperLU keep the settled state independent of BLAS threading
        blocks_r, blocks_c, blocks_v = [], [], []
        Kw = self.reduction.T @ self.operators.stiffness @ self.reduction
        I, J_ = np.meshgrid(np.arange(nw), np.arange(nw), indexing="ij")
        blocks_r.append(I.ravel()), blocks_c.append(J_.ravel()), blocks_v.append(Kw.ravel())
        scale = 2.0 if self.n_tracks == 1 else 1.0
        for tr, groups in zip(self.tracks, self.track_groups):
            for node, idx in groups:
                pos = self._positions_of(node)
                Kg = sp.coo_matrix(scale * tr.stiffness_sparse[np.ix_(idx, idx)])
                blocks_r.append(pos[Kg.row]), blocks_c.append(pos[Kg.col]), blocks_v.append(Kg.data)
        K = sp.csc_matrix((np.concatenate(blocks_v), (np.concatenate(blocks_r), np.concatenate(blocks_c))),
                          shape=(N, N))
        spin = np.zeros(N)
        sp_ = self.reduction.T @ np.concatenate([self.operators.spin_coefficients,
                                                 np.zeros(self.reduction.shape[0] - len(self.operators.spin_coefficients))])
        spin[:nw] = sp_ / np.linalg.norm(sp_)
        # the held spin: + c s s^T (s lies in the dense wheel block)
        hold = float(np.max(np.abs(K.diagonal())))
        lu = spla.splu(sp.csc_matrix(K + hold * sp.csc_matrix(np.outer(spin, spin))))
        f_ext = np.zeros(N)
        f_ext[:nw] = wheel_load
        rows = self._rows_at(self.x0_m)
        d = self.tangential
        cd, sd, ry, rz = d["geometry"][3], d["geometry"][4], d["geometry"][5], d["geometry"][6]
        nt = self.n_tracks
        r, c = (np.array(v, float) for v in self.contacts.geometry(self.x0_m))
        CH = float(self.contacts.hertz_constant_n_per_m1_5)
        zero = np.zeros(N)
        q = np.asarray(state, float).copy()
        out = np.zeros(N)
        st = np.zeros((2, 8))
        steady = np.zeros((2, 3))
        wt = np.asarray(self.wheel_track, np.int64)
        # residual reference: the contacts' generalised force (the wheel load vector also holds
        # the large centrifugal modal force Omega^2 Phi^T c, which would make the test loose)
        ref = max(float(np.linalg.norm(tangential_contact_forces(
            q, zero, nw, d["wheel_rows"], d["convective_rows"], d["rotation_rows"], rows, wt, d["side"],
            d["geometry"], r, c, CH, d["patch"], d["grid"], out, st, _STEADY, steady))), 1.0)
        # the normal contacts' generalised directions g_k (d e_n / dq) and J0^-1 g_k (Woodbury)
        G = np.zeros((N, 2))
        for k in range(2):
            s, j = d["side"][k], wt[k]
            G[:nw, k] = -s * sd * d["wheel_rows"][k, 1] + cd * d["wheel_rows"][k, 2]
            G[:, k] -= rows[j] * cd + rows[nt + j] * (-sd) + rows[2 * nt + j] * (ry * cd + rz * sd)
        Z = lu.solve(G)
        # free rolling: the steady spin perturbation rate w (rad/s) that makes the net
        # longitudinal force zero (the static deformation changes the effective rolling radius,
        # Omega dX/dtheta q, so the rigid spin alone leaves a steady xi); the secant on
        # g(w) = Fx_left + Fx_right with the velocity qd = w a_spin (a_spin the unit-spin modal
        # coefficients), to |g| < 1e-9 of the lateral force scale
        a_spin = self.reduction.T @ np.concatenate([self.operators.spin_coefficients,
                                                    np.zeros(self.reduction.shape[0] - len(self.operators.spin_coefficients))])
        qd = np.zeros(N)

        def settle_q(qd):
            for it in range(max_iterations):
                f_c = tangential_contact_forces(q, qd, nw, d["wheel_rows"], d["convective_rows"], d["rotation_rows"],
                                                rows, wt, d["side"], d["geometry"], r, c, CH, d["patch"], d["grid"],
                                                out, st, _STEADY, steady).copy()
                res = f_ext + f_c - K @ q
                res -= spin * (spin @ res)
                if np.linalg.norm(res) < tolerance * ref:
                    break
                kt = np.zeros(2)
                for k in range(2):
                    F = st[k, 0]
                    if F > 0.0:
                        kh = 1.5 * CH ** (2.0 / 3.0) * F ** (1.0 / 3.0)
                        kt[k] = kh / (1.0 + c[k] * kh)
                # (J0 + G diag(kt) G^T)^-1 res by Woodbury
                y = lu.solve(res)
                act = kt > 0.0
                if act.any():
                    Ga, Za = G[:, act], Z[:, act]
                    small = np.diag(1.0 / kt[act]) + Ga.T @ Za
                    y -= Za @ np.linalg.solve(small, Ga.T @ y)
                q[:] += y
            else:
                raise SimulationError(f"steady tangential contact state not found in {max_iterations} iterations "
                                      f"(relative residual {np.linalg.norm(res) / ref:.2e})")

        def net_fx(w):
            qd[:nw] = w * a_spin
            tangential_contact_forces(q, qd, nw, d["wheel_rows"], d["convective_rows"], d["rotation_rows"], rows, wt,
                                      d["side"], d["geometry"], r, c, CH, d["patch"], d["grid"], out, st, _STEADY,
                                      steady)
            return st[0, 1] + st[1, 1]

        def settle_spin():
            w0, g0 = 0.0, net_fx(0.0)
            scale = 1e-9 * max(abs(st[0, 2]) + abs(st[1, 2]), abs(st[0, 0]) * 1e-3, 1.0)
            w1 = -1e-3 * self.omega_rad_per_s * np.sign(g0) if g0 != 0.0 else 0.0
            g1 = net_fx(w1)
            for _ in range(50):
                if abs(g1) <= scale or g1 == g0:
                    break
                w0, g0, w1 = w1, g1, w1 - g1 * (w1 - w0) / (g1 - g0)
                g1 = net_fx(w1)
            net_fx(w1)
            return w1

        # alternate: q at the current spin rate, then the spin rate at that q (weakly coupled:
        # the spin rate changes the forces by ~1e-5; three rounds reach round-off)
        w1 = 0.0
        for _ in range(3):
            qd[:nw] = w1 * a_spin
            settle_q(qd)
            w1 = settle_spin()
        qd[:nw] = w1 * a_spin
        net_fx(w1)
        # the relaxed creep forces start at their steady values
        self._set_state(q, qd, st[:, 1:4].ravel())
        self.static_contact_state = st.copy()
        self.steady_spin_rate_rad_per_s = float(w1)

    def _set_state(self, q: np.ndarray, qd: np.ndarray, relaxed_forces: np.ndarray | None = None) -> None:
        """Initial and current ODE2 state: wheel and track coordinates q, velocities qd (n_coordinates
        each) and, with transient creep, the relaxation coordinates G = 0 with velocities
        G' = relaxed_forces (the relaxed creep forces, N and N m; default zero)."""
        nr = self.n_relaxation
        rel = np.zeros(nr) if relaxed_forces is None or nr == 0 else np.asarray(relaxed_forces, float)
        q_all = np.concatenate([np.asarray(q, float), np.zeros(nr)]).tolist()
        qd_all = np.concatenate([np.asarray(qd, float), rel]).tolist()
        sd = self.mbs.systemData
        for config in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            sd.SetODE2Coordinates(q_all, configuration=config)
            sd.SetODE2Coordinates_t(qd_all, configuration=config)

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

    def contact_state(self, q: np.ndarray, qd: np.ndarray, t: float) -> np.ndarray:
        """(2, 8) per-contact state of the tangential kernel at coordinates q, velocities qd and
        time t: N, Fx, Fy, Mz (contact frame, on the wheel), xi, eta, phi, normal approach
        (app.coupled.contact_kernels.CONTACT_STATE_COLUMNS). q, qd: the n_coordinates of wheel and
        track, or the whole ODE2 vector (then the relaxed creep forces are taken from its
        relaxation velocities; otherwise from the current state)."""
        st = np.zeros((2, 8))
        self.record_contact(np.asarray(q, float), np.asarray(qd, float), t, np.zeros(2), st)
        return st

    def record_contact(self, q: np.ndarray, qd: np.ndarray, t: float, approach_out: np.ndarray,
                       state_out: np.ndarray | None, deferred: bool = False) -> None:
        """What the dynamic solve records per sample, in place: the contact approaches e_k (m,
        ``contact_approach``) into approach_out (2,) and, with tangential contact, the kernel's
        contact state (``contact_state``) into state_out (2, 8); q, qd as ``contact_state``.

        ``deferred`` (the pre-step record of an explicit solve, the state at the start of the
        step about to be taken): with tangential contact both are copied from the step's first
        force evaluation, which a Runge-Kutta scheme makes at exactly that state (t_n, y_n),
        instead of evaluating the kernel twice (``record_mode``; the first record of a solve
        checks it bit for bit and falls back to the direct evaluation otherwise)."""
        tangential = state_out is not None and self.tangential is not None
        if deferred and tangential and self.record_mode != "direct":
            self._expect_no_pending_record()
            if self.record_mode == "deferred":
                self._pending_record = (t, approach_out, state_out, None)
                return
        self._record_direct(q, qd, t, approach_out, state_out)
        if deferred and tangential and self.record_mode == "probe":
            self._pending_record = (t, np.zeros(2), np.zeros((2, 8)), (approach_out.copy(), state_out.copy()))

    def reset_recording(self) -> None:
        """Start of a solve: the deferred record is probed again."""
        self.record_mode, self._pending_record = "probe", None

    def _expect_no_pending_record(self) -> None:
        if self._pending_record is None:
            return
        if self._pending_record[3] is None:
            raise AssertionError("a deferred contact record was not taken by the step's first force evaluation")
        self.record_mode, self._pending_record = "direct", None

    def take_pending_record(self, t: float, q: np.ndarray, rows: np.ndarray, contact_state: np.ndarray) -> None:
        """Called by the force evaluation at stage time t with the stage coordinates q, the rows
        and the kernel's contact state: fills (or probes) the pending record of the step start."""
        t0, approach_out, state_out, probe = self._pending_record
        self._pending_record = None
        if abs(t - t0) > 1e-6 * self._time_step_s:
            if probe is None:
                raise AssertionError(f"the first force evaluation after the record at t = {t0} is at t = {t}")
            self.record_mode = "direct"
            return
        contact_approaches(q, self.n_wheel, self.wheel_rows, rows, self._wheel_track_array, approach_out)
        state_out[...] = contact_state
        if probe is not None:
            same = np.array_equal(approach_out, probe[0]) and np.array_equal(state_out, probe[1])
            self.record_mode = "deferred" if same else "direct"

    def _record_direct(self, q, qd, t, approach_out, state_out) -> None:
        rows, r, c = self.stage_state(t)
        contact_approaches(q, self.n_wheel, self.wheel_rows, rows, self._wheel_track_array, approach_out)
        if state_out is None or self.tangential is None:
            return
        d = self.tangential
        N = self.n_coordinates
        if self.n_relaxation == 0:
            relaxed = _STEADY
        elif qd.size == N + 6:
            relaxed = qd[N:].reshape(2, 3)
        else:
            relaxed = self.relaxed_creep_forces()
        tangential_contact_forces(q, qd, self.n_wheel, d["wheel_rows"], d["convective_rows"], d["rotation_rows"],
                                  rows, self._wheel_track_array, d["side"], d["geometry"], r, c,
                                  float(self.contacts.hertz_constant_n_per_m1_5), d["patch"], d["grid"],
                                  self._record_scratch, state_out, relaxed, self._record_steady)

    def relaxed_creep_forces(self) -> np.ndarray:
        """(2, 3) the relaxed creep forces [Fx, Fy, Mz] per contact of the current state (the
        velocities of the relaxation coordinates), or an empty (0, 3) array with steady creep."""
        if self.relaxation_node < 0:
            return _STEADY
        N = self.n_coordinates
        return np.asarray(self.mbs.systemData.GetODE2Coordinates_t(), float)[N:N + 6].reshape(2, 3)


#: the relaxed-force argument of the kernel that selects the steady law
_STEADY = np.zeros((0, 3))


def _add_tangential_contact_object(mbs, system: ExplicitCoupledSystem, nodes: list) -> int:
    """The contact force user function with tangential contact (the compiled kernel
    ``tangential_contact_forces``; velocities read like the coordinates, checked on the first
    calls).

    Transient creep, tau F' + F = F_steady (tau = sigma / V, app.contact.tangential), is carried
    by six ODE2 relaxation coordinates G per wheelset (Fx, Fy, Mz per contact) with the relaxed
    force F = G' as their velocity: one ObjectGenericODE2 with mass tau I and damping I,

        tau G'' + G' = F_steady(q, q', F)       <=>   tau F' + F = F_steady,

    and F_steady the generalised force on G from the same contact user function. G itself is the
    integral of F (never used); an explicit Runge-Kutta scheme integrates (G, G') exactly as it
    would the first-order lag alone (the G row does not feed back), so this is the lag ODE of an
    ODE1 node, integrated in the one ODE2 force call of each stage instead of a second Python
    call with its own cache of the stage state."""
    N = system.n_coordinates
    nw = system.n_wheel
    d = system.tangential
    relax = bool(d["relaxation"])
    if relax:
        tau = float(d["relaxation_time_s"])
        system.relaxation_node = int(_new_node(mbs, 6))
        _add_linear_object(mbs, system.relaxation_node, tau * sp.identity(6), sp.identity(6),
                           sp.csr_matrix((6, 6)))
        nodes = list(nodes) + [system.relaxation_node]
    out = np.zeros(N + (6 if relax else 0))
    st = np.zeros((2, 8))
    wt = np.asarray(system.wheel_track, np.int64)
    args = (d["wheel_rows"], d["convective_rows"], d["rotation_rows"])
    side, geometry, patch, grid = d["side"], d["geometry"], d["patch"], d["grid"]
    CH = float(system.contacts.hertz_constant_n_per_m1_5)
    state = system.stage_state
    counters = system.counters
    current = mbs.systemData.GetODE2Coordinates
    current_t = mbs.systemData.GetODE2Coordinates_t
    check = {"left": 4}
    steady = np.zeros((2, 3))

    def contact_force(mbs_, t, item, q, q_t):
        # the object spans every ODE2 coordinate in system order, and during a stage Exudyn's
        # current configuration is the stage state: the numpy reads replace converting the lists
        # q, q_t (checked on the first calls); a list is returned, which Exudyn converts faster
        # than an array (benchmarks/README.md)
        rows, r, c = state(t)
        counters["force_calls"] += 1
        qs = current()
        vs = current_t()
        if check["left"]:
            check["left"] -= 1
            if not (np.array_equal(qs, np.asarray(q, float)) and np.array_equal(vs, np.asarray(q_t, float))):
                raise AssertionError("current ODE2 coordinates or velocities differ from the user function's q, q_t")
        relaxed = vs[N:].reshape(2, 3) if relax else _STEADY
        tangential_contact_forces(qs, vs, nw, *args, rows, wt, side, geometry, r, c, CH, patch, grid, out, st,
                                  relaxed, steady)
        if system._pending_record is not None:  # the step's start state (record_contact, deferred)
            system.take_pending_record(t, qs, rows, st)
        return out.tolist()

    return mbs.AddObject(ObjectGenericODE2(nodeNumbers=nodes, forceUserFunction=contact_force))


def _tangential_data(wheelset, tangential, hertz, omega: float, speed: float, reduction: np.ndarray,
                     wheel_load_n: float, spin_coefficients: np.ndarray) -> dict:
    """Constant data of the tangential kernel: the wheel's displacement, convective (Omega
    d/dtheta) and rigid rotation rows at the contacts (reduced by P), the sides s_k = sign(y_k),
    the geometry (V, Omega, gamma, cos delta, sin delta, r_y, r_z), the patch constants
    (a, b per N^(1/3); L1, L2, L3 per unit a; mu; app.contact.fastsim, app.contact.kalker) and
    the linear creep coefficients G a b C_11 / V, G a b C_22 / V (N s/m) at twice the wheel load
    (for the step check) and, with transient creep, the relaxation length sigma (m) and time
    sigma / V (s)."""
    from app.contact.fastsim import _cached_coefficients
    from app.contact.kalker import fastsim_flexibilities

    P = reduction
    X = np.stack([np.asarray(wheelset.point_modes[f"contact_{s}"], float) @ P for s in WHEELS])
    Y = np.stack([omega * wheelset.circumferential_derivative_rows(f"contact_{s}") @ P for s in WHEELS])
    R = rigid_rotation_rows(wheelset) @ P
    side = np.array([np.sign(float(wheelset.points_m[f"contact_{s}"][1])) for s in WHEELS])
    if not np.all(np.abs(side) == 1.0):
        raise ValueError("contact points must lie off the wheelset's mid-plane (y != 0)")
    delta = tangential.contact_angle_rad
    # The spin angle is a cyclic coordinate: a rigid rotation of the wheelset about its axle
    # leaves the spatial configuration of a body of revolution unchanged, so the material at
    # the contact keeps the reference velocity; only the spin *rate* enters the creepages
    # (through X q' and the rotation rows). The convective row of the spin direction,
    # Omega d/dtheta (e_y x x) = Omega R e_z at the tread, is the linearisation of a finite angle
    # and would turn the free-rolling spin angle, which grows like t, into a vertical velocity
    # Omega R theta and drifting creepages (measured before this projection: the mean lateral
    # creepage drifting linearly over the 52 m reference run, k_sigma rising with the run
    # length): it is projected out, Y <- Y (I - a a^T) with a the unit spin direction.
    spin = P.T @ np.concatenate([np.asarray(spin_coefficients, float), np.zeros(P.shape[0] - len(spin_coefficients))])
    spin /= np.linalg.norm(spin)
    Y = Y - np.einsum("kmi,i,j->kmj", Y, spin, spin)
    ry, rz = tangential.rail_contact_arm_m(hertz.rail_head_transverse_radius_m)
    geometry = np.array([speed, omega, float(tangential.conicity), np.cos(delta), np.sin(delta), ry, rz])
    a1, b1 = (float(v) for v in hertz.semi_axes(1.0))
    G = hertz.shear_modulus_pa
    coef = _cached_coefficients(round(a1 / b1, 9), float(hertz.poisson_ratio))
    l1, l2, l3 = fastsim_flexibilities(a1, b1, G, coef)
    patch = np.array([a1, b1, l1 / a1, l2 / a1, l3 / a1, float(tangential.friction_coefficient)])
    ab = a1 * b1 * (2.0 * wheel_load_n) ** (2.0 / 3.0)
    creep = (G * ab * coef.c11 / speed, G * ab * coef.c22 / speed)
    # transient creep: relaxation length sigma = f / k = 8 a / (3 pi) of the FASTSIM patch at the
    # static wheel load (app.contact.tangential), relaxation time tau = sigma / V
    sigma = tangential.relaxation_length_m(a1 * float(wheel_load_n) ** (1.0 / 3.0))
    return {"wheel_rows": np.ascontiguousarray(X), "convective_rows": np.ascontiguousarray(Y),
            "rotation_rows": np.ascontiguousarray(R), "side": side, "geometry": geometry, "patch": patch,
            "grid": np.array(tangential.fastsim_grid, np.int64), "creep_coefficients": creep,
            "relaxation": tangential.relaxed, "relaxation_length_m": sigma, "relaxation_time_s": sigma / speed,
            "model": tangential}


def _add_contact_object(mbs, system: ExplicitCoupledSystem, nodes: list) -> int:
    """The contact force user function (explicit solvers need no Jacobian; the static state is
    solved on the constraint assembly)."""
    if system.tangential is not None:
        return _add_tangential_contact_object(mbs, system, nodes)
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
        return contact_forces(qs, nw, Xw, rows, wt, r, c, CH, out, forces).tolist()

    return mbs.AddObject(ObjectGenericODE2(nodeNumbers=nodes, forceUserFunction=contact_force))


def _node_positions(track_groups, positions):
    """(node, positions of its coordinates in the contact object's vector) of every track group."""
    for j, groups in enumerate(track_groups):
        for node, idx in groups:
            yield node, positions[j][idx]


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
    tangential=None,
    hertz=None,
) -> ExplicitCoupledSystem:
    """Assemble the force-coupled system (module docstring); arguments as
    :func:`app.coupled.system.build_coupled_system`, plus ``tangential`` (an
    app.contact.tangential.TangentialContact; None or "none": normal contact only) and
    ``hertz`` (the app.contact.hertz.HertzContact whose semi-axes FASTSIM uses; needed with
    tangential contact). With tangential contact every track must model the lateral and
    torsion directions."""
    with_tangential = tangential is not None and tangential.enabled
    if with_tangential and hertz is None:
        raise ValueError("tangential contact needs the HertzContact (semi-axes, shear modulus)")
    if speed_m_per_s < 0 or (with_tangential and speed_m_per_s == 0):
        raise ValueError(f"speed_m_per_s = {speed_m_per_s}: must be > 0 with tangential contact (creepages are "
                         f"slip velocities over V), >= 0 otherwise")
    tracks, wheel_track = track_forms(tracks, symmetric)
    if with_tangential:
        for tr in tracks:
            missing = [d for d in ("lateral", "torsion") if d not in tr.params.directions]
            if missing:
                raise ValueError(f"tangential contact needs the rail's lateral and torsion modes: track directions "
                                 f"{tr.params.directions} lack {missing}")
    n_tracks = len(tracks)
    omega = speed_m_per_s / wheel_radius_m
    n = wheelset.n_modes
    ops = wheelset_operators(wheelset, omega, suspension, axle_load_n, gravity_m_per_s2,
                             with_geometric=geometric_stiffness)
    # the spin perturbation is held without tangential contact (nothing else restrains it) and
    # free with it (the longitudinal creep forces act on it)
    P = np.eye(n) if with_tangential else spin_free_basis(ops.spin_coefficients, n)
    nw = P.shape[1]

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
        row_functions.append(CompiledRailRow(tr._row_evaluator, positions[j], N, tr.params.cyclic_length_m))
    if with_tangential:  # then the lateral rows of all tracks, then the torsion rows
        for direction in ("lateral", "torsion"):
            for j, tr in enumerate(tracks):
                row_functions.append(CompiledRailRow(tr.row_evaluator(direction), positions[j], N,
                                                     tr.params.cyclic_length_m))
    contacts = series_contacts(tracks, wheel_track, hertz_constant_n_per_m15, irregularities, residual_flexibility,
                               wheel_residual_flexibility_m_per_n)
    X = np.vstack([np.asarray(wheelset.point_modes[f"contact_{s}"], float)[2] for s in WHEELS])
    system = ExplicitCoupledSystem(
        SC=SC, mbs=mbs, wheel_node=wheel_node, wheel_object=wheel_object, contact_object=-1,
        track_groups=track_groups, n_tracks=n_tracks, wheel_track=wheel_track, tracks=tracks,
        speed_m_per_s=speed_m_per_s, x0_m=x0_m, omega_rad_per_s=omega, contacts=contacts, operators=ops,
        reduction=P, wheel_rows=np.ascontiguousarray(X @ P), row_functions=row_functions, n_coordinates=N)
    if with_tangential:
        system.tangential = _tangential_data(wheelset, tangential, hertz, omega, speed_m_per_s, P, 0.5 * axle_load_n,
                                              ops.spin_coefficients)
        system.tangential["positions"] = {node: pos_of_node for node, pos_of_node in _node_positions(
            track_groups, positions)}
    system.set_time_grid(integrator.time_step_s)
    system.rows_per_step = bool(integrator.rail_rows_once_per_step)
    system._build_constraint_system = lambda: build_coupled_system(
        wheelset, tracks, hertz_constant_n_per_m15, irregularities, speed_m_per_s, axle_load_n, wheel_radius_m,
        suspension, integrator, symmetric, x0_m, gravity_m_per_s2, residual_flexibility,
        wheel_residual_flexibility_m_per_n, geometric_stiffness=geometric_stiffness)
    system.contact_object = _add_contact_object(mbs, system, nodes)
    mbs.Assemble()
    if mbs.systemData.ODE2Size() != N + system.n_relaxation:
        raise AssertionError("coordinate layout of the explicit system is not [wheel, track groups, relaxation]")
    return system
