"""A track model in its exact cyclic block basis, as the coupled system consumes it.

For uniform supports the track's (M, C, K) split exactly into independent blocks
(``app.track.model.TrackModel.cyclic_blocks``); :class:`CyclicTrackForm` assembles them from
the blocks only (no round-off fill), gathers whole blocks into groups of about ``group_size``
coordinates (one Exudyn node and object each), evaluates the moving rail row w(x) T in the
block coordinates (m per unit coordinate), and tabulates the truncated-mode own-load
flexibility c(x) (m/N) over one period.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp


class CyclicTrackForm:
    """A track model in its exact cyclic block basis q = T q_cyc (uniform supports): the
    matrices are assembled from the independent blocks only (no round-off fill), the rail rows
    are w(x) T. Falls back to the plain coordinates when the track has no block form."""

    def __init__(self, track):
        self.track = track
        self.params = track.params
        blocks = getattr(track, "cyclic_blocks", None)
        self.blocks = blocks
        n = track.n_coordinates
        self.n_coordinates = n
        if blocks is None:
            self.T = None
            self.mass_sparse = sp.csr_matrix(track.mass_sparse)
            self.damping_sparse = sp.csr_matrix(track.damping_sparse)
            self.stiffness_sparse = sp.csr_matrix(track.stiffness_sparse)
            return
        self.T = sp.csr_matrix(blocks.transformation)
        mats = [[], [], []]
        rows, cols = [], []
        for b, idx in enumerate(blocks.blocks):
            Mb, Cb, Kb = blocks.block_matrices(b)
            I, J = np.meshgrid(idx, idx, indexing="ij")
            rows.append(I.ravel())
            cols.append(J.ravel())
            for k, A in enumerate((Mb, Cb, Kb)):
                mats[k].append(A.ravel())
        rows = np.concatenate(rows)
        cols = np.concatenate(cols)
        M, C, K = (sp.csr_matrix((np.concatenate(v), (rows, cols)), shape=(n, n)) for v in mats)
        for A in (M, C, K):
            A.eliminate_zeros()
        self.mass_sparse, self.damping_sparse, self.stiffness_sparse = M, C, K

    def groups(self, group_size: int):
        """Index arrays of groups of whole independent blocks, about ``group_size`` coordinates
        each; the matrices have no coupling between groups. A track with no block form (non-
        uniform supports) is one group: exact, but slower."""
        if self.blocks is None:
            return [np.arange(self.n_coordinates)]
        out, cur = [], []
        for idx in self.blocks.blocks:
            if cur and sum(len(c) for c in cur) + len(idx) > group_size:
                out.append(np.concatenate(cur))
                cur = []
            cur.append(np.asarray(idx))
        if cur:
            out.append(np.concatenate(cur))
        return out

    def rail_displacement_rows(self, x_m):
        """Rail vertical displacement rows (len(x), n) in the block coordinates."""
        W = np.asarray(self.track.rail_displacement_rows(x_m))
        return W if self.T is None else np.asarray(W @ self.T)

    @cached_property
    def _row_evaluator(self):
        ev = getattr(self.track, "row_evaluator", None)
        if ev is None:
            return lambda x: self.rail_displacement_rows(np.atleast_1d(x))[0]
        return ev("vertical", True, cyclic_basis=self.T is not None)

    def row_evaluator(self, direction: str):
        """The track model's residual-flexibility-corrected row evaluator of ``direction``
        ("vertical", "lateral" (m, +y) or "torsion" (rad about +x)) in the block coordinates."""
        return self.track.row_evaluator(direction, True, cyclic_basis=self.T is not None)

    def rail_row(self, x_m: float) -> np.ndarray:
        """The rail vertical displacement row at one position x (m), block coordinates: the
        per-step evaluation of the moving contact (fast path of the track model)."""
        return np.asarray(self._row_evaluator(float(x_m)))

    @cached_property
    def _flexibility_table(self):
        """Table of the truncated-mode own-load flexibility c(x) (m/N) over one period (a sleeper
        bay for uniform supports, the cyclic length otherwise), 1 mm apart, read by linear
        interpolation: c(x) is smooth with kinks only at the seats, which are table points;
        the interpolation error is ~2e-5 relative (tests/test_system.py)."""
        f = getattr(self.track, "load_point_flexibility", None)
        p = self.params
        period = p.sleeper_spacing_m if p.uniform_supports else p.cyclic_length_m
        n = max(int(round(period / 1e-3)), 8)
        x = np.linspace(0.0, period, n + 1)
        c = np.zeros(n + 1) if f is None else np.asarray(f(x[:-1]), float)
        if c.size == n:
            c = np.append(c, c[0])
        return period, n / period, c.tolist()

    def load_point_flexibility(self, x_m):
        """Own-load quasi-static flexibility of the truncated rail modes at x (m/N), tabulated;
        scalar x gives a float (the per-step path), arrays give arrays."""
        period, scale, table = self._flexibility_table
        if np.ndim(x_m) == 0:
            u = (float(x_m) % period) * scale
            i = min(int(u), len(table) - 2)
            w = u - i
            return table[i] * (1.0 - w) + table[i + 1] * w
        u = np.mod(np.asarray(x_m, float), period) * scale
        tab = np.asarray(table)
        i = np.minimum(u.astype(int), tab.size - 2)
        w = u - i
        return tab[i] * (1.0 - w) + tab[i + 1] * w
