"""Shared helpers of the benchmark scripts: machine description and robust timers.

Every script prints the machine it ran on (CPU model, cores, load, versions) and measures with
warm-up runs first (compilation, caches) and then best-of-N and median of N repeats; the best
is the figure least disturbed by other processes, the median says how typical it is.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_lines() -> list[str]:
    import numba
    import numpy

    try:
        n_avail = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        n_avail = os.cpu_count()
    lines = [
        f"machine : {cpu_model()}, {os.cpu_count()} logical CPUs ({n_avail} available)",
        f"system  : {platform.system()} {platform.release()}",
        f"python  : {platform.python_version()}  numpy {numpy.__version__}  "
        f"numba {numba.__version__}",
    ]
    try:
        import mujoco

        lines[-1] += f"  mujoco {mujoco.__version__}"
    except ImportError:  # pragma: no cover
        pass
    try:
        load = " ".join(f"{x:.2f}" for x in os.getloadavg())
        lines.append(f"load    : {load} (1, 5, 15 min averages at start)")
    except OSError:  # pragma: no cover
        pass
    return lines


def print_header(title: str) -> None:
    print(title)
    print("=" * len(title))
    for line in machine_lines():
        print(line)
    print()


def repeat(fn: Callable[[], object], n: int, warmup: int = 1) -> list[float]:
    """Wall-clock seconds of ``n`` calls of ``fn`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def best_median(ts: list[float]) -> tuple[float, float]:
    return min(ts), statistics.median(ts)


def verdict(ok: bool) -> str:
    return "meets target" if ok else "MISSES target"
