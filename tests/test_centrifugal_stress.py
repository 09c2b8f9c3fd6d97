"""Centrifugal mean stress at the analysed axle section (issue 8, item 3).

The modal model's own static response to the centrifugal load, sum_i S_i c_i / omega_i^2 over
the kept modes, converges badly (-1.79 MPa with 101 modes, -1.76 MPa with 201 at 300 km/h,
against -0.157 MPa in full FE). The static correction (``centrifugal_residual_stress_per_omega2``)
adds the truncated modes' quasi-static part. References:

- closed form: a free, long rotating solid cylinder (radius b, zero axial resultant, away from
  its ends; Timoshenko & Goodier, Theory of Elasticity, rotating long cylinder):
  sigma_yy(r) = nu rho Omega^2 (b^2 - 2 r^2) / (4 (1 - nu)); at the surface
  -nu rho Omega^2 b^2 / (4 (1 - nu)). A thin disc (plane stress) would give sigma_yy = 0: the
  axle body is a solid shaft, so the long-cylinder (generalised plane strain) solution is the one
  that applies at a section away from its shoulders;
- full FE: the harmonic FE n = 0 static solution of the whole wheelset at Omega
  (``fe_import.stress.centrifugal_full_fe``).
"""
from __future__ import annotations

import numpy as np
import pytest
from skfem import MeshQuad1

from fe_import.harmonic import assemble_harmonic_operators, point_evaluator
from fe_import.meridian import STEEL, MeridianMesh
from fe_import.stress import centrifugal_full_fe, centrifugal_modal, section_lame
from tests.wheelset_support import default_model_and_ops

E, NU, RHO = STEEL.youngs_modulus_pa, STEEL.poisson_ratio, STEEL.density_kg_m3
OMEGA_300 = 300.0 / 3.6 / 0.46  # rad/s, 300 km/h on R0 = 0.46 m


def long_cylinder_surface_per_omega2(b_m):
    """sigma_yy / Omega^2 (Pa s^2) at the surface of a free long rotating solid cylinder."""
    return -NU * RHO * b_m ** 2 / (4 * (1 - NU))


def _cylinder_sigma(nr, ny, b=0.0735, length=1.0):
    m = MeshQuad1.init_tensor(np.linspace(0, b, nr + 1), np.linspace(-length / 2, length / 2, ny + 1))
    ops = assemble_harmonic_operators(MeridianMesh(mesh=m, material_index=np.zeros(m.t.shape[1], dtype=int),
                                                   materials=(STEEL,)))
    ev = point_evaluator(ops, b, 0.0)
    lam, mu = section_lame(ops, ev.element)
    return float(ev.sigma_yy(ops.U0, 0, lam, mu)), ops


def test_fe_centrifugal_field_of_a_long_cylinder_converges_to_the_closed_form():
    """Plain steel cylinder b = 73.5 mm (the axle body radius), L = 1 m (L / b = 13.6): at
    mid-length the end disturbance has decayed by exp(-2.7 x 6.8) ~ 1e-8 (Saint-Venant decay of a
    solid cylinder's first end mode), so the closed form is exact there."""
    b = 0.0735
    ref = long_cylinder_surface_per_omega2(b)
    s = [_cylinder_sigma(nr, 10 * nr, b)[0] for nr in (2, 4, 8)]
    err = [abs(v / ref - 1) for v in s]
    # quadratic elements: the stress (a derivative) converges like h^2; observed rate within
    # 1.7 ... 2.3 of the theoretical 2 (asymptotic range reached from 4 elements over the radius)
    rates = [np.log2(err[i] / err[i + 1]) for i in range(2)]
    assert all(1.7 < r < 2.3 for r in rates), rates
    assert err[-1] < 0.01  # 8 elements over the radius: 0.4 % observed, 1 % allowed (h^2 estimate)
    # Richardson extrapolation with the observed order 2 removes the leading error: 0.01 % observed;
    # 0.1 % allows the next (h^3) term
    assert s[2] + (s[2] - s[1]) / 3 == pytest.approx(ref, rel=1e-3)
    # the spin-softened solution at 300 km/h differs from Omega^2 x the linear one only at O((Omega/omega)^2)
    # with omega the lowest n = 0 mode of the cylinder (~2.5 kHz): ~1e-4 relative
    _, ops = _cylinder_sigma(4, 40, b)
    lin = OMEGA_300 ** 2 * _cylinder_sigma(4, 40, b)[0]
    assert centrifugal_full_fe(ops, OMEGA_300, 0.0, b) == pytest.approx(lin, rel=1e-3)


@pytest.fixture(scope="module")
def built():
    return default_model_and_ops()


def _lowest_flexible_n0_rad_per_s(model):
    nd = np.asarray(model.nodal_diameters)
    sel = (nd == 0) & (np.arange(model.n_modes) >= model.n_rigid)
    return float(np.sqrt(model.omega_squared[sel].min()))


