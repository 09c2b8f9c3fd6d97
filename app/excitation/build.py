"""From a case's [excitation] table to the irregularity seen by each wheel.

Two steps, in the order of the data flow:

* :class:`ExcitationSpec` (configuration): the validated, frozen [excitation] table. Every
  component is built once to check its keys and values, and every wavelength is checked against
  the contact-patch length at the static wheel load, before anything is solved. A component
  with ``tuned_to`` has no wavelength yet.
* :func:`build_excitation` (resolve step): the irregularity of the run, once the tuned
  wavelengths are known (they come from the models: ``app.coupled.resolve``).

The case keys follow the user's words (``flat_length_m``, ``iso3095_multiple``, ``seed``); this
module maps them onto the irregularity objects of :mod:`app.excitation.irregularities` and
applies the fade-in over the run-in.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from app.excitation.irregularities import (
    FadeIn,
    HarmonicCorrugation,
    IrregularitySum,
    RandomRoughness,
    WheelFlat,
    check_contact_patch,
    irregularity_from_dict,
)

from app.errors import InputError
from app.track.analysis import pinned_pinned_frequency_hz
from fe_import.analysis import eulerian_frequencies_hz

WHEELS = ("left", "right")

EXCITATION_TYPES = ("none", "harmonic", "random", "wheelflat", "raildip", "out_of_round")


class ExcitationError(InputError):
    """A bad [excitation] table: the message names the key, its value and the allowed range."""


@dataclass(frozen=True)
class Excitation:
    """The irregularity of a run and the facts the results report about it."""

    irregularity: IrregularitySum
    type: str
    excitation_frequency_hz: float | None
    corrugation_depth_pp_m: float | None
    seed: int | None
    description: str
    tuned: bool = False
    #: ISO 3095 multiple of a harmonic corrugation: the rule for wavelengths beyond the curve's
    #: end, whether it applied at this (resolved) wavelength, and the limit level used (dB re 1 um)
    iso3095_beyond_range: str | None = None
    iso3095_rule_applied: bool | None = None
    iso3095_level_db: float | None = None

    def __call__(self, x_m):
        """(r_left, r_right) at contact position x (m)."""
        return np.array([self.irregularity.r(x_m, "left"), self.irregularity.r(x_m, "right")])


TUNING_TARGETS = ("pinned_pinned", "first_forward_bending", "second_forward_bending",
                  "first_backward_bending", "second_backward_bending")


def bending_frequencies_hz(wheelset_model, omega_rad_per_s: float, with_geometric: bool = True):
    """Fixed-frame (Eulerian) frequencies of the wheelset's n = 1 bending pairs at spin Omega:
    list of (backward, forward) in ascending order of the free-free pair frequency. Each pair
    splits into two branches under the gyroscopic and convective terms; the eigenvalue of the
    n = 1 subsystem with most weight on the pair belongs to it, the higher one whirls forward.
    ``with_geometric``: with the centrifugal K_g (the run's ``wheelset.geometric_stiffness``)."""
    m = wheelset_model
    nd = np.asarray(m.nodal_diameters)
    types = list(m.mode_types)
    group = np.flatnonzero(nd == 1)
    sub = m.subset(group)
    f, vec = eulerian_frequencies_hz(sub, omega_rad_per_s, with_geometric=with_geometric)
    weights = np.abs(vec) ** 2
    pairs = []
    done = set()
    for a, i in enumerate(group):
        if types[i] != "bending" or i in done:
            continue
        partners = [b for b, j in enumerate(group) if j != i and types[j] == "bending" and j not in done
                    and abs(m.frequencies_hz[j] - m.frequencies_hz[i]) <= 1e-6 * max(m.frequencies_hz[i], 1.0)]
        if not partners:
            continue
        b = partners[0]
        done.update({i, group[b]})
        w = weights[a] + weights[b]
        top = np.argsort(-w)[:2]
        pairs.append(tuple(sorted(float(f[k]) for k in top)))
    return pairs


def tuning_frequency_hz(target: str, wheelset_model, track_parameters, omega_rad_per_s: float,
                        with_geometric: bool = True) -> float:
    """The frequency (Hz) a tuned corrugation should excite: the track's vertical pinned-pinned
    frequency, or a forward/backward branch of the first/second bending pair at this speed (of
    the model the run integrates: with the centrifugal K_g unless ``with_geometric`` is off)."""
    if target == "pinned_pinned":
        return pinned_pinned_frequency_hz(track_parameters, "vertical")
    order = {"first": 0, "second": 1}[target.split("_")[0]]
    branch = 1 if "_forward_" in target else 0
    pairs = bending_frequencies_hz(wheelset_model, omega_rad_per_s, with_geometric=with_geometric)
    if len(pairs) <= order:
        raise ExcitationError(f"excitation.tuned_to = {target!r}: the wheelset model has only {len(pairs)} bending "
                              f"pair(s)")
    return pairs[order][branch]


def _component(table: dict, wheel_radius_m: float, contact_half_length_m: float, wavelength_m: float | None = None):
    """One irregularity object from one excitation table. A ``tuned_to`` component takes
    ``wavelength_m`` (resolved from the models); without it a placeholder wavelength inside every
    ISO curve checks the other keys. A random roughness with a contact filter takes the Hertz
    half-length a (m) at the static wheel load."""
    d = dict(table)
    d.pop("extra", None)
    if d.get("type") == "random" and d.get("contact_filter", "none") != "none":
        d.setdefault("contact_half_length_m", contact_half_length_m)
    tuned = d.pop("tuned_to", None)
    if tuned is not None:
        if tuned not in TUNING_TARGETS:
            raise ValueError(f"tuned_to = {tuned!r}: must be one of {list(TUNING_TARGETS)}")
        if "wavelength_m" in d:
            raise ValueError("give either wavelength_m or tuned_to, not both")
        d["wavelength_m"] = 0.1 if wavelength_m is None else float(wavelength_m)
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


def _tables(table: dict) -> list:
    """The component tables: the first (unless type = "none") and every [[excitation.extra]]."""
    typ = table.get("type", "none")
    extra = table.get("extra", [])
    if not isinstance(extra, list) or not all(isinstance(t, dict) for t in extra):
        raise ExcitationError(f"excitation.extra = {extra!r}: must be an array of tables ([[excitation.extra]])")
    return ([] if typ == "none" else [table]) + list(extra)


def _components(tables, wheel_radius_m: float, contact_half_length_m: float, wavelengths=None) -> list:
    comps = []
    for i, t in enumerate(tables):
        lam = None if wavelengths is None else wavelengths.get(i)
        try:
            comps.append(_component(t, wheel_radius_m, contact_half_length_m, lam))
        except InputError as exc:
            raise ExcitationError(f"[excitation] ({t.get('type')}): {exc}") from None
        except (ValueError, TypeError) as exc:
            raise ExcitationError(f"[excitation] ({t.get('type')}): {exc}") from None
    return comps


@dataclass(frozen=True)
class ExcitationSpec:
    """The validated [excitation] table (frozen; ``table`` returns a copy).

    ``tuned`` lists (component index, target) for the components whose wavelength is tuned to a
    model frequency (resolved later); ``wheels`` the wheels each component is seen by."""

    table_json: str
    type: str
    tuned: tuple
    wheels: tuple
    shortest_wavelengths_m: tuple

    @property
    def table(self) -> dict:
        return json.loads(self.table_json)

    @classmethod
    def from_table(cls, table: dict, contact, run, wheel_load_n: float) -> "ExcitationSpec":
        """Check every component and the contact patch at the static wheel load (N)."""
        typ = table.get("type", "none")
        if typ not in EXCITATION_TYPES:
            raise ExcitationError(f"excitation.type = {typ!r}: must be one of {list(EXCITATION_TYPES)}")
        tables = _tables(table)
        for t in tables:
            if t.get("type") not in EXCITATION_TYPES or t.get("type") == "none":
                raise ExcitationError(f"excitation.extra type = {t.get('type')!r}: must be one of "
                                      f"{list(EXCITATION_TYPES[1:])}")
        ellipse = contact.ellipse(wheel_load_n)
        comps = _components(tables, contact.wheel_rolling_radius_m, ellipse.a_m)
        tuned = tuple((i, t["tuned_to"]) for i, t in enumerate(tables) if "tuned_to" in t)
        patch = ellipse.length_m
        untuned = IrregularitySum(tuple(c for i, c in enumerate(comps) if i not in dict(tuned)))
        try:
            check_contact_patch(untuned, patch)
        except InputError as exc:
            raise ExcitationError(f"[excitation]: {exc}") from None
        lams = tuple(None if i in dict(tuned) else c.shortest_wavelength_m for i, c in enumerate(comps))
        return cls(table_json=json.dumps(table, sort_keys=True), type=typ, tuned=tuned,
                   wheels=tuple(tuple(c.wheels) for c in comps), shortest_wavelengths_m=lams)

    @property
    def symmetric(self) -> bool:
        """Every component is seen by both wheels alike."""
        return all(set(w) == set(WHEELS) for w in self.wheels)

    @property
    def asymmetric_wheels(self) -> tuple:
        return next((w for w in self.wheels if set(w) != set(WHEELS)), ())

    def highest_frequency_hz(self, speed_m_per_s: float) -> float | None:
        """V / lambda of the first component when it is an untuned harmonic corrugation (the one
        frequency the run must resolve), else None."""
        if self.type != "harmonic" or any(i == 0 for i, _ in self.tuned):
            return None
        lam = self.shortest_wavelengths_m[0]
        return None if lam is None else speed_m_per_s / lam


def build_excitation(spec: ExcitationSpec, contact, run, speed_m_per_s: float, wheel_load_n: float,
                     wavelengths=None) -> Excitation:
    """The irregularity of a run: every component built, tuned ones at their resolved
    ``wavelengths`` {component index: m}, faded in over run.run_in_m from run.x0_m; the patch is
    checked again at the static wheel load (N) now that every wavelength is known."""
    wavelengths = dict(wavelengths or {})
    missing = [target for i, target in spec.tuned if i not in wavelengths]
    if missing:
        raise ExcitationError(f"excitation.tuned_to = {missing[0]!r}: the wavelength must be resolved from the "
                              f"models first (app.coupled.resolve)")
    tables = _tables(spec.table)
    ellipse = contact.ellipse(wheel_load_n)
    comps = _components(tables, contact.wheel_rolling_radius_m, ellipse.a_m, wavelengths)
    fade = FadeIn(float(run.run_in_m), start_m=float(run.x0_m)) if run.run_in_m > 0 else None
    irr = IrregularitySum(tuple(comps), fade)
    try:
        check_contact_patch(irr, ellipse.length_m)
    except InputError as exc:
        raise ExcitationError(f"[excitation]: {exc}") from None
    V = speed_m_per_s
    freq = depth = seed = None
    iso = {}
    first = comps[0] if comps else None
    if isinstance(first, HarmonicCorrugation):
        freq = first.excitation_frequency_hz(V)
        depth = first.depth_pp_m
        if first.iso3095_multiple is not None:
            iso = {"iso3095_beyond_range": first.iso3095_beyond_range,
                   "iso3095_rule_applied": first.iso3095_rule_applied, "iso3095_level_db": first.iso3095_level_db}
    elif isinstance(first, WheelFlat):
        freq = first.revolution_frequency_hz(V)
    elif isinstance(first, RandomRoughness):
        seed = int(first.seed)
    desc = spec.type if first is None else f"{spec.type}: {first!r}"[:300]
    if isinstance(first, RandomRoughness):
        desc += (" [contact filter: none]" if first.contact_filter == "none" else
                 f" [contact filter: {first.contact_filter}, a = {first.contact_half_length_m * 1e3:.2f} mm]")
    if iso.get("iso3095_rule_applied"):
        desc = (f"{desc} [ISO 3095 beyond-range rule {iso['iso3095_beyond_range']!r} applied: "
                f"{iso['iso3095_level_db']:.2f} dB, depth {depth * 1e6:.1f} um pp]")
    return Excitation(irregularity=irr, type=spec.type, excitation_frequency_hz=freq, corrugation_depth_pp_m=depth,
                      seed=seed, description=desc, tuned=bool(spec.tuned), **iso)


def case_excitation(case, wavelengths=None) -> Excitation:
    """The irregularity of a validated ``app.config.case.Case`` (its excitation, contact, run,
    speed and static wheel load); tuned components need their resolved ``wavelengths``."""
    return build_excitation(case.excitation, case.contact, case.run, case.speed_m_per_s,
                            0.5 * case.vehicle.axle_load_n, wavelengths)
