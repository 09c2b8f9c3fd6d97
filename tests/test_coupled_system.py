"""The coupled system: static equilibrium, the rigid switch, sleeper passing, wheel flat, failures.

Each check is against something the code under test does not produce itself: statics of the
loads (the 120 kN axle load splits equally), the full-FE static stress of fe_import, the
sleeper-passing frequency V / d, the definition of loss of contact (F = 0 exactly).
"""
from __future__ import annotations

import numpy as np
import pytest

from coupled_support import case_track_model, simulation, track_model, wheelset_model


def _static(sim):
    from app.coupled.solver import solve_static

    system = sim.build()
    forces = solve_static(system)
    return system, forces, system.wheel_modal_coordinates()


@pytest.mark.parametrize("rigid", [False, True], ids=["flexible", "rigid"])
def test_static_equilibrium_each_wheel_carries_half_the_axle_load(rigid):
    sim = simulation(["speed_kmh=300", "excitation.type='none'"], rigid=rigid)
    system, forces, qw = _static(sim)
    # statics: 120 kN axle load (wheelset weight included) shared by two identical contacts;
    # the tolerance is 0.2 %, the solver reaches round-off
    assert forces == pytest.approx([60e3, 60e3], rel=2e-3)
    assert forces[0] == pytest.approx(forces[1], rel=1e-9)
    # gravity check: the rigid modal weights reproduce the mass (sum a_k^2 = m for unit
    # translation in mass-normalised modes)
    a = system.operators.vertical_modal_weight
    assert np.sum(a ** 2) == pytest.approx(sim.wheelset.mass_kg, rel=1e-6)


def test_static_stress_equals_the_wheelset_full_fe_static_stress():
    """The coupled static state's rotating-bending amplitude at the section (first circumferential
    harmonic of sigma_yy) against fe_import's full FE static solution under the same loads.
    1 %: the modal truncation of a point-loaded static stress (DESIGN 2.6); measured 0.35 %."""
    sim = simulation(["speed_kmh=1", "excitation.type='none'", "run.run_in_m=0.1", "run.length_m=0.5"])
    system, forces, qw = _static(sim)
    sec = sim.wheelset.sections[0]
    field = np.asarray(sec.stress_modes_pa) @ qw
    c1 = 2 * abs(np.fft.rfft(field)[1]) / field.size
    ref = sim.wheelset.metadata["static_stress"][sec.name]["full_fe_amplitude_mpa"] * 1e6
    assert c1 == pytest.approx(ref, rel=0.01)


