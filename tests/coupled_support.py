"""Shared pieces of the coupled-simulation tests: models built once per test process."""
from __future__ import annotations

import functools

import numpy as np


@functools.lru_cache(maxsize=None)
def wheelset_model():
    """The default wheelset built with 200 modes: the simulations keep the first 100 and use the
    others as the contact's residual flexibility (the default static correction)."""
    from fe_import.geometry import WheelsetGeometry
    from fe_import.modes import assemble_modal_model

    return assemble_modal_model(WheelsetGeometry(), 200)[0]


@functools.lru_cache(maxsize=None)
def track_model(params=None):
    """The track model of ``params`` (default: TrackParameters()), built once per parameters."""
    from app.track.model import TrackParameters, build_track

    return build_track(TrackParameters() if params is None else params)


def case_track_model(case):
    """The track model a run of ``case`` uses: the case's track parameters, with the rail's
    lateral and torsion directions when tangential contact is on
    (app.contact.tangential.track_parameters_for)."""
    from app.contact.tangential import track_parameters_for

    return track_model(track_parameters_for(case.track, case.tangential))


def simulation(overrides=(), rigid=False, base=None):
    """A Simulation of the default case (or ``base`` dict) with ``--set`` style overrides,
    reusing the shared models (the track with the directions the case's contact needs)."""
    from app.config.case import case_from_dict
    from app.coupled.simulation import Simulation

    case = case_from_dict(dict(base or {}), list(overrides) + (["wheelset.model=rigid"] if rigid else []))
    # the case's own track parameters (e.g. an override of track.f_max_hz), each built once
    track = case_track_model(case)
    tracks = [track] if case.symmetric else [track, track]
    return Simulation(case, wheelset_model=wheelset_model(), track_models=tracks)


def fourier_component(t, x, f_hz):
    """(amplitude, phase rad) of the f_hz component of x(t) = A cos(2 pi f t - phase) + mean, by
    least squares (independent of app code)."""
    A = np.column_stack([np.cos(2 * np.pi * f_hz * t), np.sin(2 * np.pi * f_hz * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(A, x, rcond=None)
    return float(np.hypot(c[0], c[1])), float(np.arctan2(c[1], c[0]))


def fourier_amplitude(t, x, f_hz):
    """Least-squares amplitude of the f_hz component of x(t) (``fourier_component``)."""
    return fourier_component(t, x, f_hz)[0]
