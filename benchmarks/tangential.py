"""Tangential contact on vs off: k_Q, k_sigma, creep-force maxima and run time (issue 12).

    python benchmarks/tangential.py [--repeat 2]

Runs the reference case (cases/harmonic_60mm.toml = cases/default.toml) and the wheel flat
(cases/wheelflat_50mm.toml) with ``contact.tangential = "none"`` and ``"fastsim"`` in one process,
interleaved (the machine is shared: ratios within one process are what is comparable), with
transient creep (the default) and with the steady law (``contact.creep_relaxation = "none"``, at
the smaller step it needs), plus the reference case with a 2 x 2 FASTSIM grid, whose time against the 12 x 12 default bounds the cost
of the FASTSIM evaluation itself. The shared test models (tests/coupled_support.py) are used, so
the numbers are those of the default models. Prints one JSON line per run.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]


def run(case_file: str, overrides: list) -> dict:
    import coupled_support as cs
    from app.config.case import load_case
    from app.coupled.simulation import Simulation

    case = load_case(ROOT / case_file, overrides + ["outputs.plots=false"])
    track = cs.case_track_model(case)
    sim = Simulation(case, wheelset_model=cs.wheelset_model(), track_models=[track] if case.symmetric else [track] * 2)
    res = sim.run()
    s = res.summary()
    keys = ("k_q", "k_sigma", "q_max_n", "sigma_max_mpa", "tangential_model", "lateral_force_max_n",
            "longitudinal_force_max_n", "torsional_shear_max_mpa", "n_steps")
    return {"case": case_file, "overrides": overrides, **{k: s.get(k) for k in keys},
            "dynamic_s": res.metadata["timings_s"]["dynamic_s"], "static_s": res.metadata["timings_s"]["static_s"],
            "build_s": res.metadata["timings_s"]["build_s"]}


#: the step the steady creep law (contact.creep_relaxation = "none") needs per case (its creep
#: damping's rate grows like 1 / V; the step check's bound less a margin)
STEADY_CREEP_STEP_S = {"cases/harmonic_60mm.toml": 3.8e-5, "cases/wheelflat_50mm.toml": 8e-6}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cases", nargs="*", default=["cases/harmonic_60mm.toml", "cases/wheelflat_50mm.toml"])
    args = ap.parse_args()
    for _ in range(args.repeat):
        for case in args.cases:
            steady_step = STEADY_CREEP_STEP_S.get(case)
            variants = [["contact.tangential='none'"], ["contact.tangential='fastsim'"]]
            if steady_step is not None:
                variants.append(["contact.creep_relaxation='none'", f"solver.time_step_s={steady_step}"])
            for extra in variants:
                print(json.dumps(run(case, extra)), flush=True)
        if "cases/harmonic_60mm.toml" in args.cases:
            print(json.dumps(run("cases/harmonic_60mm.toml", ["contact.fastsim_grid=[2, 2]"])), flush=True)


if __name__ == "__main__":
    main()
