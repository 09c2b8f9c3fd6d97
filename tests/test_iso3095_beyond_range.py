"""ISO 3095 multiple at every wavelength (issue 8, item 1): the explicit rule beyond the end of
the chosen curve, its warning, and its record in the Excitation and summary.json.

References are written out here from the standard's numbers (not from app code): the 2005
straight line L = 18.435 log10(lambda / 1 mm) - 28.11 dB, ending at 630 mm; the 2013 table's
last bands 40 cm (17.1 dB) and 31.5 cm (15.0 dB); depth h = k 2 sqrt(2) 10^(L/20) um.
"""
from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

from app.errors import InputError
from app.excitation import iso3095
from app.excitation.irregularities import HarmonicCorrugation, irregularity_from_dict

CASES = Path(__file__).resolve().parent.parent / "cases"


def line_2005(lam_m):
    return 18.435 * math.log10(lam_m * 1e3) - 28.11


def depth_um(level_db, k):
    return k * 2 * math.sqrt(2) * 10 ** (level_db / 20)


@pytest.mark.parametrize("edition,lam,hold,extrap", [
    ("2005", 0.92, line_2005(0.630), line_2005(0.92)),
    ("2013", 0.50, 17.1, 17.1 + (17.1 - 15.0) / math.log10(40 / 31.5) * math.log10(50 / 40)),
    ("2013", 0.002, -11.0, -11.0 + (-11.0 + 10.4) / math.log10(0.315 / 0.4) * math.log10(0.2 / 0.315)),
])
def test_rules_beyond_the_curve(edition, lam, hold, extrap):
    # 1e-9: the same closed forms evaluated twice (round-off only)
    with pytest.warns(iso3095.Iso3095BeyondRangeWarning, match="iso3095_beyond_range = 'hold'") as rec:
        d = iso3095.multiple_depth(lam, 10.0, edition, "hold")
    assert len(rec) == 1 and "\n" not in str(rec[0].message)  # one line
    assert f"{d.depth_pp_m * 1e6:.1f} um peak-to-peak" in str(rec[0].message)
    assert d.rule_applied and d.level_db == pytest.approx(hold, rel=1e-9)
    assert d.depth_pp_m * 1e6 == pytest.approx(depth_um(hold, 10.0), rel=1e-9)
    with pytest.warns(iso3095.Iso3095BeyondRangeWarning, match="extrapolated"):
        e = iso3095.multiple_depth(lam, 10.0, edition, "extrapolate")
    assert e.level_db == pytest.approx(extrap, rel=1e-9)
    with pytest.raises(InputError, match=r"wavelength_m = .* beyond the ISO 3095 \(%s\)" % edition):
        iso3095.multiple_depth(lam, 10.0, edition, "error")


def test_inside_the_curve_no_rule_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for rule in iso3095.BEYOND_RANGE_RULES:
            d = iso3095.multiple_depth(0.48, 10.0, "2005", rule)
            assert not d.rule_applied
            # second-bending wavelength at 300 km/h: 10 x ISO is 0.33 mm (the figure)
            assert d.depth_pp_m * 1e6 == pytest.approx(depth_um(line_2005(0.48), 10.0), rel=1e-9)
    assert 320 < d.depth_pp_m * 1e6 < 340
    # the curve's end point itself is inside (no rule)
    assert not iso3095.multiple_depth(0.630, 1.0, "2005", "error").rule_applied


def test_bad_rule_is_an_input_error_naming_it():
    with pytest.raises(InputError, match="iso3095_beyond_range = 'clip'"):
        iso3095.multiple_depth(0.1, 1.0, "2005", "clip")
    with pytest.raises(InputError, match="iso3095_beyond_range applies only with iso3095_multiple"):
        irregularity_from_dict({"type": "harmonic", "wavelength_m": 0.9, "depth_pp_m": 1e-5,
                                "iso3095_beyond_range": "hold"})


def test_harmonic_default_is_hold_and_records_it():
    with pytest.warns(iso3095.Iso3095BeyondRangeWarning):
        h = irregularity_from_dict({"type": "harmonic", "wavelength_m": 0.92, "iso3095_multiple": 10})
    assert isinstance(h, HarmonicCorrugation)
    assert h.iso3095_beyond_range == "hold" and h.iso3095_rule_applied
    assert h.depth_pp_m * 1e6 == pytest.approx(depth_um(line_2005(0.630), 10.0), rel=1e-9)  # 0.423 mm


def test_excitation_of_a_case_records_rule_and_depth():
    from app.config.case import case_from_dict
    from app.excitation.build import case_excitation

    with pytest.warns(iso3095.Iso3095BeyondRangeWarning):
        case = case_from_dict({"excitation": {"type": "harmonic", "wavelength_m": 0.92, "iso3095_multiple": 10.0}})
        exc = case_excitation(case)
    assert exc.iso3095_beyond_range == "hold" and exc.iso3095_rule_applied is True
    assert exc.corrugation_depth_pp_m * 1e6 == pytest.approx(depth_um(line_2005(0.630), 10.0), rel=1e-9)
    assert "beyond-range rule 'hold' applied" in exc.description
    with pytest.raises(InputError, match="beyond the ISO 3095"):
        case_from_dict({"excitation": {"type": "harmonic", "wavelength_m": 0.92, "iso3095_multiple": 10.0,
                                       "iso3095_beyond_range": "error"}})


def test_tuned_case_depth_follows_the_resolved_wavelength():
    """pinned-pinned tuning needs only the track: the depth is 10 x ISO at V / f_pp."""
    from app.config.case import case_from_dict
    from app.coupled.resolve import resolve
    from app.excitation.build import ExcitationError, case_excitation
    from app.track.analysis import pinned_pinned_frequency_hz

    case = case_from_dict({"speed_kmh": 300.0, "excitation": {"type": "harmonic", "tuned_to": "pinned_pinned",
                                                              "iso3095_multiple": 10.0}})
    assert case.excitation.tuned == ((0, "pinned_pinned"),)
    with pytest.raises(ExcitationError, match="resolved from the models first"):
        case_excitation(case)  # no depth before the wavelength is known
    resolved = resolve(case, None, []).excitation  # pinned-pinned tuning needs the track only
    lam = (300 / 3.6) / pinned_pinned_frequency_hz(case.track, "vertical")
    assert resolved.corrugation_depth_pp_m * 1e6 == pytest.approx(depth_um(line_2005(lam), 10.0), rel=1e-9)
    assert resolved.iso3095_rule_applied is False


def test_all_tuned_cases_use_ten_times_iso():
    tuned = []
    for p in sorted(CASES.glob("*.toml")):
        ex = tomllib.loads(p.read_text()).get("excitation", {})
        if "tuned_to" in ex:
            tuned.append(p.name)
            assert ex.get("iso3095_multiple") == 10.0 and "depth_pp_m" not in ex, p.name
    assert len(tuned) == 3


def test_summary_echoes_the_rule():
    from tests.test_results import _result
    from app.post.results import SUMMARY_METADATA_KEYS, summarise

    meta = {"iso3095_beyond_range": "hold", "iso3095_rule_applied": True, "iso3095_level_db": 23.5,
            "track_support_preset": "per_rail_seat", "centrifugal_correction_mpa": 1.6,
            "tangential_model": "fastsim"}
    s = summarise(_result(metadata=meta))
    for k in SUMMARY_METADATA_KEYS:
        assert s[k] == meta[k]
    assert np.isfinite(s["corrugation_depth_pp_m"])
