"""Every command refuses bad input at its single error edge: exit status 2, one line on stderr that
names the parameter and its value (and the allowed range where there is one), before anything is
built or solved (no output folder appears; each call returns in well under the time a model
build would take). Also: the provenance that summary.json carries (issue 9, items 2 and 4)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli.main import main
from app.config.case import case_from_dict, load_case
from app.errors import InputError

CASES = Path(__file__).resolve().parent.parent / "cases"


def _refused(capsys, argv, *needles):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert err.count("\n") == 0 and "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)
    return err


@pytest.mark.parametrize("setting, needles", [
    ("speed_kmh=0", ["speed_kmh = 0", "[1.0, 500.0]"]),
    ("speed_kmh=5000", ["speed_kmh = 5000", "[1.0, 500.0]"]),
    ("speed_kmh=0.001", ["speed_kmh = 0.001"]),
    ("solver.time_step_s=0", ["solver.time_step_s = 0.0", "[1e-07, 0.0001]"]),
    ("solver.time_step_s=1", ["solver.time_step_s = 1.0"]),
    ("run=3", ["run is a table"]),
    ("outputs.material_point_angle_deg='a'", ["outputs.material_point_angle_deg = 'a'", "number"]),
    ("wheelset.n_modes=100000", ["wheelset.n_modes = 100000", "[6, 1000]"]),
    ("contact.wheel_rolling_radius_m=0.45", ["contact.wheel_rolling_radius_m = 0.45", "wheel_radius_m = 0.46"]),
    ("solver.max_steps=1000", ["solver.max_steps = 1000"]),
    ("contact.creep_relaxation='lagged'", ["contact.creep_relaxation = 'lagged'", "first_order"]),
    ("contact.tangential='kalker'", ["contact.tangential = 'kalker'", "fastsim"]),
])
def test_run_refuses_bad_settings_in_one_line(capsys, tmp_path, setting, needles):
    out = tmp_path / "out"
    _refused(capsys, ["run", str(CASES / "default.toml"), "--out", str(out), "--set", setting], *needles)
    assert not out.exists()


@pytest.mark.parametrize("case_file, setting, needles", [
    ("random_roughness.toml", "excitation.seed=1e20", ["seed = 1e+20"]),
    ("random_roughness.toml", "excitation.seed=100000000000000000000", ["seed = 100000000000000000000", "2**63"]),
    ("wheelflat_50mm.toml", "excitation.wheels=['left']", ["track.rails = 'one'", "track.rails = \"two\""]),
])
def test_run_refuses_bad_excitations_in_one_line(capsys, tmp_path, case_file, setting, needles):
    out = tmp_path / "out"
    _refused(capsys, ["run", str(CASES / case_file), "--out", str(out), "--set", setting], *needles)
    assert not out.exists()


def test_excitation_too_fast_for_the_step_is_refused(capsys, tmp_path):
    """A 60 mm corrugation at 500 km/h is 2.3 kHz: 17 steps per period at 2.5e-5 s, accepted; at
    the default RK44 step (5.3e-5 s) 8.2 and at 1e-4 s 4.3 steps per period, fewer than the 10 the
    scheme needs (the default step takes this corrugation up to 407 km/h)."""
    case_from_dict({}, ["speed_kmh=500", "excitation.type='harmonic'", "excitation.wavelength_m=0.06",
                        "excitation.depth_pp_m=1e-5", "solver.time_step_s=2.5e-5"])
    case_from_dict({}, ["speed_kmh=400", "excitation.type='harmonic'", "excitation.wavelength_m=0.06",
                        "excitation.depth_pp_m=1e-5"])
    with pytest.raises(InputError, match="steps per period"):
        case_from_dict({}, ["speed_kmh=500", "excitation.type='harmonic'", "excitation.wavelength_m=0.06",
                            "excitation.depth_pp_m=1e-5"])
    _refused(capsys, ["run", str(CASES / "default.toml"), "--out", str(tmp_path / "o"), "--set", "speed_kmh=500",
                      "--set", "solver.time_step_s=1e-4"], "speed_kmh = 500", "steps per period", ">= 10")


def test_run_refuses_an_output_that_is_a_file_before_any_work(capsys, tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    _refused(capsys, ["run", str(CASES / "default.toml"), "--out", str(f)], str(f))
    assert f.read_text() == "x"


@pytest.mark.parametrize("argv, needles", [
    (["track", "--fmax", "-5"], ["f_max_hz", "-5.0"]),
    (["track", "--case", "nope.toml"], ["nope.toml", "does not exist"]),
    (["track", "--set", "track.n_sleepers=1"], ["n_sleepers"]),
    (["modes", "--modes", "0"], ["wheelset.n_modes = 0", "[6, 1000]"]),
    (["modes", "--speed-max", "-50"], ["--speed-max = -50.0", "(0, 500]"]),
    (["modes", "--case", "nope.toml"], ["nope.toml", "does not exist"]),
    (["modes", "--n-sectors", "1"], ["--n-sectors = 1"]),
])
def test_modes_and_track_refuse_bad_input_in_one_line(capsys, tmp_path, argv, needles):
    out = tmp_path / "out"
    _refused(capsys, argv + ["--out", str(out)], *needles)
    assert not out.exists()


def test_modes_reads_a_run_case(tmp_path, monkeypatch):
    """`axlestress modes --case cases/default.toml` reads the run case through the one loader
    (it used to fail on model = "flexible"); a tiny mesh keeps the build short."""
    monkeypatch.setenv("AXLESTRESS_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "out"
    assert main(["modes", "--case", str(CASES / "default.toml"), "--modes", "8", "--speed-max", "100",
                 "--set", "wheelset.element_size_m=0.05", "--out", str(out)]) == 0
    d = json.loads((out / "modes.json").read_text())
    assert len(d["frequencies_hz"]) >= 8 and d["n_rigid"] == 6


def test_unexpected_failure_is_one_line_and_a_log(capsys, tmp_path, monkeypatch):
    import app.cli.track as track_cli

    def boom(*a, **k):
        raise ZeroDivisionError("x")

    monkeypatch.setattr(track_cli, "analyse_track", boom)
    code = main(["track", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()[-1]  # after the progress bar's lines
    assert code == 1 and err.startswith("axlestress track: unexpected error: ZeroDivisionError")
    log = Path(err.split("traceback in ")[1].rstrip(")"))
    assert "Traceback" in log.read_text()


def test_the_case_is_frozen_hashable_and_keyed_by_its_meaning():
    a = load_case(CASES / "default.toml")
    b = case_from_dict(a.data)  # the echo reads back as the same case
    assert a == b and hash(a) == hash(b) and a.key() == b.key()
    c = a.with_overrides(["speed_kmh=250"])
    assert c.key() != a.key() and c.speed_kmh == 250 and a.speed_kmh == 300
    with pytest.raises(Exception):
        a.speed_kmh = 10  # frozen
    d = a.data
    d["speed_kmh"] = 1.0  # a copy: the case does not change
    assert a.speed_kmh == 300
    # defaults are filled in, so an explicit default gives the same key
    assert load_case(CASES / "default.toml", ["vehicle.axle_load_n=120000.0"]).key() == a.key()
    # the rolling radius follows the geometry (one wheel radius)
    e = a.with_overrides(["wheelset.geometry.wheel_radius_m=0.43"])
    assert e.contact.wheel_rolling_radius_m == 0.43


def test_validation_builds_nothing_heavy():
    """Validating a case builds no model and imports no solver: Exudyn is not loaded."""
    import subprocess
    import sys

    code = ("import sys; from app.config.case import load_case; load_case('cases/harmonic_first_bending.toml'); "
            "print(int('exudyn' in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=CASES.parent, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "0"
