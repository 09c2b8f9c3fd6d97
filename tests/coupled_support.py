"""Shared pieces of the coupled-simulation tests: models built once per test process."""
from __future__ import annotations

import functools

import numpy as np


@functools.lru_cache(maxsize=None)
def wheelset_model():
    """The default flexible wheelset (100 modes), shared with the wheelset tests."""
    from wheelset_support import default_model_and_ops

    return default_model_and_ops()[0]


@functools.lru_cache(maxsize=None)
def track_model():
    from app.track import TrackParameters, build_track

    return build_track(TrackParameters())


def simulation(overrides=(), rigid=False, base=None):
    """A Simulation of the default case (or ``base`` dict) with ``--set`` style overrides,
    reusing the shared models."""
    from app.case import case_from_dict
    from app.simulation import Simulation

    case = case_from_dict(dict(base or {}), list(overrides) + (["wheelset.model=rigid"] if rigid else []))
    return Simulation(case, wheelset_model=wheelset_model(), track_models=[track_model()])


def fourier_amplitude(t, x, f_hz):
    """Least-squares amplitude of the f_hz component of x(t) (independent of app code)."""
    A = np.column_stack([np.cos(2 * np.pi * f_hz * t), np.sin(2 * np.pi * f_hz * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(A, x, rcond=None)
    return float(np.hypot(c[0], c[1]))
