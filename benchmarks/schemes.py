"""Dynamic schemes on the reference case: cost and accuracy as ratios measured in one run (issue 14).

    python benchmarks/schemes.py [--run-in-m 1] [--length-m 2] [--variants ga,ga/2,ga/4,rk44,...]

Each variant runs the same case (harmonic 60 mm, 10 x ISO 3095, 300 km/h, flexible wheelset with
the default static correction, shortened) with shared models; printed: k_Q, k_sigma, Q_max, the
difference of each against the converged value and the dynamic wall time relative to
generalized-alpha at h = 2.5e-5 s, the cost per step, the Newton iterations (generalized-alpha) or
force evaluations (RK44) per step and the run's wall time (models from cache, build, static,
dynamic, post-processing; no Python start-up). The converged value is the Richardson extrapolation of
generalized-alpha from h/2 and h/4 (second order: X = X(h/4) + (X(h/4) - X(h/2)) / 3) when both
are among the variants, else the finest generalized-alpha run (else the finest run). Also printed:
k_Q and k_sigma from the plain sample maxima, beside the sub-sample estimates the summary uses
(app.post.peaks), to show what the estimate buys at each step.

Variant names: ``ga`` (h = 2.5e-5 s), ``ga/2``, ``ga/4``, ``rk44`` (2.5e-5 s), ``rk44@4e-5``,
... (scheme@time step); a suffix ``+rows-per-step`` evaluates the rail rows once per step and
interpolates them linearly in time for the inner stages (``solver.rail_rows_once_per_step``, the
default since 2026-12-15), ``+rows-per-stage`` evaluates them at every stage time (the former
default). ``--set`` applies case overrides to
every variant (e.g. ``--set track.f_max_hz=10000``, the track before issue 14's second round; the
default track is 8 kHz, on which RK44 is stable up to 5.48e-5 s, at 10 kHz up to 4.38e-5 s). To
hold variants on one track against the converged value of another, pass that value with
``--reference k_Q,k_sigma,Q_max`` (benchmarks/README.md lists them for three cases).
"""
from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

H = 2.5e-5
DEFAULT = "ga,ga/2,ga/4,rk44@2.5e-5,rk44@4e-5,rk44@5.3e-5,rk44@5.3e-5+rows-per-stage"


def parse_variant(name: str):
    name = name.removesuffix("+rows-per-step").removesuffix("+rows-per-stage")
    if name.startswith("ga"):  # generalized-alpha at H / divisor
        div = float(name.split("/")[1]) if "/" in name else 1.0
        return "generalized_alpha", H / div
    scheme, _, h = name.partition("@")
    return scheme, float(h) if h else H


