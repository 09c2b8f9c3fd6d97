"""Golden-master regression of the default wheelset modal model (NOT a validation: the values
were recorded from this code on 2026-12-13 and only guard against unintended changes; the
physics is validated in test_wheelset_cylinder/eulerian/stress)."""
import numpy as np
import pytest

from fe_import.modal_model import WheelsetModalModel
from tests.wheelset_support import default_model_and_ops

GOLDEN_HZ = [68.7566, 68.7566, 70.5356, 102.547, 102.547, 156.5072, 157.8085, 157.8085, 199.055, 272.4447,
             329.5165, 329.5165, 329.5165, 329.5165, 331.4981, 331.4981, 457.9063, 487.7097, 562.6557, 562.6557]
GOLDEN_N = [1, 1, 0, 1, 1, 0, 1, 1, 0, 0, 2, 2, 2, 2, 1, 1, 0, 0, 1, 1]


def test_default_model_golden_master(tmp_path):
    model, _ = default_model_and_ops()
    # 1e-6: recorded to 4 decimals (5e-5 Hz on 68 Hz ~ 1e-6); eigen-solver tolerance 1e-10
    np.testing.assert_allclose(model.frequencies_hz[6:26], GOLDEN_HZ, rtol=1e-6, atol=6e-5)
    assert model.nodal_diameters[6:26].tolist() == GOLDEN_N
    assert model.n_modes == 101 and model.n_rigid == 6
    s = model.metadata["static_stress"]["body_midway_discs"]
    assert s["full_fe_amplitude_mpa"] == pytest.approx(39.1267, abs=1e-3)
    assert s["modal_amplitude_mpa"] == pytest.approx(38.9915, abs=1e-3)
    # save / load round trip without pickle
    p = tmp_path / "m.npz"
    model.save(p)
    m2 = WheelsetModalModel.load(p)
    np.testing.assert_array_equal(m2.convective_stiffness_per_omega2, model.convective_stiffness_per_omega2)
    np.testing.assert_array_equal(m2.point_modes["contact_left"], model.point_modes["contact_left"])
    assert m2.mode_types == model.mode_types and m2.metadata["static_stress"] == model.metadata["static_stress"]
