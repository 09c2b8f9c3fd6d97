"""Benchmark: build the default wheelset modal model (100 modes) from scratch and from cache.

    python benchmarks/wheelset_modal_model.py [--modes N] [--element-size H]

Prints the time of each stage (mesh, each operator's assembly, eigen-solve, projections, stress
modes, static stress) and of a cache load. Uses a private temporary cache directory.
"""
import argparse
import os
import platform
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from fe_import.analysis import build_modal_model  # noqa: E402
from fe_import.geometry import WheelsetGeometry  # noqa: E402


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--modes", type=int, default=100)
    p.add_argument("--element-size", type=float, default=None)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        m = build_modal_model(WheelsetGeometry(), n_modes=a.modes, element_size_m=a.element_size, cache_dir=d)
        t_build = time.perf_counter() - t0
        t0 = time.perf_counter()
        m2 = build_modal_model(WheelsetGeometry(), n_modes=a.modes, element_size_m=a.element_size, cache_dir=d)
        t_load = time.perf_counter() - t0
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}")
    md = m.metadata
    print(f"mesh: {md['n_elements']} ElementQuad2 cells, {md['n_dofs_per_harmonic']} dofs per harmonic, "
          f"harmonics solved {md['harmonics_solved']}")
    for k, v in md["timings_s"].items():
        print(f"  {k:28s} {v:8.3f} s")
    print(f"from scratch (total)           {t_build:8.3f} s")
    print(f"from cache                     {t_load:8.3f} s")
    print(f"modes kept {m.n_modes}, highest {m.frequencies_hz[-1]:.1f} Hz; mass {m.mass_kg:.2f} kg")
    st = md["static_stress"]
    for name, s in st.items():
        print(f"static stress {name}: full FE {s['full_fe_amplitude_mpa']:.3f} MPa, "
              f"modal {s['modal_amplitude_mpa']:.3f} MPa")
    assert m2.n_modes == m.n_modes


if __name__ == "__main__":
    main()
