"""The simulation: a case bound to its models and to an (injectable) dynamic solver.

    sim = Simulation(load_case("cases/harmonic_60mm.toml"))
    result = sim.run()            # -> app.post.results.RunResult
    result.write_outputs("out/")  # result.h5, summary.json, plots

Data flow (one way): case -> models (the cached wheelset modal model, kept modes + static
correction; the track model(s)) -> resolve (tuned wavelengths, the irregularity; once) ->
Exudyn system (the solver's assembly: app.coupled.system_explicit for RK44, the default, or
app.coupled.system for generalized-alpha; ``solver_for`` maps ``solver.scheme`` to the solver)
-> static solve -> dynamic solve (app.coupled.solver) ->
recorded coordinates -> forces, displacements, section stresses -> RunResult. Nothing changes
the case on the way.
"""
from __future__ import annotations

import functools

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from app.config.case import Case
from app.contact.tangential import track_parameters_for
from app.coupled.resolve import ResolvedCase, resolve
from app.coupled.solver import ExplicitIntegrator, GeneralizedAlpha, solve_static, static_wheel_coordinates
from app.coupled.system import build_coupled_system
from app.coupled.system_explicit import build_explicit_system
from app.coupled.track_form import CyclicTrackForm
from app.excitation.build import bending_frequencies_hz
from app.post.results import RunResult, code_version
from app.post import quasi_static as qsm
from app.post import stresses as stm
from app.post.stresses import centrifugal_correction_pa
from app.track.analysis import pinned_pinned_frequency_hz
from app.track.model import build_track, support_preset_name
from fe_import.analysis import build_modal_model, eulerian_frequencies_hz


def modes_with_whole_pairs(model, n_modes: int) -> int:
    """The smallest count >= n_modes of leading modes that keeps every degenerate pair whole."""
    k = min(int(n_modes), model.n_modes)
    partner = getattr(model, "partner", None)
    while partner is not None and k < model.n_modes and 0 <= int(partner[k - 1]) >= k:
        k += 1
    return k


def contact_residual_flexibility(model, n_keep: int):
    """(left, right) vertical static flexibility (m/N) of the flexible modes n_keep.. at the
    contact points: sum_i phi_i,z^2 / omega_i^2 (the truncated modes responding quasi-statically;
    the left-right cross term is ~0.2 % of it and neglected)."""
    om = 2 * np.pi * np.asarray(model.frequencies_hz, float)
    sel = np.arange(max(n_keep, model.n_rigid), model.n_modes)
    out = []
    for side in ("left", "right"):
        z = np.asarray(model.point_modes[f"contact_{side}"], float)[2, sel]
        out.append(float(np.sum(z ** 2 / om[sel] ** 2)))
    return tuple(out)


#: the assembly a dynamic solver integrates, by its ``assembly`` attribute (default
#: "constraint"): contacts as Lagrange-multiplier constraints (implicit schemes) or as a force
#: (explicit schemes, which take no algebraic equations)
ASSEMBLIES = {"constraint": build_coupled_system, "force": build_explicit_system}


@functools.lru_cache(maxsize=4)
def cyclic_track_form(params) -> CyclicTrackForm:
    """The track model of ``params`` (frozen TrackParameters, hashable) in its cyclic form, built
    once per process and shared by the runs that ask for the same track (a sweep worker runs
    many speeds on one track; two identical rails share it): the models are read-only after
    their build (0.1-0.2 s a build; benchmarks/README.md)."""
    return CyclicTrackForm(build_track(params))


def solver_for(settings):
    """The dynamic solver of ``solver.scheme`` (the one place a scheme name becomes a solver)."""
    if settings.scheme == "generalized_alpha":
        return GeneralizedAlpha(settings)
    return ExplicitIntegrator(settings)


