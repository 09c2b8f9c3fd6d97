"""Stress post-processing and dynamic factors vs analytic signals."""

import numpy as np
import pytest

from app.post.dynamic_factors import (EN13103_DYNAMIC_FACTOR, SignalError, amplitude_spectrum, excitation_amplitude,
                                 force_factor, loss_of_contact, peak_to_peak, stress_factor)
from app.post.stresses import (StressInputError, chosen_material_point, material_point_history,
                          static_reference_stress, worst_material_point)

OMEGA = (300 / 3.6) / 0.46  # rad/s at 300 km/h


def _field(t, th):
    """An analytic section field: axial part, rotating-bending parts (m = 1, vertical and lateral
    moments varying in time) and a harmonic m = 3 term, at angles th (broadcast with t)."""
    s0 = 2e6 + 1e5 * np.sin(2 * np.pi * 40 * t)
    sc = -38.9e6 * (1 + 0.2 * np.sin(2 * np.pi * 113 * t))  # vertical bending: sigma ~ -z
    ss = 3e6 * np.cos(2 * np.pi * 17 * t)
    return s0 + sc * np.cos(th) + ss * np.sin(th) + 4e5 * np.cos(3 * th + 0.3)


def test_material_point_history_exact_for_band_limited_field():
    t = np.linspace(0, 0.2, 4001)
    n = 12
    th = 0.1 + np.arange(n) * 2 * np.pi / n
    perm = np.random.default_rng(0).permutation(n)  # order of the points must not matter
    S = _field(t[:, None], th[None, :])[:, perm]
    for th0 in (0.0, 1.234, -2.0):
        h = material_point_history(S, th[perm], t, OMEGA, th0)
        ref = _field(t, th0 + OMEGA * t)
        # harmonics m <= 3 < n/2 are reproduced exactly by trigonometric interpolation:
        # round-off only, tolerance 1e-9 of the field scale
        assert np.max(np.abs(h - ref)) < 1e-9 * 40e6
    # vector of initial angles
    H = material_point_history(S, th[perm], t, OMEGA, np.array([0.0, 1.234]))
    assert H.shape == (t.size, 2)


def test_interpolation_error_for_unresolved_harmonic_is_visible():
    # an m = 7 term on 12 points aliases: the interpolation is exact only below n/2 (documented)
    t = np.array([0.0, 0.001])
    th = np.arange(12) * 2 * np.pi / 12
    S = np.cos(7 * th)[None, :].repeat(2, axis=0)
    h = material_point_history(S, th, t, 0.0, 0.1)
    assert abs(h[0] - np.cos(0.7)) > 0.1


def test_worst_point_vs_brute_force_and_static_reference():
    t = np.linspace(0, 0.1, 3001)
    n = 16
    th = np.arange(n) * 2 * np.pi / n
    S = _field(t[:, None], th[None, :])
    w = worst_material_point(S, th, t, OMEGA, criterion="max_abs")
    # brute force with the analytic field on a 3600-point grid of initial angles
    grid = np.arange(3600) * 2 * np.pi / 3600
    Fg = _field(t[:, None], grid[None, :] + OMEGA * t[:, None])
    vals = np.max(np.abs(Fg), axis=0)
    # candidates every 0.5 deg: the sup is missed by at most ~ sigma (1 - cos 0.25 deg) ~ 1e-5
    # relative, plus time sampling common to both: tolerance 1e-4 relative
    assert w.max_abs_pa == pytest.approx(vals.max(), rel=1e-4)
    assert w.max_abs_pa <= vals.max() * (1 + 1e-9) + 1.0
    wr = worst_material_point(S, th, t, OMEGA, criterion="range")
    vr = np.ptp(Fg, axis=0)
    assert wr.range_pa == pytest.approx(vr.max(), rel=1e-4)
    c = chosen_material_point(S, th, t, OMEGA, 0.5)
    assert np.allclose(c.stress_pa, _field(t, 0.5 + OMEGA * t), atol=1e-3)
    # static field: axial 5 MPa + bending 38.9 MPa at an offset angle: sigma_s,max = 43.9 MPa,
    # sampling error (pi/3600)^2/2 ~ 4e-7 relative: tolerance 1e-6
    stat = 5e6 + 38.9e6 * np.cos(th - 0.4)
    assert static_reference_stress(stat, th) == pytest.approx(43.9e6, rel=1e-6)