def test_rigid_switch_uses_the_six_rigid_modes_and_smooth_track_gives_only_sleeper_passing():
    sim = simulation(["speed_kmh=200", "excitation.type='none'", "run.run_in_m=2", "run.length_m=6",
                      "outputs.plots=false"], rigid=True)
    assert sim.wheelset.n_modes == 6
    assert all(t == "rigid" for t in sim.wheelset.mode_types)
    res = sim.run()
    m = res.analysis_mask()
    F = res.contact_force_n[m, 0]
    t = res.time_s[m]
    V = 200 / 3.6
    f_sleeper = V / 0.6
    # the force fluctuation is periodic with the sleeper passing: its spectrum peaks at V/d
    x = F - F.mean()
    n = x.size
    spec = np.abs(np.fft.rfft(x * np.hanning(n)))
    freqs = np.fft.rfftfreq(n, t[1] - t[0])
    f_peak = freqs[np.argmax(spec[1:]) + 1]
    assert f_peak == pytest.approx(f_sleeper, abs=1.5 * (freqs[1] - freqs[0]))
    # and it repeats bay after bay: with no irregularity the steady state is periodic in the
    # sleeper-passing period (the cyclic track is exactly periodic with d); 5 % of the range
    # allows for the start transient still decaying (P2 damping) over the recorded 6 m
    lag = int(round((0.6 / V) / (t[1] - t[0])))
    late = slice(x.size // 2, x.size - lag)
    drift = np.max(np.abs(F[late.start + lag:late.stop + lag] - F[late]))
    assert drift < 0.05 * np.ptp(F)
    assert res.wheelset_model == "rigid"


def test_wheel_flat_loses_contact_with_exactly_zero_force_and_finite_impact():
    # the normal contact's loss of contact (the tangential wheel flat: tests/test_tangential_coupling.py)
    sim = simulation(["speed_kmh=50", "excitation.type='wheelflat'", "excitation.flat_length_m=0.05",
                      "run.run_in_m=1.0", "run.length_m=3.0", "outputs.plots=false", "contact.tangential='none'"],
                     rigid=True)
    res = sim.run()
    F = res.contact_force_n[:, 0]
    assert np.all(np.isfinite(F))
    lost = F == 0.0
    assert lost.any(), "a 50 mm flat at 50 km/h must unload the wheel completely"
    # while it lasts, the Hertz law gives exactly zero (no tension), and the wheel-rail gap opens
    gap = res.wheel_displacement_m[lost, 0] - res.rail_displacement_m[lost, 0] - res.irregularity_m[lost, 0]
    assert np.all(gap >= 0.0)
    # the impact after the loss is finite and several times the static load (Newton & Clark)
    assert res.q_static_n[0] * 1.5 < F.max() < 20 * res.q_static_n[0]


def test_solver_failure_reports_time_and_state_and_writes_nothing(tmp_path, monkeypatch):
    """An irregularity that turns NaN at x = 0.3 m makes the Hertz force NaN: the solver fails;
    the error names the time and the contact position, and no results file appears."""
    from app import runs as rc
    from app.errors import SimulationError

    # 2e-5 s: the creep damping at 100 km/h allows h < 2.3e-5 s (rigid wheelset)
    sim = simulation(["speed_kmh=100", "run.run_in_m=0.5", "run.length_m=0.5", "solver.time_step_s=2e-5"], rigid=True)

    class Bad:
        irregularity = None
        type = "none"
        excitation_frequency_hz = None
        corrugation_depth_pp_m = None
        seed = None
        description = "NaN after 0.3 m"
        tuned = False

        def __call__(self, x):
            return np.array([0.0, 0.0]) if x < 0.3 else np.array([np.nan, np.nan])

    import dataclasses

    sim.__dict__["resolved"] = dataclasses.replace(sim.resolved, excitation=Bad())
    with pytest.raises(SimulationError, match=r"t = .* s \(contact at x = "):
        sim.run()

    def failing_run(self, progress=None):
        raise SimulationError("dynamic solve failed at t = 0.01 s (contact at x = 0.3 m): test")

    monkeypatch.setattr("app.coupled.simulation.Simulation.run", failing_run)
    with pytest.raises(SimulationError):
        rc.run_case(sim.case, tmp_path / "out", progress=False, wheelset_model=wheelset_model(),
                    track_models=[track_model()])
    assert not (tmp_path / "out" / "result.h5").exists()
    assert not (tmp_path / "out" / "summary.json").exists()


def test_tuned_wavelengths_follow_the_track_and_the_campbell_data():
    from app.excitation.build import bending_frequencies_hz
    from app.track.analysis import pinned_pinned_frequency_hz

    sim = simulation(["speed_kmh=300", "excitation.type='harmonic'", "excitation.tuned_to='pinned_pinned'",
                      "excitation.iso3095_multiple=10"])
    V = 300 / 3.6
    resolved = sim.resolved  # the resolve step: once, from the models; the case is unchanged
    f_pp = pinned_pinned_frequency_hz(sim.case.track, "vertical")
    assert resolved.tuned[0].wavelength_m == pytest.approx(V / f_pp, rel=1e-12)
    assert resolved.excitation.excitation_frequency_hz == pytest.approx(f_pp, rel=1e-12)
    assert "tuned_to" in sim.case.excitation.table and "wavelength_m" not in sim.case.excitation.table
    # the Campbell pairs: forward above backward, both near the free-free first bending pair
    pairs = bending_frequencies_hz(sim.wheelset, V / 0.46)
    f_free = [f for f, ty, nd in zip(sim.wheelset.frequencies_hz, sim.wheelset.mode_types,
                                     sim.wheelset.nodal_diameters) if ty == "bending" and nd == 1][0]
    bwd, fwd = pairs[0]
    assert bwd < fwd
    assert abs(0.5 * (bwd + fwd) - f_free) < 0.1 * f_free


@pytest.mark.filterwarnings("ignore::app.excitation.iso3095.Iso3095BeyondRangeWarning")  # ~0.9 m, held level
def test_tuning_and_recorded_frequencies_follow_the_runs_geometric_stiffness():
    """A bending-tuned wavelength is resolved from the model the run integrates: with
    ``wheelset.geometric_stiffness = false`` the Eulerian frequencies without K_g (the
    centrifugal pre-stress stiffens the bending pairs, so the two differ: 86.6 against 90.3 Hz
    here), and the value with K_g by default. The bound, 1e-3 of that K_g shift, tells the two
    models apart at any round-off of the eigen-solver."""
    from app.excitation.build import bending_frequencies_hz

    over = ["speed_kmh=300", "excitation.type='harmonic'", "excitation.tuned_to='first_forward_bending'",
            "excitation.iso3095_multiple=10"]
    V = 300 / 3.6
    for kg in (True, False):
        sim = simulation(over + [f"wheelset.geometric_stiffness={str(kg).lower()}"])
        omega = sim.case.omega_rad_per_s
        fwd = bending_frequencies_hz(sim.wheelset, omega, with_geometric=kg)[0][1]
        other = bending_frequencies_hz(sim.wheelset, omega, with_geometric=not kg)[0][1]
        assert abs(fwd - other) > 1e-6 * fwd  # K_g moves the pair (else the test shows nothing)
        tuned = sim.resolved.tuned[0]
        assert abs(tuned.frequency_hz - fwd) < 1e-3 * abs(other - fwd)
        assert abs(tuned.wavelength_m - V / fwd) < 1e-3 * abs(V / other - V / fwd)


def test_two_rails_with_the_same_irregularity_reproduce_the_symmetric_one_rail_model():
    """Exactness of the symmetric reduction: one rail with doubled matrices carrying both wheels
    equals two identical rails, one wheel each, when the excitation is symmetric. Both run with
    a Newton tolerance far below the default (which alone lets the two iterations differ by
    ~30 N), so that the 1e-5 of the force range asserted is round-off, not solver slack."""
    common = ["speed_kmh=150", "excitation.type='harmonic'", "excitation.wavelength_m=0.1",
              "excitation.depth_pp_m=2e-5", "run.run_in_m=0.5", "run.length_m=1.0", "outputs.plots=false",
              "solver.newton_relative_tolerance=1e-10", "solver.newton_absolute_tolerance=1e-8",
              "solver.time_step_s=2.5e-5"]  # the creep damping at 150 km/h allows h < 2.8e-5 s
    one = simulation(common, rigid=False).run()
    sim2 = simulation(common + ["track.rails='two'"], rigid=False)
    # with tangential contact too: each rail's lateral and torsion coordinates are positive
    # towards its field side, so two mirrored rails are the doubled one exactly
    sim2.track_models = [case_track_model(sim2.case)] * 2
    two = sim2.run()
    scale = np.ptp(one.contact_force_n[:, 0])
    assert np.max(np.abs(two.contact_force_n - one.contact_force_n)) < 1e-5 * scale
    assert np.allclose(two.section_stress_pa, one.section_stress_pa, atol=1e-5 * np.ptp(one.section_stress_pa))


def test_a_flat_on_one_wheel_of_two_rails_loads_that_wheel_only_at_the_impact():
    sim = simulation(["speed_kmh=50", "excitation.type='wheelflat'", "excitation.flat_length_m=0.05",
                      "excitation.wheels=['left']", "track.rails='two'", "run.run_in_m=1.0", "run.length_m=3.0",
                      "outputs.plots=false", "contact.tangential='none'"], rigid=False)
    # normal contact: the asymmetric loss of contact (the two-rail tangential model is checked
    # against the one-rail model above)
    sim.track_models = [case_track_model(sim.case)] * 2
    res = sim.run()
    F = res.contact_force_n
    assert np.count_nonzero(F[:, 0] == 0.0) > 0
    assert np.count_nonzero(F[:, 1] == 0.0) == 0
    assert F[:, 0].max() > 1.5 * F[:, 1].max() or F[:, 0].max() - F[:, 0].min() > 3 * (F[:, 1].max() - F[:, 1].min())


def test_summary_says_exactly_what_produced_it(tmp_path):
    """summary.json alone names the code version, the date, the case file, the overrides, the
    resolved case and the resolved values (issue 9, item 4); the echo reads back as the same case."""
    import json

    from app.runs import run_case
    from app.config.case import case_from_dict

    overrides = ["speed_kmh=120", "solver.time_step_s=2.5e-5", "name='probe'", "excitation.type='harmonic'",
                 "excitation.tuned_to='pinned_pinned'",
                 "excitation.depth_pp_m=1e-5", "run.run_in_m=0.3", "run.length_m=0.4", "outputs.plots=false"]
    sim = simulation(overrides, rigid=True)
    summary = run_case(sim.case, tmp_path / "out", progress=False, wheelset_model=wheelset_model(),
                       track_models=[case_track_model(sim.case)], case_file="cases/x.toml",
                       overrides=overrides)
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s == json.loads(json.dumps(summary))
    for key in ("code_version", "created_utc", "case_file", "overrides", "case", "resolved", "run_key", "case_key"):
        assert key in s, key
    assert s["case_name"] == "probe" and s["overrides"] == overrides and s["case_file"] == "cases/x.toml"
    assert case_from_dict(s["case"]) == sim.case
    assert s["resolved"]["tuned"][0]["target"] == "pinned_pinned"
    assert s["resolved"]["tuned"][0]["wavelength_m"] == pytest.approx(120 / 3.6 / s["resolved"]["tuned"][0]["frequency_hz"])
    assert s["files"] == ["result.h5", "summary.json"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir() if not p.name.startswith(".")) == s["files"]
