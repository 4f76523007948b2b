"""Shared timing helpers for the benchmark scripts (one core, median of repeats)."""
import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")  # "one core": set before numpy loads BLAS

import time  # noqa: E402

import numpy as np  # noqa: E402

try:  # pin BLAS also if it was loaded before the environment took effect
    from threadpoolctl import threadpool_limits
    BLAS_LIMIT = threadpool_limits(1)
except ImportError:  # pragma: no cover - optional
    BLAS_LIMIT = None


def median_time(fn, repeat: int = 30, warmup: int = 2) -> float:
    """Median wall time of ``fn()`` [s] over ``repeat`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))
