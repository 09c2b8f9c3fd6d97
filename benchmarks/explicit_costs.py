"""Where the time of an explicit (RK44) step goes on the reference case, as ratios in one run.

    python benchmarks/explicit_costs.py [--steps 600] [--repeat 3]

Builds the force-coupled reference system once and integrates ``--steps`` steps of 5.3e-5 s from
its static state per variant (best of ``--repeat``, variants interleaved so that the shared
machine's load hits them alike):

* ``full``: the default path (rows once per step, interpolated for the inner stages; compiled
  force law, r and c tabulated on the half-step grid, the state read as numpy from Exudyn's
  current configuration);
* ``geometry-per-stage``: r(x) and c(x) evaluated by the scalar Python path at each new stage time;
* ``q-from-list``: the state converted from the user function's list argument q;
* ``rows-per-stage``: the rail row evaluated at every distinct stage time (the former default;
  the lever "rail row once per step, not per stage" is ``full`` against this);
* ``uf-zero``: the contact user function returns zeros without any work (the cost of Exudyn
  calling Python with the 726 coordinates, q and q_t as lists, and taking the result back);
* ``linear``: no contact object at all (Exudyn's own RK44 on the linear objects);
* ``linear-dense-wheel``: as ``linear`` with the wheel matrices passed dense instead of sparse.

Also prints the micro-costs of the per-stage pieces (row kernel, force kernel, list conversion).
"""
from __future__ import annotations

import argparse
import platform
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def build(case, sim, variant):
    import app.coupled.system_explicit as se

    orig_contact, orig_linear = se._add_contact_object, se._add_linear_object
    if variant.startswith("linear"):
        se._add_contact_object = lambda mbs, system, nodes: -1
    if variant == "linear-dense-wheel":
        def dense_first(mbs, node, mass, damping, stiffness, force=None, _n=[0]):
            from exudyn.itemInterface import ObjectGenericODE2
            if _n[0] == 0:
                _n[0] += 1
                return mbs.AddObject(ObjectGenericODE2(nodeNumbers=[node], massMatrix=np.asarray(mass.toarray()),
                                                       stiffnessMatrix=np.asarray(stiffness),
                                                       dampingMatrix=np.asarray(damping),
                                                       forceVector=np.asarray(force)))
            return orig_linear(mbs, node, mass, damping, stiffness, force)
        se._add_linear_object = dense_first
    try:
        system = sim.build()
    finally:
        se._add_contact_object, se._add_linear_object = orig_contact, orig_linear
    if variant == "uf-zero":
        zero = np.zeros(system.n_coordinates)
        system.mbs.SetObjectParameter(system.contact_object, "forceUserFunction", lambda m, t, i, q, qt: zero)
    if variant == "q-from-list":
        from app.coupled.contact_kernels import contact_forces
        out, F, wt = np.zeros(system.n_coordinates), np.zeros(2), np.asarray(system.wheel_track)
        CH = system.contacts.hertz_constant_n_per_m1_5

        def from_list(m, t, i, q, qt):
            rows, r, c = system.stage_state(t)
            return contact_forces(np.asarray(q, float), system.n_wheel, system.wheel_rows, rows, wt, r, c, CH, out, F)
        system.mbs.SetObjectParameter(system.contact_object, "forceUserFunction", from_list)
    system.rows_per_step = variant != "rows-per-stage"
    return system


def time_variant(system, steps, h, variant):
    from app.coupled.solver import explicit_settings
    import exudyn as exu

    mbs = system.mbs
    system.set_time_grid(h, None if variant == "geometry-per-stage" else steps)
    mbs.SetPreStepUserFunction(lambda m, t: True)
    s = explicit_settings(h, steps)
    t0 = time.perf_counter()
    mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.RK44)
    return (time.perf_counter() - t0) / steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--time-step-s", type=float, default=5.3e-5)
    args = ap.parse_args(argv)
    from app.config.case import load_case
    from app.coupled.simulation import Simulation
    from app.coupled.contact_kernels import contact_forces

    case = load_case(Path(__file__).resolve().parent.parent / "cases" / "harmonic_60mm.toml",
                     ["run.run_in_m=1", "run.length_m=2", "solver.scheme=rk44", "outputs.plots=false"])
    sim = Simulation(case)
    variants = ["full", "rows-per-stage", "geometry-per-stage", "q-from-list", "uf-zero", "linear",
                "linear-dense-wheel"]
    systems = {v: build(case, sim, v) for v in variants}
    best = {v: np.inf for v in variants}
    for _ in range(args.repeat):
        for v in variants:
            best[v] = min(best[v], time_variant(systems[v], args.steps, args.time_step_s, v))
    print(f"machine: {platform.node()} {platform.machine()}, python {platform.python_version()}, "
          f"{time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC; RK44, h = {args.time_step_s:g} s, "
          f"{args.steps} steps, best of {args.repeat}")
    ref = best["full"]
    for v in variants:
        print(f"  {v:20s} {best[v] * 1e3:7.3f} ms per step  ({best[v] / ref:.3f} of full)")
    system = systems["full"]
    N = system.n_coordinates
    out = np.zeros(N)
    fn = system.row_functions[0]
    q = 1e-6 * np.random.default_rng(0).normal(size=N)
    ql = q.tolist()
    rows, r, c = system.stage_state(0.0)
    wt = np.asarray(system.wheel_track)
    n = 3000
    items = {
        "rail row kernel": lambda: fn(1.234, out),
        "irregularity + flexibility": lambda: system.contacts.geometry(float(np.random.rand())),
        "np.asarray(q list)": lambda: np.asarray(ql, float),
        "contact force kernel": lambda: contact_forces(q, system.n_wheel, system.wheel_rows, rows, wt, r, c,
                                                       1e11, out, np.zeros(2)),
    }
    for name, f in items.items():
        f()
        print(f"  {name:28s} {timeit.timeit(f, number=n) / n * 1e6:7.2f} us per call")


if __name__ == "__main__":
    main()
