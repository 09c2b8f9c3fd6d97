"""Shared helpers for the wheelset tests: the default modal model, built once per test process
(in a private temporary cache directory, so the user's cache is never touched)."""
from __future__ import annotations

import functools
import tempfile

_TMP = tempfile.TemporaryDirectory(prefix="axlestress-test-cache-")


@functools.lru_cache(maxsize=None)
def default_model_and_ops():
    """(WheelsetModalModel, ModeSet) of the default wheelset, 100 modes, default mesh."""
    from fe_import.geometry import WheelsetGeometry
    from fe_import.modes import assemble_modal_model
    return assemble_modal_model(WheelsetGeometry(), 100)


def cache_dir():
    return _TMP.name
