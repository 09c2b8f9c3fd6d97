"""Command-line edge: argument parsing, the single error edge (``main``) and one module per
command. Physics modules never import this package.

One BLAS thread per process, set here before numpy loads (a value already in the environment
wins): the run's matrices are small (rail rows of ~500 coordinates, 202 x 202 eigenproblems, the
720-point stress products), a sweep already runs one process per core, and on this 2-core
machine shared with other jobs OpenBLAS's second thread made the reference run slower (whole
process cpu 0.74, wall 0.79 with one thread; benchmarks/README.md). Results are the same up to
BLAS summation order."""
import os as _os

_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
