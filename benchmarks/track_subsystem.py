"""Benchmark: build time of the track subsystem and cost per step of the linear track in Exudyn.

Variants: basis (physical / cyclic DFT sleepers) x storage (dense / sparse, with the matching
system solver EXUdense / EigenSparse), for several f_max (mode counts). Each run integrates the
linear track alone (constant point load through forceVector, generalized-alpha, modified
Newton) for N steps of h = 1e-5 s; and, for the default variant, with the moving-load Python
user function (app.moving_load). Run: python benchmarks/track_subsystem.py [--steps N]
"""
from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def run(f_max, basis, storage, steps, h=1e-5):
    import exudyn as exu

    from app.track import TrackParameters, build_track
    from app.track_exudyn import add_track_to_exudyn, recommended_solver_settings

    t0 = time.perf_counter()
    track = build_track(TrackParameters(f_max_hz=f_max))
    if basis == "cyclic":
        track.cyclic_blocks
    t1 = time.perf_counter()
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    hd = add_track_to_exudyn(mbs, track, basis=basis, storage=storage,
                             force_vector=track.rail_displacement_rows(0.3)[0] * -60e3)
    mbs.Assemble()
    t2 = time.perf_counter()
    ss = exu.SimulationSettings()
    recommended_solver_settings(ss, storage)
    ss.timeIntegration.numberOfSteps = steps
    ss.timeIntegration.endTime = steps * h
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.newton.useModifiedNewton = True
    ss.timeIntegration.reuseConstantMassMatrix = True
    ss.solution.file.write = False
    ss.show.computationTime = False
    t3 = time.perf_counter()
    exu.SolveDynamic(mbs, ss)
    t4 = time.perf_counter()
    return dict(n=hd.n_coordinates, modes=track.n_modes["vertical"], build_s=t1 - t0, exudyn_add_s=t2 - t1,
                step_us=(t4 - t3) / steps * 1e6)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    a = ap.parse_args()
    import exudyn
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, exudyn {exudyn.__version__}, numpy {np.__version__}")
    print("| f_max (Hz) | vertical modes | coordinates | basis | storage | build_track (s) | add+Assemble (s) | per step (us) |")
    print("|---|---|---|---|---|---|---|---|")
    for f_max in (3000.0, 6000.0, 10000.0):
        for basis, storage in (("physical", "dense"), ("physical", "sparse"), ("cyclic", "dense"), ("cyclic", "sparse")):
            r = run(f_max, basis, storage, a.steps)
            print(f"| {f_max:.0f} | {r['modes']} | {r['n']} | {basis} | {storage} | {r['build_s']:.2f} | "
                  f"{r['exudyn_add_s']:.2f} | {r['step_us']:.0f} |", flush=True)
    from app.moving_load import run_moving_load
    from app.track import TrackParameters, build_track
    for f_max in (3000.0, 10000.0):
        tr = build_track(TrackParameters(f_max_hz=f_max))
        for basis, storage in (("cyclic", "sparse"), ("physical", "dense")):
            r = run_moving_load(tr, 83.3, distance_m=0.833, time_step_s=1e-5, ramp_time_s=0.0, basis=basis, storage=storage)
            print(f"moving load (Python user function), f_max {f_max:.0f}, {basis}/{storage}: "
                  f"{r.wall_time_s / r.n_steps * 1e6:.0f} us per step ({r.n_steps} steps)", flush=True)


if __name__ == "__main__":
    main()
