"""Sub-sample estimate of the maximum of a uniformly sampled smooth signal (issue 14).

The maximum over the samples x_n = x(t_0 + n h) under-estimates the signal's maximum: for a
component A cos(2 pi f t) by up to A (1 - cos(pi f h)), an O(h^2) error (0.6 % of A for f =
1389 Hz at h = 4e-5 s, 2.7 % at 5.3e-5 s). That is the limit of a longer explicit step, whose
integration error is O(h^4). Here each interior local maximum x_i (x_{i-1} <= x_i >= x_{i+1}) is
refined by the cubic through four samples, x_i, its larger neighbour and the two points beside
them, in local coordinates s = (t - t_i) / h towards the larger neighbour (s = -1, 0, 1, 2):

    p(s) = c0 + c1 s + c2 s^2 + c3 s^3,  c0 = y1,  c2 = (y0 - 2 y1 + y2) / 2,
    c3 = (y3 - 3 y2 + 3 y1 - y0) / 6,    c1 = y2 - y1 - c2 - c3,

whose stationary point with p'' < 0 is s* = c1 / (sqrt(c2^2 - 3 c1 c3) - c2) (the stable form of
the quadratic root). The estimate is the largest of the samples and of p(s*) over the local
maxima with -1 <= s* <= 1 (every local maximum is refined, so a higher peak between samples next
to a slightly higher sample is not lost). Error O(h^4) for a smooth signal (the interpolation
error of a cubic; measured rate 3.8-4.0 on sums of sinusoids, tests/test_postprocess.py), against
O(h^2) of the sample maximum and O(h^3) of the three-point parabola (asymmetric peaks). A local
maximum less than two samples from either end keeps its sample value. Units: those of x.
"""
from __future__ import annotations

import numpy as np


def sampled_maximum(x) -> float:
    """Sub-sample estimate of max x(t) from uniform samples x (1-D, finite), see module doc."""
    x = np.asarray(x, dtype=float)
    best = float(np.max(x))
    n = x.size
    if n < 4:
        return best
    i = np.nonzero((x[1:-1] >= x[:-2]) & (x[1:-1] >= x[2:]))[0] + 1
    d = np.where(x[i + 1] >= x[i - 1], 1, -1)  # towards the larger neighbour
    keep = (i - d >= 0) & (i - d <= n - 1) & (i + 2 * d >= 0) & (i + 2 * d <= n - 1)
    i, d = i[keep], d[keep]
    if i.size == 0:
        return best
    y0, y1, y2, y3 = x[i - d], x[i], x[i + d], x[i + 2 * d]
    c3 = (y3 - 3.0 * y2 + 3.0 * y1 - y0) / 6.0
    c2 = 0.5 * (y0 - 2.0 * y1 + y2)
    c1 = y2 - y1 - c2 - c3
    disc = c2 * c2 - 3.0 * c1 * c3
    den = np.sqrt(np.maximum(disc, 0.0)) - c2
    ok = (disc >= 0.0) & (den > 0.0)
    s = np.where(ok, c1 / np.where(ok, den, 1.0), 0.0)
    ok &= (s >= -1.0) & (s <= 1.0)
    if not ok.any():
        return best
    s = s[ok]
    v = y1[ok] + s * (c1[ok] + s * (c2[ok] + s * c3[ok]))
    return max(best, float(v.max()))


def sampled_maximum_abs(x) -> float:
    """Sub-sample estimate of max |x(t)|: the larger of the estimates for x and -x."""
    x = np.asarray(x, dtype=float)
    return max(sampled_maximum(x), sampled_maximum(-x))
