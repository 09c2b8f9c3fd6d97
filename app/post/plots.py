"""PNG plots of one run: pure functions of a RunResult (they never see the simulation, and they
take the material-point analysis from the result, which computes it once).

- plot_force_vs_distance: contact force per wheel vs travelled distance, the irregularity on a
  second axis (scaled to the force axis range, as in the method's figures); with tangential
  contact a panel below with the lateral and longitudinal creep forces.
- plot_stress_vs_angle: material-point sigma_yy vs wheelset rotation angle (worst point by default).
- plot_spectra: one-sided amplitude spectra of the contact force and the material-point stress,
  with resonance frequencies marked by labelled vertical lines.

Long histories are drawn through their min/max envelope (``envelope``): the samples are cut into
at most ENVELOPE_BUCKETS consecutive buckets and each bucket is drawn as its minimum and its
maximum in time order, so every extreme of the signal stays on the picture (a figure 9 in wide at
120 dpi has ~1000 pixel columns; 2000 buckets put two or more per column), and the spectra are
drawn up to their x-limit only. This changes what Agg has to rasterise, not the picture.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from app.post import dynamic_factors as dfm  # noqa: E402
from app.post import stresses as stm  # noqa: E402


#: a history longer than twice this is drawn as the min/max of this many buckets (see module doc)
ENVELOPE_BUCKETS = 2000


def envelope(x, y, buckets: int = ENVELOPE_BUCKETS):
    """(x, y) to draw: unchanged when len(y) <= 2 buckets, else for each of ``buckets`` runs of
    consecutive samples its minimum and its maximum, in the order they occur (x of the sample
    each came from)."""
    x, y = np.asarray(x), np.asarray(y)
    n = y.size
    if n <= 2 * buckets:
        return x, y
    edges = np.linspace(0, n, buckets + 1).astype(int)
    lo = np.minimum.reduceat(y, edges[:-1])
    hi = np.maximum.reduceat(y, edges[:-1])
    # positions of the extremes inside each bucket (argmin/argmax per segment)
    seg = np.repeat(np.arange(buckets), np.diff(edges))
    i_lo = _segment_arg(y, seg, lo, edges)
    i_hi = _segment_arg(y, seg, hi, edges)
    first = np.minimum(i_lo, i_hi)
    second = np.maximum(i_lo, i_hi)
    idx = np.column_stack([first, second]).ravel()
    return x[idx], y[idx]


def _segment_arg(y, seg, target, edges):
    """Index of the first sample of each bucket equal to the bucket's target value."""
    hit = np.flatnonzero(y == target[seg])
    first = np.full(target.size, -1)
    # the first hit of each bucket: hits are sorted, so the first occurrence per bucket wins
    b = seg[hit]
    keep = np.concatenate([[True], b[1:] != b[:-1]])
    first[b[keep]] = hit[keep]
    return np.where(first >= 0, first, edges[:-1])