def test_static_correction_reproduces_full_fe_at_300_kmh(built):
    model, ms = built
    sec = model.sections[0]
    full = centrifugal_full_fe(ms.ops, OMEGA_300, sec.y_m, sec.radius_m)
    # the Omega > 0 check recorded by the build is this comparison
    chk = model.metadata["static_stress"][sec.name]
    assert chk["centrifugal_full_fe_mpa"] * 1e6 == pytest.approx(full, rel=1e-12)
    # full FE -0.157 MPa; the closed form of the free long cylinder -0.149 MPa. 10 %: the section
    # lies only 1.6 body radii from the disc-seat shoulders (0.19 m seats carrying the disc hubs),
    # where a shoulder's disturbance has decayed to exp(-2.7 x 1.6) ~ 1 % of its own size, which
    # is several times the centrifugal stress itself; the closed form is an estimate here, the
    # plain-cylinder test above is the tight check of the FE field
    cf = OMEGA_300 ** 2 * long_cylinder_surface_per_omega2(sec.radius_m)
    assert full == pytest.approx(cf, rel=0.10)
    w0 = _lowest_flexible_n0_rad_per_s(model)
    for n_keep in (50, model.n_modes):
        from app.coupled.simulation import modes_with_whole_pairs

        sub = model.subset(range(modes_with_whole_pairs(model, n_keep)))
        raw = float(np.mean(centrifugal_modal(sub, OMEGA_300, corrected=False)))
        corr = centrifugal_modal(sub, OMEGA_300)
        assert np.ptp(corr) < 1e-9 * abs(full)  # axisymmetric: the same at every angle
        # the uncorrected modal value does not converge: -0.65 MPa with 50 modes, -1.79 MPa with
        # 100 (the defect the correction removes)
        assert abs(raw - full) > 2 * abs(full)
        # with the correction the error is only the kept modes' own spin softening/stiffening,
        # O((Omega / omega_0)^2) of their uncorrected response, omega_0 the lowest flexible
        # n = 0 mode (the truncated modes are stiffer): this bound, computed from the model
        tol = (OMEGA_300 / w0) ** 2 * (abs(raw) + abs(full))
        assert abs(float(corr[0]) - full) <= tol, (n_keep, corr[0], full, tol)


def test_residual_follows_subset_and_rigid_and_survives_save(built, tmp_path):
    from fe_import.modal_model import WheelsetModalModel

    model, _ = built
    sec = model.sections[0]
    full = np.asarray(sec.centrifugal_stress_per_omega2_pa)
    rig = model.rigid()
    # no flexible mode kept: the residual is the whole full-FE field (rigid modes carry no stress)
    assert np.array_equal(rig.centrifugal_residual_stress_per_omega2(), full)
    # keeping every mode: residual + kept quasi-static response = full field (definition, round-off)
    flex = np.arange(model.n_modes) >= model.n_rigid
    kept = np.asarray(sec.stress_modes_pa)[:, flex] @ (model.centrifugal_force_per_omega2[flex]
                                                       / model.omega_squared[flex])
    np.testing.assert_allclose(model.centrifugal_residual_stress_per_omega2() + kept, full,
                               rtol=0, atol=1e-9 * np.abs(kept).max())
    model.save(tmp_path / "m.npz")
    back = WheelsetModalModel.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.sections[0].centrifugal_stress_per_omega2_pa, full)
    np.testing.assert_array_equal(back.subset(range(40)).centrifugal_residual_stress_per_omega2(),
                                  model.subset(range(40)).centrifugal_residual_stress_per_omega2())


@pytest.mark.parametrize("wheelset", ["rigid", "flexible"])
def test_run_stress_includes_the_correction(built, wheelset):
    """A short smooth-track run: the recovered section stress (static and history) carries
    Omega^2 x the static correction. Rigid wheelset: the whole centrifugal field is the
    correction, so the static section stress is the full-FE value at every point."""
    from app.config.case import case_from_dict
    from app.coupled.simulation import Simulation
    from app.post.results import summarise
    from app.track.model import TrackParameters, build_track

    model, _ = built
    case = case_from_dict({"speed_kmh": 300.0, "wheelset": {"model": wheelset, "n_modes": 100},
                           "excitation": {"type": "none"}, "run": {"run_in_m": 0.05, "length_m": 0.05},
                           "outputs": {"plots": False, "save_modal_coordinates": True}})
    from app.contact.tangential import track_parameters_for

    track = build_track(track_parameters_for(TrackParameters(), case.tangential))  # the case's rail directions
    res = Simulation(case, wheelset_model=model, track_models=[track]).run()
    sec = model.sections[0]
    kept = model.rigid() if wheelset == "rigid" else model
    corr = OMEGA_300 ** 2 * kept.centrifugal_residual_stress_per_omega2()
    assert res.metadata["centrifugal_correction_mpa"] == pytest.approx(float(np.mean(corr)) / 1e6, rel=1e-12)
    assert summarise(res)["centrifugal_correction_mpa"] == res.metadata["centrifugal_correction_mpa"]
    if wheelset == "rigid":
        full = OMEGA_300 ** 2 * float(sec.centrifugal_stress_per_omega2_pa[0])
        # a rigid run's axle stress is the quasi-static beam statics A(t) cos(theta)
        # (app.post.quasi_static) plus this correction: the remainder is the full centrifugal
        # field exactly (the same arrays added; 1 Pa allowed for the sum's round-off at 39 MPa)
        cos = np.cos(res.section_angles_rad)
        np.testing.assert_allclose(res.sigma_static_pa - res.quasi_static_static_amplitude_pa * cos, full,
                                   rtol=0, atol=1.0)
        np.testing.assert_allclose(res.section_stress_pa - np.outer(res.quasi_static_stress_amplitude_pa, cos),
                                   full, rtol=0, atol=1.0)
    else:
        # the correction is the +1.63 MPa the kept modes miss; the mean over the points (the n = 0
        # part, where the bending of the axle load cancels) moves by exactly that
        assert float(np.mean(corr)) / 1e6 == pytest.approx(1.63, abs=0.05)
        S = np.asarray(sec.stress_modes_pa)
        np.testing.assert_allclose(res.section_stress_pa - res.modal_coordinates @ S.T, np.tile(corr, (res.time_s.size, 1)),
                                   rtol=0, atol=1e-9 * np.abs(res.section_stress_pa).max())
