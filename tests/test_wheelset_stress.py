"""Axle stresses of the default wheelset (verification ladder rung 4): static rotating-bending
stress against beam theory, the modal static stress against the full FE static solution, and
properties of the stress modes."""
import math

import numpy as np
import pytest

from fe_import.geometry import WheelsetGeometry
from tests.wheelset_support import default_model_and_ops

G_ACC = 9.81


@pytest.fixture(scope="module")
def built():
    return default_model_and_ops()


def _beam_moment(g, y_s, axle_load_n=120e3):
    """Bending moment (N m) at section y_s from the statics of the free body y > y_s: contact
    reaction Q = axle load / 2 up at y = s, journal force P = (axle load - m g) / 2 down at y = b,
    and the weight of every block (or block part) beyond the section at its centroid."""
    mats = g.materials()
    m_tot = 0.0
    mom_w = 0.0  # sum m_i g (y_i - y_s) over the part beyond the section
    for b in g.blocks():
        mb = mats[b.material].density_kg_m3 * math.pi * (b.r1 ** 2 - b.r0 ** 2) * (b.y1 - b.y0)
        m_tot += mb
        y0, y1 = max(b.y0, y_s), b.y1
        if y1 > y0:
            frac = (y1 - y0) / (b.y1 - b.y0)
            mom_w += mb * frac * G_ACC * (0.5 * (y0 + y1) - y_s)
    Q = axle_load_n / 2
    P = (axle_load_n - m_tot * G_ACC) / 2
    return Q * (g.contact_y_m - y_s) - P * (g.journal_centre_y_m - y_s) - mom_w


def test_static_stress_against_beam_theory(built):
    model, _ = built
    g = WheelsetGeometry()
    sec = model.sections[0]
    assert sec.y_m == 0.215 and sec.radius_m == pytest.approx(g.body_diameter_m / 2)
    M = _beam_moment(g, sec.y_m)
    sigma_beam = 32 * abs(M) / (math.pi * g.body_diameter_m ** 3)
    fe = model.metadata["static_stress"][sec.name]["full_fe_amplitude_mpa"] * 1e6
    # 3 %: beam theory ignores the shear-lag/Saint-Venant effect of the seat shoulders 0.115 m
    # (0.8 d) away and the 3-D load introduction; the issue sets 3 %
    assert fe == pytest.approx(sigma_beam, rel=0.03)
    # the reference data's hand figure for 1371 kg is 38.9 MPa (78 MPa peak-to-peak)
    assert 36.0 < fe / 1e6 < 42.0


def test_modal_static_stress_matches_full_fe(built):
    model, _ = built
    s = model.metadata["static_stress"][model.sections[0].name]
    # DESIGN 2.6: free-free modes must reach the full static solution within ~1 %, otherwise
    # attachment modes are required (the model carries none: static_correction == 0)
    assert s["modal_amplitude_mpa"] == pytest.approx(s["full_fe_amplitude_mpa"], rel=0.01)
    assert model.static_correction == 0
    # the static loads are self-equilibrated: no rigid-body resultant (N, relative to 60 kN)
    assert model.metadata["static_rigid_resultant_max"] < 1e-6 * 60e3


def test_static_stress_is_rotating_bending(built):
    """Stress of the static loads around the section ~ cos(theta): extreme at top/bottom."""
    from fe_import import stress as st

    model, ms = built
    ops = ms.ops
    loads = st.StaticLoads(mass_kg=model.mass_kg)
    sol, _ = st.static_solution(ops, loads, 3)
    sec = model.sections[0]
    s = st.static_section_stress(ops, sol, sec.y_m, sec.radius_m, 72)
    amp = st.rotating_bending_amplitude(s)
    # n >= 2 and n = 0 parts vanish far from the loads: the field is amp * cos(theta) (sign of
    # the sagging moment) to 1e-4 of the amplitude
    np.testing.assert_allclose(np.abs(s), amp * np.abs(np.cos(sec.angles_rad)), atol=1e-4 * amp)


def test_stress_modes_of_rigid_modes_vanish_and_pairs_rotate(built):
    model, _ = built
    S = model.sections[0].stress_modes_pa
    flex_scale = np.abs(S[:, model.n_rigid:]).max()
    # rigid motions are strain-free; the Q2 field represents them exactly: 1e-9 of flexible
    assert np.abs(S[:, :model.n_rigid]).max() < 1e-9 * flex_scale
    # a cos/sin pair of harmonic n: S_s(theta) = S_c(theta - pi/(2n)) (one point = 5 deg shift)
    i = int(np.flatnonzero(model.nodal_diameters == 1)[-2])
    j = int(model.partner[i])
    c, s = (i, j) if model.harmonic_class[i] == 0 else (j, i)
    shift = 72 // 4  # pi / 2 for n = 1
    np.testing.assert_allclose(S[:, s], np.roll(S[:, c], shift), atol=1e-9 * np.abs(S[:, c]).max())