def run_variant(name, run_in_m, length_m, tracks, extra=(), case_file="harmonic_60mm.toml"):
    from app.config.case import load_case
    from app.coupled.simulation import Simulation
    from app.post.results import summarise

    rows = {"+rows-per-step": ["solver.rail_rows_once_per_step=true"],
            "+rows-per-stage": ["solver.rail_rows_once_per_step=false"]}
    rows = next((v for k, v in rows.items() if name.endswith(k)), [])
    scheme, h = parse_variant(name)
    case = load_case(Path(__file__).resolve().parent.parent / "cases" / case_file,
                     [f"run.run_in_m={run_in_m}", f"run.length_m={length_m}", "outputs.plots=false",
                      f"solver.scheme={scheme}", f"solver.time_step_s={h}"] + list(extra) + rows)
    sim = Simulation(case, track_models=tracks)
    result = sim.run()
    s = summarise(result)
    # the same maxima as the plain sample maximum (before app.post.peaks), to show what the
    # sub-sample estimate buys at each step
    import numpy as np
    m = result.analysis_mask()
    q_sampled = float(result.contact_force_n[m].max())
    mp = result.reported_material_point()
    ks_sampled = s["k_sigma"] * float(np.max(np.abs(mp.stress_pa))) / mp.max_abs_pa if s["k_sigma"] else None
    return {"name": name, "k_q": s["k_q"], "k_sigma": s["k_sigma"], "q_max_n": s["q_max_n"],
            "k_q_sampled": s["k_q"] * q_sampled / s["q_max_n"], "k_sigma_sampled": ks_sampled,
            "dynamic_s": sim.timings["dynamic_s"], "total_s": result.wall_time_s, "steps": result.n_steps,
            "timings": dict(sim.timings), "solver": result.metadata["solver"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-in-m", type=float, default=1.0)
    ap.add_argument("--length-m", type=float, default=2.0)
    ap.add_argument("--variants", default=DEFAULT)
    ap.add_argument("--case", default="harmonic_60mm.toml", help="a file in cases/")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--reference", default="", help="k_Q,k_sigma,Q_max of the converged result (when the "
                    "variants hold no ga/2 and ga/4)")
    args = ap.parse_args(argv)
    from app.config.case import load_case
    from app.coupled.simulation import Simulation

    base = load_case(Path(__file__).resolve().parent.parent / "cases" / args.case, list(args.set))
    tracks = Simulation(base).tracks
    rows = []
    for name in args.variants.split(","):
        t0 = time.perf_counter()
        rows.append(run_variant(name, args.run_in_m, args.length_m, tracks, args.set, args.case))
        print(f"  ran {name} in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    by = {r["name"]: r for r in rows}
    if "ga/2" in by and "ga/4" in by:
        ref = {k: by["ga/4"][k] + (by["ga/4"][k] - by["ga/2"][k]) / 3 for k in ("k_q", "k_sigma", "q_max_n")}
        ref_name = "Richardson(ga/2, ga/4)"
    elif args.reference:
        ref = dict(zip(("k_q", "k_sigma", "q_max_n"), (float(v) for v in args.reference.split(","))))
        ref_name = "--reference"
    else:  # the finest generalized-alpha run, else the finest run
        fine = min([r for r in rows if r["name"].startswith("ga")] or rows, key=lambda r: parse_variant(r["name"])[1])
        ref, ref_name = fine, fine["name"]
    base_time = by["ga"]["dynamic_s"] if "ga" in by else rows[0]["dynamic_s"]  # ratios to ga, else to the first
    print(f"machine: {platform.node()} {platform.machine()}, python {platform.python_version()}, "
          f"{time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC; {args.case}, run {args.run_in_m} m + "
          f"{args.length_m} m")
    print(f"converged reference: {ref_name}: k_Q {ref['k_q']:.5f}, k_sigma {ref['k_sigma']:.5f}, "
          f"Q_max {ref['q_max_n']:.1f} N")
    print("| variant | h (s) | steps | k_Q | dk_Q | k_sigma | dk_sigma | Q_max (N) | dQ_max | dynamic / ga | "
          "per step (ms) | evaluations per step | total (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        d = {k: (r[k] - ref[k]) / ref[k] * 100 for k in ("k_q", "k_sigma", "q_max_n")}
        st = r["solver"]
        ev = st.get("newton_iterations", st.get("force_evaluations", 0)) / r["steps"]
        print(f"| {r['name']} | {parse_variant(r['name'])[1]:.3g} | {r['steps']} | {r['k_q']:.5f} | {d['k_q']:+.3f} % | "
              f"{r['k_sigma']:.5f} | {d['k_sigma']:+.3f} % | {r['q_max_n']:.0f} | {d['q_max_n']:+.3f} % | "
              f"{r['dynamic_s'] / base_time:.3f} | {r['dynamic_s'] / r['steps'] * 1e3:.3f} | {ev:.2f} | "
              f"{r['total_s']:.1f} |")
    print("plain sample maxima (no sub-sample estimate):")
    for r in rows:
        dq = (r["k_q_sampled"] - ref["k_q"]) / ref["k_q"] * 100
        ds = (r["k_sigma_sampled"] - ref["k_sigma"]) / ref["k_sigma"] * 100 if r["k_sigma_sampled"] else float("nan")
        print(f"  {r['name']}: k_Q {r['k_q_sampled']:.5f} ({dq:+.3f} %), k_sigma {r['k_sigma_sampled']:.5f} ({ds:+.3f} %)")
    for r in rows:
        tm = r["timings"]
        print(f"  {r['name']}: " + ", ".join(f"{k} {v:.2f}" for k, v in tm.items()) + f", total {r['total_s']:.2f} s")


if __name__ == "__main__":
    main()