def test_stress_input_errors():
    th = np.array([0.0, 1.0, 2.0, 4.0])
    with pytest.raises(StressInputError, match="equally spaced"):
        material_point_history(np.zeros((3, 4)), th, np.arange(3.0), 1.0, 0.0)
    with pytest.raises(StressInputError, match="NaN"):
        material_point_history(np.full((3, 4), np.nan), np.arange(4) * np.pi / 2, np.arange(3.0), 1.0, 0.0)
    with pytest.raises(StressInputError, match="n_points"):
        material_point_history(np.zeros((3, 5)), np.arange(4) * np.pi / 2, np.arange(3.0), 1.0, 0.0)


# --- dynamic factors and spectra -------------------------------------------------------------
def test_factors_and_en13103_flag():
    t = np.linspace(0, 1, 1001)
    F = np.column_stack([60e3 + 20e3 * np.sin(2 * np.pi * 5 * t), 60e3 + 5e3 * np.sin(2 * np.pi * 5 * t)])
    per, overall = force_factor(F, [60e3, 60e3])
    # max of the sampled sine (t = 0.05 is a sample): 80 kN / 60 kN exactly
    assert per[0].value == pytest.approx(80 / 60, rel=1e-12) and per[0].exceeds_en13103
    assert per[1].value == pytest.approx(65 / 60, rel=1e-12) and not per[1].exceeds_en13103
    assert overall is per[0]
    k = stress_factor(-45e6 * np.cos(2 * np.pi * t), 40e6)
    assert k.value == pytest.approx(45 / 40, rel=1e-12) and not k.exceeds_en13103
    assert EN13103_DYNAMIC_FACTOR == 1.25
    assert peak_to_peak(F[:, 0]) == pytest.approx(40e3, rel=1e-12)
    with pytest.raises(SignalError, match="q_static_n"):
        force_factor(F, [0.0, 60e3])
    with pytest.raises(SignalError, match="NaN"):
        force_factor(np.full((3, 2), np.nan), 60e3)


def test_amplitude_spectrum_of_sinusoid():
    dt, n = 1e-4, 10000
    t = np.arange(n) * dt
    f0 = 37 / (n * dt)  # on a bin
    x = 7.0 + 3.0 * np.cos(2 * np.pi * f0 * t + 0.4)
    for win in ("hann", "boxcar"):
        f, A = amplitude_spectrum(x, dt, window=win)
        k = int(np.argmax(A))
        # on-bin sinusoid: coherent-gain-corrected peak equals the amplitude to round-off
        assert f[k] == pytest.approx(f0, rel=1e-12)
        assert A[k] == pytest.approx(3.0, rel=1e-10)
    f, A = amplitude_spectrum(x, dt, remove_mean=False, window="boxcar")
    assert A[0] == pytest.approx(7.0, rel=1e-10)  # DC not doubled
    # half a bin off: Hann scalloping loss 2/pi * 1/(1 - 1/4) ... = 0.8488 (-1.42 dB) for large N
    x2 = 3.0 * np.cos(2 * np.pi * (f0 + 0.5 / (n * dt)) * t)
    f, A = amplitude_spectrum(x2, dt)
    assert A.max() / 3.0 == pytest.approx(8 / (3 * np.pi), rel=2e-3)


def test_excitation_amplitude_least_squares():
    dt = 2e-5
    t = np.arange(0, 0.3, dt)
    f = 1388.9
    x = 60e3 + 2e3 * np.cos(2 * np.pi * f * t + 0.7) + 500 * np.cos(2 * np.pi * 2 * f * t)
    amp, ph, mean, nper = excitation_amplitude(x, t, f, return_fit=True)
    # harmonics of f are orthogonal over (nearly) whole periods: error from the fraction of a
    # sample period at the window start only, ~1e-5 relative; tolerance 1e-4
    assert amp == pytest.approx(2e3, rel=1e-4)
    assert ph == pytest.approx(0.7, abs=1e-4)
    # the mean picks up ~(harmonic amplitude) x (sample fraction / samples in window) ~ 1e-8
    assert mean == pytest.approx(60e3, rel=1e-6)
    # an incommensurate component A2 at 1.37 f leaks in at most ~ A2 / (pi dF T):
    # 300 / (pi * 0.37 * f * 0.3) = 6e-4 of its own amplitude -> absolute 0.2 N; tolerance 1 N
    x3 = x + 300 * np.sin(2 * np.pi * 1.37 * f * t)
    assert excitation_amplitude(x3, t, f) == pytest.approx(2e3, abs=1.0)
    with pytest.raises(SignalError, match="shorter than one period"):
        excitation_amplitude(x[:10], t[:10], f)


