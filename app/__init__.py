"""axlestress application layer: track, contact, irregularities, coupled Exudyn simulation,
post-processing, results I/O and the command line.

One BLAS thread per process, set on import of this package when numpy is not loaded yet (a
value already in the environment wins): the run's matrices are small (rail rows of ~500
coordinates, 202 x 202 eigenproblems, the 720-point stress products), a sweep runs one process
per core, and on the project's 2-core machine shared with other jobs OpenBLAS's second thread
made single calls up to 30 times slower (a 202 x 202 eig 0.5 s instead of 0.017 s, the build
0.9 s instead of 0.23 s) and the reference run's whole process cpu 0.74, wall 0.79 with one
thread (benchmarks/README.md). Results are the same up to BLAS summation order."""
import os as _os
import sys as _sys

if "numpy" not in _sys.modules:
    _os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
