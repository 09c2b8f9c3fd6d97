"""The Hertz law in series with the residual flexibilities at each wheel-rail contact.

At contact k the total approach d_k = r_k(x) - e_k (irregularity minus the wheel-minus-rail
displacement of the modelled modes, m) is shared by the Hertz spring and a linear flexibility in
series, c_k(x) = c_rail(x) + c_wheel,k (m/N): the rail modes above the track's f_max condensed
quasi-statically under the load (``CyclicTrackForm.load_point_flexibility``) and the wheelset
modes beyond the kept ones at the contact point (the static correction). The force solves

    F_k = C_H max(delta_H, 0)^1.5,   delta_H = d_k - c_k F_k,

one scalar equation per wheel (:func:`hertz_series_force`), and its tangent is

    dF/dd = k_H / (1 + c k_H),   k_H = 1.5 C_H sqrt(delta_H) = 1.5 C_H^(2/3) F^(1/3).

Signs: z up; delta > 0 is compression; d <= 0 gives F = 0 (loss of contact).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np


def hertz_series_force(hertz_constant: float, approach_m: float, series_flexibility_m_per_n: float) -> float:
    """Contact force F (N) of a Hertz spring F = C_H delta_H^1.5 in series with a linear
    flexibility c (m/N) under a total approach d (m): F = C_H u^3 with u = sqrt(delta_H) the
    positive root of  c C_H u^3 + u^2 - d = 0  (delta_H = d - c F). The cubic is convex and
    increasing for u > 0 and u = sqrt(d) lies above the root, so Newton from there converges
    monotonically (quadratically near the root). d <= 0 gives F = 0 (loss of contact)."""
    d = approach_m
    if d <= 0.0:
        return 0.0
    a = series_flexibility_m_per_n * hertz_constant
    u = math.sqrt(d)
    if a <= 0.0:
        return hertz_constant * d * u
    for _ in range(60):
        f = (a * u + 1.0) * u * u - d
        step = f / ((3.0 * a * u + 2.0) * u)
        u -= step
        if step <= 1e-15 * u:
            break
    return hertz_constant * u * u * u


def hertz_series_force_array(hertz_constant: float, approach_m, series_flexibility_m_per_n) -> np.ndarray:
    """:func:`hertz_series_force` over arrays (same shape, or c broadcast to it): the same Newton
    iteration with the same operations in the same order and the same stop per element, so each
    entry equals the scalar law's result exactly; a history of n samples costs a few dozen array
    passes instead of n Python calls."""
    d = np.asarray(approach_m, dtype=float)
    a = np.broadcast_to(np.asarray(series_flexibility_m_per_n, dtype=float), d.shape) * hertz_constant
    F = np.zeros(d.shape)
    pos = d > 0.0
    u = np.sqrt(np.where(pos, d, 0.0))
    lin = pos & (a <= 0.0)
    F[lin] = hertz_constant * d[lin] * u[lin]
    act = pos & (a > 0.0)
    idx = np.flatnonzero(act)
    ui, ai, di = u.ravel()[idx], a.ravel()[idx], d.ravel()[idx]
    uf = u.ravel()
    for _ in range(60):
        if idx.size == 0:
            break
        f = (ai * ui + 1.0) * ui * ui - di
        step = f / ((3.0 * ai * ui + 2.0) * ui)
        ui = ui - step
        uf[idx] = ui
        go = ~(step <= 1e-15 * ui)
        idx, ui, ai, di = idx[go], ui[go], ai[go], di[go]
    u = uf.reshape(d.shape)
    F[act] = hertz_constant * u[act] * u[act] * u[act]
    return F


@dataclass
class SeriesHertzContacts:
    """The two contacts' force law at contact position x = x0 + V t (m).

    hertz_constant_n_per_m1_5: C_H (N/m^1.5); irregularity: x -> (r_left, r_right) (m);
    rail_flexibility: per wheel, x -> c_rail (m/N) of the rail that wheel runs on, or None (no
    track residual flexibility); wheel_flexibility_m_per_n: (left, right) c_wheel (m/N);
    cyclic_length_m: the track's period L (the flexibility is read at x mod L).

    The per-step path evaluates the irregularity and flexibilities once per position and keeps
    them until the position changes (Newton iterations of one step share them)."""

    hertz_constant_n_per_m1_5: float
    irregularity: Callable
    rail_flexibility: Sequence | None
    wheel_flexibility_m_per_n: tuple
    cyclic_length_m: float
    _cache: dict = field(default_factory=lambda: {"x": None, "r": None, "c": None}, repr=False)

    def geometry(self, x_m: float):
        """((r_left, r_right) m, (c_left, c_right) m/N) at contact position x (m)."""
        cache = self._cache
        if cache["x"] != x_m:
            r = self.irregularity(x_m)
            cache["x"] = x_m
            cache["r"] = (float(r[0]), float(r[1]))
            cache["c"] = self._flexibility_scalar(x_m % self.cyclic_length_m)
        return cache["r"], cache["c"]

    def _flexibility_scalar(self, x_mod: float):
        cw = self.wheel_flexibility_m_per_n
        if self.rail_flexibility is None:
            return (float(cw[0]), float(cw[1]))
        return tuple(float(self.rail_flexibility[k](x_mod)) + float(cw[k]) for k in range(2))

    def forces(self, x_m: float, e) -> tuple:
        """Hertz force (N) of each wheel for wheel-minus-rail displacements e (m) at x (m)."""
        r, c = self.geometry(x_m)
        CH = self.hertz_constant_n_per_m1_5
        return (hertz_series_force(CH, r[0] - e[0], c[0]), hertz_series_force(CH, r[1] - e[1], c[1]))

    def tangent_stiffness(self, x_m: float, e) -> tuple:
        """dF_k/d(delta_k) (N/m) of each wheel: k_H / (1 + c k_H); 0 without contact."""
        r, c = self.geometry(x_m)
        CH = self.hertz_constant_n_per_m1_5
        out = []
        for k in range(2):
            F = hertz_series_force(CH, r[k] - e[k], c[k])
            if F > 0.0:
                kh = 1.5 * CH ** (2.0 / 3.0) * F ** (1.0 / 3.0)
                out.append(kh / (1.0 + c[k] * kh))
            else:
                out.append(0.0)
        return tuple(out)

    def series_flexibility(self, x_m) -> np.ndarray:
        """(n, 2) series flexibility c_k (m/N) of each contact at positions x (m)."""
        x = np.mod(np.atleast_1d(np.asarray(x_m, float)), self.cyclic_length_m)
        cw = np.asarray(self.wheel_flexibility_m_per_n, float)
        if self.rail_flexibility is None:
            return np.tile(cw, (x.size, 1))
        return np.column_stack([np.asarray(self.rail_flexibility[k](x), float) + cw[k] for k in range(2)])

    def force_history(self, x_m, e, r) -> np.ndarray:
        """(n, 2) contact forces (N) along recorded positions x (m), for the recorded
        wheel-minus-rail displacements e (n, 2) and irregularities r (n, 2) (m)."""
        x = np.atleast_1d(np.asarray(x_m, float))
        c = self.series_flexibility(x)
        # the scalar law over the whole history at once (identical per sample)
        d = np.asarray(r, float) - np.asarray(e, float)
        return hertz_series_force_array(self.hertz_constant_n_per_m1_5, d.reshape(x.size, 2), c)
