"""Frequency-domain receptance of the modelled track (from the same M, C, K as the time domain).

    alpha(omega; x_r, x_f) = r(x_r)^T (K - omega^2 M + i omega C)^-1 r(x_f)      [m/N]

r(x) = rail rows at x (vertical displacement by default). Displacement and force are in the same
positive sense (+z for vertical), so the static receptance is positive. Uniform supports use the
exact cyclic blocks (small dense solves per block); non-uniform supports solve the full system.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from app.track import TrackModel

__all__ = ["receptance", "static_stiffness_n_per_m", "local_maxima"]


def receptance(track: TrackModel, frequencies_hz, x_response_m: float, x_force_m: float | None = None,
               direction: str = "vertical", quantity: str = "displacement",
               residual: bool = True) -> np.ndarray:
    """Complex point (x_force = x_response) or transfer receptance at the given frequencies.

    The rows are the corrected ones of ``TrackModel.rail_rows``; residual: add the own-load
    quasi-static flexibility of the truncated modes (``TrackModel.load_point_flexibility``),
    which makes the receptance exact at zero frequency (displacement only)."""
    f = np.atleast_1d(np.asarray(frequencies_hz, float))
    if np.any(f < 0) or not np.all(np.isfinite(f)):
        raise ValueError(f"frequencies_hz must be finite and >= 0, got min {f.min()!r}")
    xf = x_response_m if x_force_m is None else x_force_m
    r = track.rail_rows(x_response_m, direction, quantity)[0]
    g = track.rail_rows(xf, direction, "displacement")[0]
    om = 2 * np.pi * f
    extra = 0.0
    if residual and quantity == "displacement":
        extra = float(track.load_point_flexibility(x_response_m, direction, x2_m=xf)[0])
    out = np.empty(f.size, complex)
    blocks = track.cyclic_blocks
    if blocks is None:
        M, C, K = track.mass, track.damping, track.stiffness
        for i, w in enumerate(om):
            out[i] = r @ np.linalg.solve(K - w * w * M + 1j * w * C, g)
        return out + extra
    T = blocks.transformation
    rt, gt = T.T @ r, T.T @ g
    out[:] = 0
    for b, idx in enumerate(blocks.blocks):
        rb, gb = rt[idx], gt[idx]
        if not (np.any(rb) and np.any(gb)):
            continue
        Mb, Cb, Kb = blocks.block_matrices(b)
        D = Kb[None] - (om**2)[:, None, None] * Mb[None] + 1j * om[:, None, None] * Cb[None]
        out += np.linalg.solve(D, np.broadcast_to(gb, (f.size, gb.size))[..., None])[..., 0] @ rb
    return out + extra


def static_stiffness_n_per_m(track: TrackModel, x_m: float) -> float:
    """Static vertical point stiffness F / w at x (N/m), positive."""
    return float(1.0 / receptance(track, [0.0], x_m).real[0])


def local_maxima(f_hz, magnitude, f_lo: float, f_hi: float) -> np.ndarray:
    """Frequencies of the local maxima of |alpha| in [f_lo, f_hi], refined by a parabola through
    the three grid points around each maximum (log magnitude)."""
    f = np.asarray(f_hz, float)
    a = np.log(np.asarray(magnitude, float))
    peaks = []
    for i in range(1, f.size - 1):
        if a[i] > a[i - 1] and a[i] >= a[i + 1] and f_lo <= f[i] <= f_hi:
            x = f[i - 1:i + 2]
            c = np.polyfit(x - x[1], a[i - 1:i + 2], 2)
            peaks.append(x[1] - c[1] / (2 * c[0]) if c[0] < 0 else x[1])
    return np.array(peaks)