def save_figure(fig, path, dpi: int = 120) -> Path:
    """Write a figure (format by extension), close it, return the path: the one saver of the
    project's plots (post, fatigue)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_force_vs_distance(result, path, wheels=None, title: str | None = None) -> Path:
    """The contact force per wheel against travelled distance with the irregularity; with
    tangential contact (the result holds creep-force histories) a second panel below shows the
    lateral and longitudinal creep forces per wheel (contact frame, on the wheel)."""
    res = result
    names = list(res.wheel_names) if wheels is None else list(wheels)
    creep = getattr(res, "lateral_force_n", None) is not None
    if creep:
        fig, (ax, axc) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, height_ratios=(2, 1))
    else:
        fig, ax = plt.subplots(figsize=(9, 4.5))
    x = res.travelled_distance_m
    for name in names:
        i = res.wheel_names.index(name)
        ax.plot(*envelope(x, res.contact_force_n[:, i] / 1e3), lw=0.8, label=f"Q {name}")
    ax.axhline(float(np.mean(res.q_static_n)) / 1e3, color="k", lw=0.6, ls=":", label="static")
    if creep:
        for name in names:
            i = res.wheel_names.index(name)
            axc.plot(*envelope(x, res.lateral_force_n[:, i] / 1e3), lw=0.8, label=f"F_y {name}")
            axc.plot(*envelope(x, res.longitudinal_force_n[:, i] / 1e3), lw=0.8, label=f"F_x {name}")
        axc.set_ylabel("creep force (kN)")
        axc.set_xlabel("travelled distance (m)")
        axc.legend(loc="upper right", fontsize=8, ncol=2)
        axc.grid(alpha=0.3)
    else:
        ax.set_xlabel("travelled distance (m)")
    ax.set_ylabel("normal contact force (kN)" if creep else "vertical contact force (kN)")
    ax2 = ax.twinx()
    i0 = res.wheel_names.index(names[0])
    ax2.plot(*envelope(x, res.irregularity_m[:, i0] * 1e6), color="0.5", lw=0.6, alpha=0.7, label=f"irregularity {names[0]}")
    ax2.set_ylabel("irregularity r (um)")
    rmax = float(np.max(np.abs(res.irregularity_m[:, i0]))) * 1e6
    if rmax > 0:  # put the irregularity in the lower part of the axis, scaled to +-rmax
        ax2.set_ylim(-rmax, 3 * rmax)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper right", fontsize=8)
    ax.set_title(title or f"contact force, {res.speed_m_per_s * 3.6:.0f} km/h, {res.excitation_type}")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_stress_vs_angle(result, path, theta0_rad: float | None = None, title: str | None = None) -> Path:
    res = result
    if res.section_stress_pa is None:
        raise ValueError("the result holds no section stresses")
    t = res.time_s[res.analysis_mask()]
    mp = res.material_point(theta0_rad)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ang = np.degrees(res.omega_rad_per_s * t)
    ax.plot(*envelope(ang, mp.stress_pa / 1e6), lw=0.8, label=f"material point theta0 = {np.degrees(mp.theta0_rad):.1f} deg")
    if res.sigma_static_pa is not None:
        ss = stm.static_reference_stress(res.sigma_static_pa, res.section_angles_rad) / 1e6
        ax.axhline(ss, color="k", ls=":", lw=0.7, label=f"static +-{ss:.1f} MPa")
        ax.axhline(-ss, color="k", ls=":", lw=0.7)
        ax.axhline(1.25 * ss, color="r", ls="--", lw=0.7, label="EN 13103 x1.25")
        ax.axhline(-1.25 * ss, color="r", ls="--", lw=0.7)
    ax.set_xlabel("wheelset rotation angle (deg)")
    ax.set_ylabel("axial stress sigma_yy (MPa)")
    ax.set_title(title or f"axle stress at {res.section_name or 'section'}")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_spectra(result, path, resonances_hz: dict | None = None, f_max_hz: float | None = 3000.0) -> Path:
    res = result
    if resonances_hz is None:
        resonances_hz = res.metadata.get("resonances_hz", {}) or {}
    m = res.analysis_mask()
    t = res.time_s[m]
    dt = float(np.mean(np.diff(t)))
    has_stress = res.section_stress_pa is not None
    fig, axes = plt.subplots(2 if has_stress else 1, 1, figsize=(9, 6.5 if has_stress else 4), squeeze=False)
    ax = axes[0, 0]
    def shown(f, A):  # the bins inside the x-limit (and the next one, so the line reaches it)
        if not f_max_hz:
            return envelope(f, A)
        k = min(int(np.searchsorted(f, f_max_hz)) + 2, f.size)
        return envelope(f[:k], A[:k])

    for i, name in enumerate(res.wheel_names):
        f, A = dfm.amplitude_spectrum(res.contact_force_n[m, i], dt)
        ax.semilogy(*shown(f, np.maximum(A, 1e-3)), lw=0.7, label=f"Q {name}")
    ax.set_ylabel("force amplitude (N)")
    if has_stress:
        mp = res.reported_material_point()
        f, A = dfm.amplitude_spectrum(mp.stress_pa, dt)
        label = "worst material point" if res.material_point_angle_rad is None else \
            f"material point theta0 = {np.degrees(mp.theta0_rad):.1f} deg"
        axes[1, 0].semilogy(*shown(f, np.maximum(A / 1e6, 1e-9)), lw=0.7, color="C3", label=label)
        axes[1, 0].set_ylabel("stress amplitude (MPa)")
    for a in axes[:, 0]:
        for label, fr in resonances_hz.items():
            a.axvline(float(fr), color="0.4", ls="--", lw=0.6)
            a.text(float(fr), 1.0, f" {label}", rotation=90, va="top", ha="left", fontsize=7,
                   transform=a.get_xaxis_transform())
        if f_max_hz:
            a.set_xlim(0, f_max_hz)
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("frequency (Hz)")
    return save_figure(fig, path)
