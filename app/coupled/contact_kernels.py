"""Compiled (numba) kernels of the moving Hertz contact for the explicit coupled scheme.

The explicit scheme (``app.coupled.system_explicit``) evaluates the contact as a force at every
stage of the integrator. Per stage it needs, for each contact k on track j(k),

    e_k = X_k . q_w - w_j(x_c) . q_j          (wheel-minus-rail displacement, m)
    F_k = hertz_series_force(C_H, r_k(x_c) - e_k, c_k(x_c))     (N, app.contact.series)
    f   = sum_k F_k g_k,   g_k = [X_k ; -w_j(x_c)]              (generalised forces)

where X_k is the wheel's vertical contact row (modal, m per unit coordinate) and w_j(x) the
rail displacement row of track j under the contact at x (``CyclicTrackForm.rail_row``). The
row depends on the contact position only, so it is evaluated once per distinct stage time
(:class:`CompiledRailRow`, the same closed form as ``app.track.model.RailRowEvaluator``), and
the force law on the coordinates is one compiled call (:func:`contact_forces`).

With tangential contact (app.contact.tangential) :func:`tangential_contact_forces` replaces it:
the normal force along the inclined contact normal, the creepages of the wheel and rail material
at the contact (wheel rows, their Eulerian convective rows Omega dPhi/dtheta, rigid rotation
rows; rail vertical, lateral and torsion rows), FASTSIM's forces (the compiled march of
app.contact.fastsim, evaluated at every stage) and their generalised forces on the wheel and,
about the shear centre, on the rail.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from app.contact.fastsim import _march as _fastsim_march  # the compiled FASTSIM march (one source)
from app.contact.series import hertz_series_force


#: the series Hertz law of app.contact.series (one source: the same Python function, compiled)
hertz_series_force_kernel = numba.njit(cache=True)(hertz_series_force)


@numba.njit(cache=True)
def _rail_row_kernel(x, k, phase, w, B, A1, Ke, xs, L, c4, c2, corrected, pos_rail, pos_sleeper, out):
    """out[pos_rail] = phi - A1 rho, out[pos_sleeper] = Ke rho with phi_i = w_i cos(k_i x - phase_i),
    rho = g(x_s - x) - B phi (the residual-flexibility correction of
    ``app.track.model.RailRowEvaluator``, B with zero columns for the rigid modes; without the
    correction out[pos_rail] = phi). The matrix products go to BLAS (np.dot)."""
    nr = k.size
    phi = np.empty(nr)
    for i in range(nr):
        phi[i] = math.cos(k[i] * x - phase[i]) * w[i]
    if not corrected:
        for i in range(nr):
            out[pos_rail[i]] = phi[i]
        return
    ns = xs.size
    g = np.empty(ns)
    two_pi = 2.0 * math.pi
    pi = math.pi
    for j in range(ns):
        th = (two_pi * (xs[j] - x) / L) % two_pi
        t2 = th * th
        g[j] = (c4 * (pi ** 4 / 90.0 - pi ** 2 * t2 / 12.0 + pi * t2 * th / 12.0 - t2 * t2 / 48.0)
                + c2 * (pi ** 2 / 6.0 - pi * th / 2.0 + t2 / 4.0))
    rho = g - np.dot(B, phi)
    rail = phi - np.dot(A1, rho)
    for i in range(nr):
        out[pos_rail[i]] = rail[i]
    if pos_sleeper.size:
        sleeper = np.dot(Ke, rho)
        for j in range(pos_sleeper.size):
            out[pos_sleeper[j]] = sleeper[j]


@numba.njit(cache=True)
def _rail_rows_batch_kernel(x0, dx, m, k, phase, w, B, A1, Ke, xs, L, c4, c2, corrected, pos_rail, pos_sleeper,
                            row, out):
    """The rows of :func:`_rail_row_kernel` at the m equally spaced positions x_c = x0 + c dx
    (m; c = 0 .. m-1; the cyclic wavenumbers k_i = 2 pi p_i / L make cos(k x - phase) periodic,
    so x need not be reduced to [0, L)) into out[:, row, :] (out (m, n_rows, n)): the same
    closed form, with cos(k_i x_c - phase_i) by the rotation recurrence from the exact value at
    x0 (one cos and sin per mode instead of m; ~m eps of round-off) and the products as
    matrix-matrix products (Rho = G - B Phi, rail = Phi - A1 Rho, sleepers = Ke Rho; one BLAS-3
    call each instead of m matrix-vector products: the batch of step-grid rows of
    app.coupled.system_explicit)."""
    nr = k.size
    phi = np.empty((nr, m))
    for i in range(nr):
        a = k[i] * x0 - phase[i]
        ca, sa = math.cos(a), math.sin(a)
        cd, sd = math.cos(k[i] * dx), math.sin(k[i] * dx)
        for c in range(m):
            phi[i, c] = ca * w[i]
            ca, sa = ca * cd - sa * sd, sa * cd + ca * sd
    if not corrected:
        for c in range(m):
            for i in range(nr):
                out[c, row, pos_rail[i]] = phi[i, c]
        return
    ns = xs.size
    g = np.empty((ns, m))
    two_pi = 2.0 * math.pi
    pi = math.pi
    for j in range(ns):
        for c in range(m):
            th = (two_pi * (xs[j] - (x0 + c * dx)) / L) % two_pi
            t2 = th * th
            g[j, c] = (c4 * (pi ** 4 / 90.0 - pi ** 2 * t2 / 12.0 + pi * t2 * th / 12.0 - t2 * t2 / 48.0)
                       + c2 * (pi ** 2 / 6.0 - pi * th / 2.0 + t2 / 4.0))
    rho = g - np.dot(B, phi)
    rail = phi - np.dot(A1, rho)
    for c in range(m):
        for i in range(nr):
            out[c, row, pos_rail[i]] = rail[i, c]
    if pos_sleeper.size:
        sleeper = np.dot(Ke, rho)
        for c in range(m):
            for j in range(pos_sleeper.size):
                out[c, row, pos_sleeper[j]] = sleeper[j, c]


class CompiledRailRow:
    """The vertical rail displacement row w(x) of a track (cyclic block coordinates) scattered
    into a longer coordinate vector: ``row(x, out)`` writes w(x)[i] into out[position[i]]
    (positions of the track's coordinates in the target vector), compiled.

    Built from the track model's own evaluator (``TrackModel.row_evaluator("vertical", True,
    cyclic_basis=True)``) so that the closed form and its constants exist once; the
    constructor checks the compiled row against that evaluator at a few positions, to 1e-7 of
    the row's largest entry: the same arithmetic in another summation order, but the
    correction rho = g - B phi cancels by a factor ~3e6 (reference track: |g| 1.6e-5,
    |rho| 5e-12 m/N), so either order carries ~1e-9 relative round-off in the sleeper columns."""

    def __init__(self, evaluator, position: np.ndarray, length: int, cyclic_length_m: float | None = None):
        ev = evaluator
        position = np.asarray(position, np.int64)
        # the rows are periodic in the cyclic length L (the batched kernel relies on it): every
        # wavenumber is a whole number of waves per L. k = 2 pi n / L in floating point gives back
        # n to a few eps x n (~1e-13 for the ~1e3 waves of an 8 kHz track); a non-cyclic k is off
        # by a fraction of a wave, so 1e-9 of the largest n separates the two on any machine
        L = float(ev.L) if ev.corrected else cyclic_length_m
        if L is not None:
            waves = np.asarray(ev.k, float) * float(L) / (2.0 * np.pi)
            if np.max(np.abs(waves - np.round(waves)), initial=0.0) > 1e-9 * max(np.max(np.abs(waves)), 1.0):
                raise ValueError("rail row wavenumbers are not cyclic (k L / 2 pi not whole numbers)")
        self.periodic = L is not None
        sl = np.arange(ev.n)[ev.sl]
        self.length = int(length)
        self._pos_rail = position[sl]
        self._k = np.ascontiguousarray(ev.k, float)
        self._phase = np.ascontiguousarray(ev.phase, float)
        self._w = np.ascontiguousarray(ev.w, float)
        if ev.corrected:
            B = np.zeros((len(ev.xs), self._k.size))
            B[:, np.asarray(ev.flex)] = ev.B
            Ke = np.ascontiguousarray(ev.Ke, float) if ev.ss is not None else np.zeros((0, len(ev.xs)))
            self._args = (B, np.ascontiguousarray(ev.A1, float), Ke, np.ascontiguousarray(ev.xs, float),
                          float(ev.L), float(ev.c4), float(ev.c2), True)
            # the vertical row has sleeper columns (K_e rho); other directions have none
            ss = np.arange(ev.n)[ev.ss] if ev.ss is not None else np.zeros(0, np.int64)
            self._pos_sleeper = position[ss]
        else:
            z2 = np.zeros((0, 0))
            self._args = (z2, z2, z2, np.zeros(0), 1.0, 0.0, 0.0, False)
            self._pos_sleeper = np.zeros(0, np.int64)
        self._check(ev, position)

    def __call__(self, x_m: float, out: np.ndarray) -> np.ndarray:
        _rail_row_kernel(float(x_m), self._k, self._phase, self._w, *self._args, self._pos_rail,
                         self._pos_sleeper, out)
        return out

    def rows_at(self, x0_m: float, dx_m: float, out: np.ndarray, row: int) -> np.ndarray:
        """The rows at the out.shape[0] positions x0_m + c dx_m (m) into out[:, row, :] (out (m,
        n_rows, length), zero where this track has no coordinates), by the batched kernel (the
        positions may run past the cyclic length only for a row checked periodic)."""
        if not self.periodic and out.shape[0] > 1 and dx_m != 0.0:
            raise ValueError("batched rows of a row not checked periodic (give cyclic_length_m)")
        _rail_rows_batch_kernel(float(x0_m), float(dx_m), int(out.shape[0]), self._k, self._phase, self._w,
                                *self._args, self._pos_rail, self._pos_sleeper, int(row), out)
        return out

    def _check(self, ev, position):
        L = float(self._args[4]) if self._args[7] else 1.0
        for x in (0.0, 0.123 * L, 0.731 * L):
            ref = np.asarray(ev(x))
            rows = [self(x, np.zeros(self.length))[position]]
            if self.periodic:
                rows.append(self.rows_at(x - 0.37 * L, 0.37 * L, np.zeros((2, 1, self.length)), 0)[1, 0][position])
            for row in rows:
                if np.max(np.abs(row - ref)) > 1e-7 * max(np.max(np.abs(ref)), 1e-300):
                    raise AssertionError("compiled rail row differs from the track model's evaluator")


@numba.njit(cache=True)
def contact_forces(q, n_wheel, wheel_rows, rail_rows, wheel_track, r, c, hertz_constant, out, forces):
    """Generalised contact forces out = sum_k F_k [X_k ; -w_j(k)] for coordinates q.

    q: all coordinates [q_w (n_wheel), track coordinates ...]; wheel_rows (2, n_wheel) the X_k;
    rail_rows (n_tracks, len(q)) the rail rows scattered to their coordinates (zero elsewhere);
    wheel_track (2,) the track of each wheel; r, c (2,) irregularity (m) and series flexibility
    (m/N) at the contact; forces (2,) receives F_k (N); ``out`` is written in place and
    returned."""
    n = q.size
    nt = rail_rows.shape[0]
    rail = np.zeros(nt)
    for j in range(nt):
        s = 0.0
        for i in range(n_wheel, n):
            s += rail_rows[j, i] * q[i]
        rail[j] = s
    for k in range(2):
        s = 0.0
        for i in range(n_wheel):
            s += wheel_rows[k, i] * q[i]
        e = s - rail[wheel_track[k]]
        forces[k] = hertz_series_force_kernel(hertz_constant, r[k] - e, c[k])
    for i in range(n_wheel):
        out[i] = wheel_rows[0, i] * forces[0] + wheel_rows[1, i] * forces[1]
    for i in range(n_wheel, n):
        out[i] = 0.0
    for j in range(nt):
        fj = 0.0
        for k in range(2):
            if wheel_track[k] == j:
                fj += forces[k]
        if fj != 0.0:
            for i in range(n_wheel, n):
                out[i] -= rail_rows[j, i] * fj
    return out


@numba.njit(cache=True)
def contact_approaches(q, n_wheel, wheel_rows, rail_rows, wheel_track, out):
    """e_k = X_k . q_w - w_j(k) . q (m), the wheel-minus-rail displacement at each contact (the
    coordinates of the rows, n = rail_rows.shape[1]; q may be longer)."""
    n = rail_rows.shape[1]
    for k in range(2):
        s = 0.0
        for i in range(n_wheel):
            s += wheel_rows[k, i] * q[i]
        j = wheel_track[k]
        for i in range(n_wheel, n):
            s -= rail_rows[j, i] * q[i]
        out[k] = s
    return out


# ------------------------------------------------------------------ tangential (FASTSIM) contact

#: columns of the per-contact state written by :func:`tangential_contact_forces`
CONTACT_STATE_COLUMNS = ("normal_force_n", "longitudinal_force_n", "lateral_force_n", "spin_moment_n_m",
                         "longitudinal_creepage", "lateral_creepage", "spin_creepage_per_m",
                         "normal_approach_m")


@numba.njit(cache=True)
def tangential_contact_forces(q, qd, n_wheel, wheel_rows, convective_rows, rotation_rows, rail_rows, wheel_track,
                              side, geometry, r, c, hertz_constant, patch, grid, out, state, relaxed, steady):
    """Generalised contact forces with the normal force along the contact normal and FASTSIM's
    tangential forces (app.contact.tangential, app.coupled.system_explicit).

    q, qd: all coordinates and velocities [q_w (n_wheel), track ...]. wheel_rows (2, 3, n_wheel):
    the wheel's (x, y, z) displacement rows at contact k (m per unit coordinate);
    convective_rows (2, 3, n_wheel): Omega d/dtheta of them (the Eulerian convective velocity
    Omega du/dtheta, m/s per unit coordinate); rotation_rows (3, n_wheel): the rigid rotation
    angles (rad per unit coordinate). rail_rows (3 n_tracks, len(q)): vertical rows of the
    tracks, then lateral, then torsion (scattered, zero elsewhere). side (2,): s_k = sign(y_k).
    geometry: (V, Omega, gamma, cos delta, sin delta, r_y, r_z): speed (m/s), spin (rad/s),
    conicity, contact angle, the contact's arm from the rail's shear centre (m, left-rail axes).
    r, c (2,): irregularity (m) and series flexibility (m/N); patch: (a1, b1, l1, l2, l3, mu):
    semi-axes per N^(1/3) (m N^-1/3), FASTSIM flexibilities per unit a (1/Pa), friction;
    grid (2,): FASTSIM (nx, ny). ``steady`` (2, 3) receives FASTSIM's steady Fx, Fy, Mz per
    contact; ``relaxed`` (2, 3) or an empty (0, 3) array: with transient creep the creep forces
    applied (and written to ``state``) are these relaxed values, the velocities of the
    relaxation coordinates of app.coupled.system_explicit (tau G'' + G' = F_steady, F = G'),
    instead of the steady ones. The coordinates are those of the rail rows,
    n = rail_rows.shape[1] (q and qd may be longer); an ``out`` of n + 6 entries also receives
    the steady forces [Fx, Fy, Mz] x 2 contacts in out[n:], the generalised force on the
    relaxation coordinates. ``state`` (2, 8) receives, per contact, N, Fx, Fy, Mz (applied
    forces on the wheel in the contact frame, N and N m), xi, eta, phi (1/m) and the normal
    approach.

    Per contact k (s = side[k], n = (0, -s sd, cd), t_x = (1, 0, 0), t_y = (0, cd, s sd)):
        rail displacement  d_r = (0, s (v - r_z theta), w + r_y theta)   (v, theta, w rail rows . q)
        approach           e_n = n . (X_k q_w - d_r),   N = hertz_series(C_H, r_k cd - e_n, c_k)
        slip velocity      dv = X_k qd_w + Y_k q_w - d_r(qd)   (Y_k = Omega dX_k/dtheta)
        creepages          xi  = (dv_x - Omega s gamma (X_k q_w - d_r)_y) / V,  eta = dv . t_y / V,
                           phi = (-s sd (Omega + w_y) + cd w_z) / V,   w = rotation_rows . qd_w
        force on the wheel f = N n + Fx t_x + Fy t_y, moment Mz n (FASTSIM, Kalker's signs)
        generalised        wheel: X_k^T f + R^T (Mz n); rail: w-row f_r,z, v-row s f_r,y,
                           theta-row (r_y f_r,z - s r_z f_r,y), f_r = -f.
    """
    n = rail_rows.shape[1]
    nt = rail_rows.shape[0] // 3
    V, Om, gam, cd, sd, ry, rz = geometry[0], geometry[1], geometry[2], geometry[3], geometry[4], geometry[5], geometry[6]
    a1, b1, l1, l2, l3, mu = patch[0], patch[1], patch[2], patch[3], patch[4], patch[5]
    rd = np.zeros(3 * nt)
    rv = np.zeros(3 * nt)
    for j in range(3 * nt):
        s0 = 0.0
        s1 = 0.0
        for i in range(n_wheel, n):
            s0 += rail_rows[j, i] * q[i]
            s1 += rail_rows[j, i] * qd[i]
        rd[j] = s0
        rv[j] = s1
    w = np.zeros(3)
    for m in range(3):
        s0 = 0.0
        for i in range(n_wheel):
            s0 += rotation_rows[m, i] * qd[i]
        w[m] = s0
    for i in range(out.size):
        out[i] = 0.0
    gz = np.zeros(nt)
    gy = np.zeros(nt)
    gt = np.zeros(nt)
    relax_force = out.size == n + 6
    for k in range(2):
        s = side[k]
        j = wheel_track[k]
        # rail displacement and velocity at the contact point (track axes)
        dry = s * (rd[nt + j] - rz * rd[2 * nt + j])
        drz = rd[j] + ry * rd[2 * nt + j]
        vry = s * (rv[nt + j] - rz * rv[2 * nt + j])
        vrz = rv[j] + ry * rv[2 * nt + j]
        dw = np.zeros(3)
        vw = np.zeros(3)
        for m in range(3):
            s0 = 0.0
            s1 = 0.0
            for i in range(n_wheel):
                s0 += wheel_rows[k, m, i] * q[i]
                s1 += wheel_rows[k, m, i] * qd[i] + convective_rows[k, m, i] * q[i]
            dw[m] = s0
            vw[m] = s1
        e_n = -s * sd * (dw[1] - dry) + cd * (dw[2] - drz)
        N = hertz_series_force_kernel(hertz_constant, r[k] * cd - e_n, c[k])
        xi = (vw[0] - Om * s * gam * (dw[1] - dry)) / V
        eta = (cd * (vw[1] - vry) + s * sd * (vw[2] - vrz)) / V
        phi = (-s * sd * (Om + w[1]) + cd * w[2]) / V
        fx = 0.0
        fy = 0.0
        mz = 0.0
        if N > 0.0:
            c3 = N ** (1.0 / 3.0)
            a = a1 * c3
            b = b1 * c3
            L1 = l1 * a
            L2 = l2 * a
            L3 = l3 * a
            p_centre = 2.0 * N / (math.pi * a * b)
            fx, fy, mz, _ = _fastsim_march(a, b, grid[0], grid[1], xi / L1, -phi / L3, eta / L2, phi / L3,
                                           mu * p_centre, False, 1.0)
        steady[k, 0] = fx
        steady[k, 1] = fy
        steady[k, 2] = mz
        if relax_force:
            out[n + 3 * k] = fx
            out[n + 3 * k + 1] = fy
            out[n + 3 * k + 2] = mz
        if relaxed.shape[0] == 2:
            fx = relaxed[k, 0]
            fy = relaxed[k, 1]
            mz = relaxed[k, 2]
        state[k, 0] = N
        state[k, 1] = fx
        state[k, 2] = fy
        state[k, 3] = mz
        state[k, 4] = xi
        state[k, 5] = eta
        state[k, 6] = phi
        state[k, 7] = e_n
        # force and moment on the wheel (track axes)
        f0 = fx
        f1 = -s * sd * N + cd * fy
        f2 = cd * N + s * sd * fy
        m1 = -s * sd * mz
        m2 = cd * mz
        for i in range(n_wheel):
            out[i] += (wheel_rows[k, 0, i] * f0 + wheel_rows[k, 1, i] * f1 + wheel_rows[k, 2, i] * f2
                       + rotation_rows[1, i] * m1 + rotation_rows[2, i] * m2)
        # the opposite force on the rail: vertical, lateral and torsion rows (summed per track,
        # applied in one pass below)
        gz[j] += -f2
        gy[j] += -s * f1
        gt[j] += -ry * f2 + s * rz * f1
    for j in range(nt):
        for i in range(n_wheel, n):
            out[i] += rail_rows[j, i] * gz[j] + rail_rows[nt + j, i] * gy[j] + rail_rows[2 * nt + j, i] * gt[j]
    return out