def test_loss_of_contact_duration():
    dt = 1e-5
    t = np.arange(0, 0.1, dt)
    f = 50.0
    F = np.maximum(0.0, 60e3 * (1 + 1.5 * np.cos(2 * np.pi * f * t)))
    loc = loss_of_contact(F, t)
    n_per = 5
    exact = n_per * (2 * np.pi - 2 * np.arccos(-2 / 3)) / (2 * np.pi * f)
    assert loc.occurred and loc.n_events == n_per
    # midpoint rule on samples: error <= one sample per interval edge: tolerance 2 dt per event
    assert abs(loc.duration_s - exact) <= 2 * dt * n_per
    assert all(np.all(F[(t >= a) & (t <= b)] == 0.0) for a, b in loc.intervals)
    none = loss_of_contact(F + 1e5, t)
    assert not none.occurred and none.duration_s == 0.0


# --- sub-sample peak estimate (app.post.peaks) ------------------------------------------------
def _sum_of_sinusoids_cases(n_cases=60, seed=3):
    """Random-phase sums of three sinusoids (1389, 2700, 400 Hz: the corrugation response, a
    wheelset mode, a slow component) whose global maximum lies inside [0.5, 4.5] ms of a 5 ms
    record, with the analytic maximum found by Newton on x'(t) = 0 from a fine grid."""
    F = np.array([1389.0, 2700.0, 400.0])
    A = np.array([1.0, 0.3, 0.2])
    w = 2 * np.pi * F
    rng = np.random.default_rng(seed)
    out = []
    tt = np.linspace(0.0, 5e-3, 20001)
    while len(out) < n_cases:
        ph = rng.uniform(0, 2 * np.pi, 3)
        y = (A * np.cos(np.outer(tt, w) + ph)).sum(axis=1)
        i = int(np.argmax(y))
        if not 0.5e-3 < tt[i] < 4.5e-3:
            continue
        t = tt[i]
        for _ in range(30):  # Newton on x' = 0: quadratic convergence to round-off
            d1 = -(A * w * np.sin(w * t + ph)).sum()
            d2 = -(A * w ** 2 * np.cos(w * t + ph)).sum()
            t -= d1 / d2
        out.append((ph, float((A * np.cos(w * t + ph)).sum()), w, A))
    return out


def test_sampled_maximum_converges_at_fourth_order_on_sums_of_sinusoids():
    from app.post.peaks import sampled_maximum

    cases = _sum_of_sinusoids_cases()
    rng = np.random.default_rng(4)
    hs = [4e-5, 2e-5, 1e-5, 5e-6]
    err_est, err_sample = [], []
    for h in hs:
        e1 = e0 = 0.0
        for ph, true, w, A in cases:
            t = np.arange(rng.uniform(0, h), 5e-3, h)
            x = (A * np.cos(np.outer(t, w) + ph)).sum(axis=1)
            e1 = max(e1, abs(sampled_maximum(x) - true))
            e0 = max(e0, true - x.max())
        err_est.append(e1)
        err_sample.append(e0)
    rate = np.log2(np.array(err_est[:-1]) / np.array(err_est[1:]))
    rate0 = np.log2(np.array(err_sample[:-1]) / np.array(err_sample[1:]))
    # cubic interpolation: error C h^4 (rate 4; measured 3.9-4.0 here); the sample maximum: h^2.
    # The worst case over random phases fluctuates with the sample offsets, so the rate is
    # checked to +-0.5 and the size against the sample maximum's (x 1/20 from h = 2e-5 s on)
    assert np.all(rate > 3.5), rate
    assert np.all(np.abs(rate0 - 2) < 0.5), rate0
    assert all(e < s / 20 for e, s in zip(err_est[1:], err_sample[1:]))
    # never below the samples, and exact for a parabola (a cubic reproduces it)
    x = 1.0 - (np.arange(20) * 0.1 - 0.93) ** 2
    assert sampled_maximum(x) == pytest.approx(1.0, abs=1e-14)
    assert sampled_maximum(x) >= x.max()


def test_sampled_maximum_edge_cases():
    from app.post.peaks import sampled_maximum, sampled_maximum_abs

    assert sampled_maximum([1.0, 2.0, 3.0]) == 3.0  # too short: the sample maximum
    assert sampled_maximum(np.arange(10.0)) == 9.0  # maximum at the end: not extrapolated
    assert sampled_maximum(np.zeros(10)) == 0.0  # flat: no peak to refine
    # minimum at a sample: max |x| = 1 at the centre; the one-sided cubic is off by at most its
    # interpolation error max|x^(4)| h^4 / 24 * max|s (s^2 - 1)(s - 2)| ~ 2.6e-7 at h = 0.05
    x = -np.cos(np.linspace(-1, 1, 41))
    assert sampled_maximum_abs(x) == pytest.approx(1.0, abs=1e-6)