@dataclass
class Simulation:
    """A case bound to its models (built lazily, the wheelset from the fe_import cache) and to a
    dynamic solver (default: ``solver_for(case.solver)``, the case's ``solver.scheme``; any
    object with ``solve(system, end_time_s, progress)`` and ``time_step_s`` can be injected, and
    its ``assembly`` attribute ("constraint" when absent) picks the system it integrates)."""

    case: Case
    wheelset_model: object = None  # WheelsetModalModel; built from the case when None
    track_models: list = None  # one (symmetric) or two track models; built when None
    progress: bool = False
    solver: object = None
    timings: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.solver is None:
            self.solver = solver_for(self.case.solver)

    # ------------------------------------------------------------------ models
    @cached_property
    def _wheelset_and_residual(self):
        """(kept model, residual flexibility at the contacts). With ``wheelset.residual_modes`` =
        N > n_modes (default 2 n_modes), the model is built with N modes; the first n_modes
        (pairs whole) are kept and the others enter as their quasi-static flexibility at each
        contact point, sum_i phi_i,z(contact)^2 / omega_i^2, in series with the Hertz spring:
        the static correction of the contact receptance (the contact force converges slowly
        with the mode count otherwise; see benchmarks/README.md)."""
        t0 = time.perf_counter()
        w = self.case.wheelset
        model = self.wheelset_model
        if model is None:
            model = build_modal_model(self.case.geometry, n_modes=w.built_mode_count,
                                      element_size_m=w.element_size_m, flexible_damping_ratio=w.damping_ratio,
                                      progress=self.progress)
        residual = (0.0, 0.0)
        if w.model == "rigid":
            model = model.rigid()
        elif model.n_modes > w.n_modes:
            keep = modes_with_whole_pairs(model, w.n_modes)
            residual = contact_residual_flexibility(model, keep)
            model = model.subset(range(keep))
        self.timings["wheelset_s"] = time.perf_counter() - t0
        return model, residual

    @property
    def wheelset(self):
        return self._wheelset_and_residual[0]

    @property
    def wheel_residual_flexibility_m_per_n(self):
        return self._wheelset_and_residual[1]

    @cached_property
    def tracks(self):
        t0 = time.perf_counter()
        tracks = self.track_models
        if tracks is None:
            form = cyclic_track_form(track_parameters_for(self.case.track, self.case.tangential))
            tracks = [form] if self.case.symmetric else [form, form]
        forms = [t if isinstance(t, CyclicTrackForm) else CyclicTrackForm(t) for t in tracks]
        self.timings["track_s"] = time.perf_counter() - t0
        return forms

    @cached_property
    def resolved(self) -> ResolvedCase:
        """The resolve step (once): tuned wavelengths and the irregularity, from the models."""
        return resolve(self.case, self.wheelset, self.tracks, self.wheel_residual_flexibility_m_per_n)

    @property
    def excitation(self):
        return self.resolved.excitation

    @property
    def contact(self):
        return self.case.contact

    # ------------------------------------------------------------------ system
    def build(self):
        t0 = time.perf_counter()
        c = self.case
        excitation = self.excitation
        assemble = ASSEMBLIES[getattr(self.solver, "assembly", "constraint")]
        system = assemble(
            self.wheelset, self.tracks, c.contact.hertz_constant_n_per_m1_5, excitation,
            speed_m_per_s=c.speed_m_per_s, axle_load_n=float(c.vehicle.axle_load_n),
            wheel_radius_m=c.contact.wheel_rolling_radius_m, suspension=c.vehicle.suspension, integrator=c.solver,
            symmetric=c.symmetric, x0_m=float(c.run.x0_m), gravity_m_per_s2=float(c.vehicle.gravity_m_per_s2),
            wheel_residual_flexibility_m_per_n=self.wheel_residual_flexibility_m_per_n,
            geometric_stiffness=c.wheelset.geometric_stiffness,
            **({"tangential": c.tangential, "hertz": c.contact} if c.tangential.enabled else {}))
        self.timings["build_s"] = time.perf_counter() - t0
        return system

    def run(self, progress=None) -> RunResult:
        """Static equilibrium, dynamic run over run-in + length, post-processing -> RunResult."""
        wall0 = time.perf_counter()
        system = self.build()
        t0 = time.perf_counter()
        q_static = solve_static(system)
        qw_static = static_wheel_coordinates(system)
        self.timings["static_s"] = time.perf_counter() - t0
        end_time = self.case.run.distance_m / self.case.speed_m_per_s
        hist = self.solver.solve(system, end_time, progress)
        self.timings["dynamic_s"] = hist.wall_time_s
        t1 = time.perf_counter()
        result = self._post_process(system, hist, q_static, qw_static)
        self.timings["post_s"] = time.perf_counter() - t1
        result.wall_time_s = time.perf_counter() - wall0
        result.metadata["timings_s"] = dict(self.timings)
        result.metadata["code_version"] = code_version()
        return result

    # ------------------------------------------------------------------ post-processing
    def _post_process(self, system, hist, q_static, qw_static) -> RunResult:
        c = self.case
        model = self.wheelset
        t = hist.time_s
        x = system.x0_m + system.speed_m_per_s * t
        qw = hist.wheel_coordinates
        e = hist.contact_coordinates[:, :2]
        irr = self.excitation.irregularity
        r = np.column_stack([irr.r(x, "left"), irr.r(x, "right")])
        tang = self._tangential_histories(system, hist, t, qw)
        # with tangential contact the normal force (along the contact normal) is the kernel's
        F = system.contacts.force_history(x, e, r) if tang is None else tang["normal_force_n"]
        Xw = np.vstack([np.asarray(model.point_modes[f"contact_{s}"])[2] for s in ("left", "right")])
        w_wheel = qw @ Xw.T
        w_rail = w_wheel - e  # e = wheel - rail displacement under the contact
        section = model.sections[0] if model.sections else None
        stress = sigma_static = angles = qs_amp = qs_static = None
        omega = system.omega_rad_per_s
        if section is not None:
            S = np.asarray(section.stress_modes_pa)
            angles = np.asarray(section.angles_rad)
            # + Omega^2 x the centrifugal static correction beyond the kept modes (constant at the
            # reference spin; a free spin perturbs Omega by ~1e-5)
            centrifugal = centrifugal_correction_pa(model, omega)
            qs_amp, qs_static = self._quasi_static_amplitude(system, section, t, qw, qw_static, F, q_static, tang)
            if c.wheelset_model == "rigid":
                # the rigid modes carry no strain: the axle stress of a rigid wheelset is the design
                # calculation's beam statics from the run's own forces (app.post.quasi_static)
                stress = qsm.field_from_amplitude(qs_amp, angles) + centrifugal
                sigma_static = qsm.field_from_amplitude(qs_static, angles)[0] + centrifugal
            else:
                stress = qw @ S.T + centrifugal
                sigma_static = S @ qw_static + centrifugal
        exc = self.excitation
        kg = bool(c.wheelset.geometric_stiffness)
        f_eu, _ = eulerian_frequencies_hz(model, omega, with_geometric=kg)
        meta = {
            "solver": hist.solver_statistics,
            "time_step_s": self.solver.time_step_s,
            "n_wheelset_modes": model.n_modes,
            "wheel_residual_flexibility_m_per_n": list(self.wheel_residual_flexibility_m_per_n),
            "n_track_coordinates": [tr.n_coordinates for tr in self.tracks],
            "excitation": exc.description,
            "resonances_hz": _resonances(model, omega, self.tracks, kg),
            "eulerian_frequencies_hz": [float(v) for v in f_eu[:40]],
            "static_contact_force_n": [float(v) for v in q_static],
            # echoed into summary.json (app.post.results.SUMMARY_METADATA_KEYS)
            "iso3095_beyond_range": exc.iso3095_beyond_range, "iso3095_rule_applied": exc.iso3095_rule_applied,
            "iso3095_level_db": exc.iso3095_level_db,
            "track_support_preset": support_preset_name(self.tracks[0].params),
            "centrifugal_correction_mpa": None if section is None else float(np.mean(centrifugal)) / 1e6,
            "stress_model": None if section is None else (
                "quasi-static beam statics (rigid wheelset)" if c.wheelset_model == "rigid" else "modal (Eulerian)"),
            "tangential_model": c.tangential.tangential,
            "tangential": c.tangential.to_dict() | {
                "rail_f_max_hz": {d: self.tracks[0].params.f_max_for(d) for d in self.tracks[0].params.directions},
                "static_contact_state": None if getattr(system, "static_contact_state", None) is None else
                system.static_contact_state.tolist()},
            "resolved": self.resolved.to_dict(),
            "run_key": self.resolved.key(),
        }
        return RunResult(
            time_s=t, travelled_distance_m=x, contact_force_n=F, wheel_displacement_m=w_wheel,
            rail_displacement_m=w_rail, irregularity_m=r, section_stress_pa=stress, section_angles_rad=angles,
            omega_rad_per_s=float(omega), speed_m_per_s=float(system.speed_m_per_s), q_static_n=np.asarray(q_static),
            sigma_static_pa=sigma_static, case=c.data, metadata=meta, seed=exc.seed,
            n_steps=hist.n_steps, wheelset_model=c.wheelset_model, excitation_type=exc.type,
            excitation_frequency_hz=exc.excitation_frequency_hz, corrugation_depth_pp_m=exc.corrugation_depth_pp_m,
            analysis_start_m=system.x0_m + float(c.run.run_in_m),
            section_name=section.name if section is not None else "",
            modal_coordinates=qw if c.outputs.save_modal_coordinates else None,
            material_point_angle_rad=c.outputs.material_point_angle_rad,
            quasi_static_stress_amplitude_pa=qs_amp, quasi_static_static_amplitude_pa=qs_static,
            **({} if tang is None else {k: v for k, v in tang.items() if k != "normal_force_n"}))

    def _tangential_histories(self, system, hist, t, qw) -> dict | None:
        """With tangential contact: the recorded kernel state as histories (normal force N, the
        creep forces on the wheel in the contact frame Fx (longitudinal), Fy (lateral), the
        spin moment, the creepages) and the torsional shear stress at the section, tau = T r / J
        with the section torque from the free body of the outboard part
        (app.post.stresses.section_torque_n_m); None without."""
        st = getattr(hist, "contact_state", None)  # an injected solver's history may not have it
        if st is None:
            return None
        model, c = self.wheelset, self.case
        out = {"normal_force_n": st[:, :, 0], "longitudinal_force_n": st[:, :, 1], "lateral_force_n": st[:, :, 2],
               "spin_moment_n_m": st[:, :, 3], "longitudinal_creepage": st[:, :, 4], "lateral_creepage": st[:, :, 5],
               "spin_creepage_per_m": st[:, :, 6]}
        if model.sections:
            sec = model.sections[0]
            k = 1 if sec.y_m >= 0 else 0  # the wheel on the section's side (contact_right at +y)
            name = ("contact_left", "contact_right")[k]
            if np.sign(float(model.points_m[name][1])) != (1.0 if sec.y_m >= 0 else -1.0):
                raise AssertionError("the outboard wheel of the section is not on its side")
            R = c.contact.wheel_rolling_radius_m
            axis = np.asarray(model.nodal_diameters) == 0  # rigid spin and torsion: u_x = -R phi at the tread
            phi = -(qw[:, axis] @ np.asarray(model.point_modes[name], float)[0, axis]) / R
            part = qsm.outboard_part(c.geometry, sec.y_m)
            torque = stm.section_torque_n_m(st[:, k, 1], phi, t, R, 2.0 * part.k_kg_m2)
            inner = min((b.r0 for b in c.geometry.blocks() if b.y0 <= sec.y_m <= b.y1
                         and abs(b.r1 - sec.radius_m) < 1e-9), default=0.0)
            out["torsional_shear_stress_pa"] = stm.torsional_shear_stress_pa(torque, sec.radius_m, inner)
        return out

    def _quasi_static_amplitude(self, system, section, t, qw, qw_static, F, q_static, tang=None):
        """Quasi-static stress amplitude A(t) (Pa) and its static value from the run's contact and
        journal forces and the rigid-body inertia (app.post.quasi_static). With tangential contact
        (``tang``: the contact histories) F and q_static are normal forces along the contact
        normal: they and the lateral creep forces are resolved into vertical and lateral forces,
        and the lateral ones bend the axle through the contact's depth below its axis."""
        c, model = self.case, self.wheelset
        depth = -float(np.asarray(model.points_m["contact_right"])[2])
        statics = qsm.BeamStatics(part=qsm.outboard_part(c.geometry, section.y_m), mass_kg=model.mass_kg,
                                  roll_inertia_kg_m2=float(np.asarray(model.inertia_kg_m2)[0, 0]),
                                  contact_y_m=c.geometry.contact_y_m, journal_y_m=c.geometry.journal_centre_y_m,
                                  section_radius_m=section.radius_m, gravity_m_per_s2=c.vehicle.gravity_m_per_s2,
                                  contact_depth_m=depth)
        Y = Y_static = None
        q_static = np.asarray(q_static, float)[None, :]
        if tang is not None:
            side = system.tangential["side"]  # s_k = sign of the contact's y (the kernel's own)
            delta = c.tangential.contact_angle_rad
            F, Y = qsm.wheelset_axes_forces(F, tang["lateral_force_n"], side, delta)
            settled = system.static_contact_state  # (2, 8): N, F_x, F_y, M_z per contact at rest
            q_static, Y_static = qsm.wheelset_axes_forces(settled[:, 0], settled[:, 2], side, delta)
        Xj = np.vstack([np.asarray(model.point_modes[f"journal_{s}"])[2] for s in ("left", "right")])
        susp = c.vehicle.suspension
        P0 = system.operators.journal_force_n
        P = qsm.journal_forces_n(qw @ Xj.T, t, Xj @ qw_static, P0, susp.vertical_stiffness_n_per_m,
                                 susp.vertical_damping_n_s_per_m)
        amp = statics.stress_amplitude_pa(statics.bending_moment_n_m(F, P, Y))
        static = statics.stress_amplitude_pa(statics.bending_moment_n_m(q_static, [[P0, P0]], Y_static))
        return amp, float(static[0])


def _resonances(model, omega, tracks, with_geometric: bool = True) -> dict:
    """Named resonance frequencies (Hz) to mark on spectra: the wheelset's first two bending
    pairs at the run's spin speed (backward / forward branches; with K_g as the run) and the
    track's vertical pinned-pinned frequency."""
    out = {}
    if model.n_modes > model.n_rigid:
        for i, (bwd, fwd) in enumerate(bending_frequencies_hz(model, omega, with_geometric)[:2]):
            out[f"bending {i + 1} backward"] = float(bwd)
            out[f"bending {i + 1} forward"] = float(fwd)
    out["pinned-pinned"] = float(pinned_pinned_frequency_hz(tracks[0].params, "vertical"))
    return out
