"""Quasi-static axle stress (app.post.quasi_static), the design calculation's beam statics:

* the static moment equals an independent statics of the block model (weights at the part
  centroids, written in tests/test_wheelset_stress.py) to round-off, and the full FE static
  stress of the wheelset within the 3 % that beam theory supports there;
* dynamic equilibrium: for any instantaneous contact and journal forces, the moment from the
  outboard free body equals the one from the inboard free body (numerical quadrature written
  here), which checks the rigid-body vertical and roll accelerations;
* a rigid wheelset run reports a real axle stress (no ratio of round-off), and a flexible run
  reports k_sigma,quasi-static beside its dynamic k_sigma.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from app.post import quasi_static as qsm
from fe_import.geometry import WheelsetGeometry

G = 9.81


def _statics(g, y_s=0.215, mass=None, ixx=800.0):
    part = qsm.outboard_part(g, y_s)
    mass = mass if mass is not None else qsm.outboard_part(g, 0.0).mass_kg * 2
    return qsm.BeamStatics(part=part, mass_kg=mass, roll_inertia_kg_m2=ixx, contact_y_m=g.contact_y_m,
                           journal_y_m=g.journal_centre_y_m, section_radius_m=g.axle_radius_at(y_s),
                           gravity_m_per_s2=G)


def test_static_moment_equals_independent_block_statics_and_full_fe():
    from tests.test_wheelset_stress import _beam_moment

    g = WheelsetGeometry()
    st = _statics(g)
    m = st.mass_kg
    assert m == pytest.approx(1375.156, abs=0.01)  # the block model's mass (fe_import geometry)
    P0 = 0.5 * (120e3 - m * G)
    M = st.bending_moment_n_m([[60e3, 60e3]], [[P0, P0]])[0]
    # the same statics written independently (part centroids), to round-off of the sums
    assert M == pytest.approx(_beam_moment(g, 0.215), rel=1e-9)
    sigma = abs(st.stress_amplitude_pa(M))
    # the wheelset's full FE static stress amplitude at this section is 39.13 MPa (fe_import,
    # tests/test_wheelset_stress.py); beam theory supports 3 % there (seat shoulders 0.8 d away)
    assert sigma == pytest.approx(39.13e6, rel=0.03)
    # sign: the wheels push up inside the journals, so the top fibre (theta = 0) is in tension
    assert st.stress_amplitude_pa(M) > 0


def _moment_from_inboard(g, y_s, Q, P, accel_plus_g, roll, n=200001):
    """M at y_s from the free body y < y_s (sagging positive: M = sum F (y_s - y) ...), by
    trapezoidal quadrature of the block model's linear density (independent of outboard_part)."""
    mats = g.materials()
    y = np.linspace(-1.1, y_s, n)
    lam = np.zeros_like(y)
    lam_z2 = np.zeros_like(y)
    for b in g.blocks():
        sel = (y >= b.y0) & (y < b.y1)
        rho = mats[b.material].density_kg_m3
        lam[sel] += rho * math.pi * (b.r1 ** 2 - b.r0 ** 2)
        lam_z2[sel] += rho * math.pi * (b.r1 ** 4 - b.r0 ** 4) / 4
    inertia = np.trapezoid(lam * (accel_plus_g + roll * y) * (y_s - y), y)
    # d'Alembert force of the roll on the cross-sections, rho phi'' z along y, at height z
    rotary = roll * np.trapezoid(lam_z2, y)
    s, b_ = g.contact_y_m, g.journal_centre_y_m
    return Q[0] * (y_s + s) - P[0] * (y_s + b_) - inertia + rotary


@pytest.mark.parametrize("Q, P", [((70e3, 50e3), (53e3, 54e3)), ((0.0, 140e3), (53.3e3, 53.3e3)),
                                  ((60e3, 60e3), (53.3e3, 53.3e3))])
def test_dynamic_equilibrium_outboard_equals_inboard_free_body(Q, P):
    """Newton-Euler of the rigid wheelset (vertical and roll) makes the section moment the same
    from either side. Tolerance 2e-4 of the moment scale: the quadrature resolves the block
    edges to the grid spacing (1.3e-5 m) only."""
    g = WheelsetGeometry()
    # the roll inertia must be the block model's own for the two sides to balance
    mats = g.materials()
    ixx = 0.0
    for b in g.blocks():
        lam = mats[b.material].density_kg_m3 * math.pi * (b.r1 ** 2 - b.r0 ** 2)
        ixx += lam * (b.y1 ** 3 - b.y0 ** 3) / 3 + lam * (b.y1 - b.y0) * (b.r1 ** 2 + b.r0 ** 2) / 4
    st = _statics(g, ixx=ixx)
    M_out = st.bending_moment_n_m([Q], [P])[0]
    accel_plus_g = (sum(Q) - sum(P)) / st.mass_kg
    roll = (g.contact_y_m * (Q[1] - Q[0]) - g.journal_centre_y_m * (P[1] - P[0])) / ixx
    M_in = _moment_from_inboard(g, 0.215, Q, P, accel_plus_g, roll)
    scale = max(abs(Q[0]), abs(Q[1])) * 0.5
    assert M_out == pytest.approx(M_in, abs=2e-4 * scale)


def test_journal_forces_from_the_suspension():
    t = np.linspace(0.0, 0.01, 101)
    w = np.column_stack([1e-4 * np.sin(100 * t), np.zeros_like(t)])
    P = qsm.journal_forces_n(w, t, [0.0, 0.0], 5e4, 0.81e6, 30e3)
    exact = 5e4 + 0.81e6 * w[:, 0] + 30e3 * 1e-2 * np.cos(100 * t)
    # central differences of a sine sampled at 1e-4 s: relative rate error (omega h)^2 / 6 = 2e-5
    assert np.allclose(P[1:-1, 0], exact[1:-1], rtol=0, atol=1e-4 * 30e3 * 1e-2) and np.all(P[:, 1] == 5e4)


def test_a_rigid_run_reports_a_real_axle_stress_and_a_flexible_run_its_quasi_static_factor():
    from coupled_support import simulation

    # normal contact: the beam statics take the vertical contact and journal forces (the lateral
    # creep forces' moments are not in app.post.quasi_static)
    common = ["speed_kmh=200", "excitation.type='harmonic'", "excitation.wavelength_m=0.2",
              "excitation.depth_pp_m=2e-5", "run.run_in_m=0.4", "run.length_m=1.2", "outputs.plots=false",
              "contact.tangential='none'"]
    rigid = simulation(common, rigid=True).run().summary()
    # the static reference is the beam-statics stress (about 39 MPa), not round-off of the rigid modes
    assert rigid["sigma_static_mpa"] == pytest.approx(39.13, rel=0.03)
    assert rigid["k_sigma"] == pytest.approx(rigid["k_sigma_quasi_static"], rel=0.01)
    assert rigid["k_sigma"] > 1.0
    flex = simulation(common).run().summary()
    assert flex["sigma_static_quasi_static_mpa"] == pytest.approx(flex["sigma_static_mpa"], rel=0.03)
    assert flex["k_sigma_quasi_static"] > 1.0 and flex["k_sigma"] is not None
    for s in (rigid, flex):
        assert s["sigma_max_median_over_points_mpa"] <= s["sigma_max_p90_over_points_mpa"] <= s["sigma_max_mpa"] + 1e-9
