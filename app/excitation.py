"""From a case's [excitation] table to the irregularity seen by each wheel.

The case keys follow the user's words (``flat_length_m``, ``iso3095_multiple``, ``seed``); this
module maps them onto the irregularity objects of :mod:`app.irregularities`, applies the fade-in
over the run-in, and checks every wavelength against the contact-patch length at the static
wheel load before anything is solved.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.irregularities import (
    FadeIn,
    HarmonicCorrugation,
    IrregularitySum,
    RandomRoughness,
    WheelFlat,
    check_contact_patch,
    irregularity_from_dict,
)

WHEELS = ("left", "right")


@dataclass(frozen=True)
class Excitation:
    """The irregularity of a run and the facts the results report about it."""

    irregularity: IrregularitySum
    type: str
    excitation_frequency_hz: float | None
    corrugation_depth_pp_m: float | None
    seed: int | None
    description: str

    def __call__(self, x_m):
        """(r_left, r_right) at contact position x (m)."""
        return np.array([self.irregularity.r(x_m, "left"), self.irregularity.r(x_m, "right")])


def _component(table: dict, wheel_radius_m: float):
    d = dict(table)
    d.pop("extra", None)
    typ = d.get("type")
    if typ == "wheelflat":
        if "flat_length_m" in d:
            d["length_m"] = d.pop("flat_length_m")
        d.setdefault("length_m", 0.05)
        d.setdefault("wheel_radius_m", wheel_radius_m)
    if typ in ("out_of_round",):
        d.setdefault("wheel_radius_m", wheel_radius_m)
    if "wheels" in d:
        d["wheels"] = tuple(d["wheels"])
    return irregularity_from_dict(d)


def build_irregularity(case) -> Excitation:
    """Irregularity of a validated case (raises with the offending key on bad input)."""
    from app.case import CaseError

    table = case.excitation
    typ = table.get("type", "none")
    contact = case.contact()
    R0 = contact.wheel_rolling_radius_m
    V = case.speed_m_per_s
    tables = [] if typ == "none" else [table]
    tables += list(table.get("extra", []))
    comps = []
    for t in tables:
        try:
            comps.append(_component(t, R0))
        except (ValueError, TypeError) as exc:
            raise CaseError(f"[excitation] ({t.get('type')}): {exc}") from exc
    run_in = float(case.run["run_in_m"])
    x0 = float(case.run["x0_m"])
    fade = FadeIn(run_in, start_m=x0) if run_in > 0 else None
    irr = IrregularitySum(tuple(comps), fade)
    # contact-patch check at the static wheel load (half the axle load)
    patch = contact.ellipse(0.5 * float(case.data["vehicle"]["axle_load_n"])).length_m
    try:
        check_contact_patch(irr, patch)
    except ValueError as exc:
        raise CaseError(f"[excitation]: {exc}") from exc
    freq = depth = seed = None
    first = comps[0] if comps else None
    if isinstance(first, HarmonicCorrugation):
        freq = first.excitation_frequency_hz(V) if V > 0 else 0.0
        depth = first.depth_pp_m
    elif isinstance(first, WheelFlat):
        freq = first.revolution_frequency_hz(V) if V > 0 else 0.0
    elif isinstance(first, RandomRoughness):
        seed = int(first.seed)
    desc = typ if first is None else f"{typ}: {first!r}"[:300]
    return Excitation(irregularity=irr, type=typ, excitation_frequency_hz=freq, corrugation_depth_pp_m=depth,
                      seed=seed, description=desc)
