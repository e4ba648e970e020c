"""Shared helpers of the benchmark scripts: machine description and robust timers.

Every script prints the machine it ran on (CPU model, cores, load, versions) and measures with
warm-up runs first (compilation, caches) and then best-of-N and median of N repeats; the best
is the figure least disturbed by other processes, the median says how typical it is.
"""

from __future__ import annotations

import json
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


#: where each benchmark writes its figures as JSON (read by scripts/readme_numbers.py)
RESULTS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


def add_json_argument(ap, name: str) -> None:
    """``--json PATH`` (default benchmarks/results/<name>.json) and ``--no-json``."""
    ap.add_argument(
        "--json",
        default=os.path.join(RESULTS_DIR, f"{name}.json"),
        help="write the figures here as JSON (default: %(default)s)",
    )
    ap.add_argument("--no-json", action="store_true", help="do not write the JSON file")


def write_json(args, name: str, figures: dict) -> None:
    """The figures with the machine they were measured on, written atomically (strict JSON)."""
    if getattr(args, "no_json", False):
        return
    try:
        load = list(os.getloadavg())
    except OSError:  # pragma: no cover
        load = None
    payload = {
        "benchmark": name,
        "machine": machine_lines(),
        "cpu": cpu_model(),
        "logical_cpus": os.cpu_count(),
        "load_1_5_15_min_at_end": load,
        "unix_time": time.time(),
        "figures": figures,
    }
    path = args.json
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    text = json.dumps(payload, indent=1, allow_nan=False) + "\n"  # strict: fails before any file
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)
    print(f"figures written to {path}")
