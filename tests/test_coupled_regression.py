"""Golden-master regression of the coupled simulation (tight tolerance; not a validation).

The reference case shortened to 1 m run-in + 2 m (harmonic 60 mm, 10 x ISO 3095, 300 km/h,
flexible wheelset, default static correction), with the default scheme and track (RK44,
5.3e-5 s, track f_max 8 kHz, sub-sample peaks: issue 14) and the default tangential contact
(FASTSIM with transient creep: issue 12; before, generalized-alpha with normal contact only). The pinned numbers live in
tests/data/coupled_regression.json; regenerate them deliberately with
``python tests/test_coupled_regression.py --regenerate`` after a change that is meant to alter
the results, and say why in the commit.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parent / "data" / "coupled_regression.json"
# the defaults (RK44 at 5.3e-5 s, contact.tangential = "fastsim", creep_relaxation = "first_order"); the normal-contact model is
# pinned by tests/test_schemes.py (against converged generalized-alpha)
OVERRIDES = ["run.run_in_m=1.0", "run.length_m=2.0", "outputs.plots=false"]
KEYS = ("k_q", "k_sigma", "q_max_n", "q_min_n", "sigma_max_mpa", "q_excitation_amplitude_n", "lateral_force_max_n",
        "longitudinal_force_max_n", "torsional_shear_max_mpa")


def _compute():
    from coupled_support import simulation
    from app.post.results import summarise

    s = summarise(simulation(["excitation.type='harmonic'", "excitation.wavelength_m=0.06",
                              "excitation.iso3095_multiple=10", "speed_kmh=300"] + OVERRIDES).run())
    return {k: s[k] for k in KEYS}


def test_shortened_reference_case_reproduces_the_pinned_numbers():
    ref = json.loads(DATA.read_text())
    got = _compute()
    # 1e-4: same code and inputs; only round-off (BLAS summation order in the rail rows and the
    # Exudyn linear parts, the settle's LU) may move these numbers; the explicit scheme has no
    # iteration tolerance to amplify it (measured: identical across processes, test_sweep_runs)
    assert set(ref) == set(KEYS)
    for k, v in ref.items():
        assert got[k] == pytest.approx(v, rel=1e-4), k


if __name__ == "__main__" and "--regenerate" in sys.argv:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    DATA.write_text(json.dumps(_compute(), indent=1) + "\n")
    print(f"wrote {DATA}")
