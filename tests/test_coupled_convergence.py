"""Step-size and mode-count convergence of the reference case (slow; run by .ci/run).

Reference case: 60 mm corrugation at 10 x ISO 3095, 300 km/h, flexible wheelset, 42 m after a
10 m run-in. The issue's criterion: halving the time step and doubling the number of kept
wheelset modes each change k_Q and k_sigma by less than 1 %.
"""
from __future__ import annotations

import functools

import pytest

from coupled_support import track_model

pytestmark = pytest.mark.slow


@functools.lru_cache(maxsize=None)
def _factors(time_step_s: float, n_modes: int):
    from app.case import load_case
    from app.results import summarise
    from app.simulation import Simulation
    from fe_import.analysis import build_modal_model
    from pathlib import Path

    case = load_case(Path(__file__).resolve().parent.parent / "cases" / "harmonic_60mm.toml",
                     [f"solver.time_step_s={time_step_s}", f"wheelset.n_modes={n_modes}", "outputs.plots=false"])
    model = build_modal_model(n_modes=n_modes)
    s = summarise(Simulation(case, wheelset_model=model, track_models=[track_model()]).run())
    return s["k_q"], s["k_sigma"]


def test_halving_the_time_step_changes_the_dynamic_factors_by_less_than_one_percent():
    kq, ks = _factors(2.5e-5, 100)
    kq2, ks2 = _factors(1.25e-5, 100)
    assert kq2 == pytest.approx(kq, rel=0.01)
    assert ks2 == pytest.approx(ks, rel=0.01)


def test_doubling_the_wheelset_modes_changes_the_dynamic_factors_by_less_than_one_percent():
    kq, ks = _factors(2.5e-5, 100)
    kq2, ks2 = _factors(2.5e-5, 200)
    assert kq2 == pytest.approx(kq, rel=0.01)
    assert ks2 == pytest.approx(ks, rel=0.01)
