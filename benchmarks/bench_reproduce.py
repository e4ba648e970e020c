"""Target 3: `tdsmc reproduce` end to end (four controllers, both plants, every figure).

    python benchmarks/bench_reproduce.py

Runs the installed `tdsmc reproduce` command as a user would, in a subprocess, three times:
once with an empty numba cache (a fresh TDSMC_CACHE_DIR: "cold", every kernel compiles) and
twice with that cache filled ("warm"). Prints the wall time of each, including interpreter
start-up and imports. Targets: <= 90 s cold, <= 20 s warm.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time

from _common import add_json_argument, print_header, write_json

TARGET_COLD_S = 90.0
TARGET_WARM_S = 20.0


def run(out, env):
    exe = shutil.which("tdsmc") or sys.executable
    cmd = [exe, "reproduce", "--out", out, "--no-progress"]
    if exe == sys.executable:
        cmd = [sys.executable, "-m", "tdsmc.cli", "reproduce", "--out", out, "--no-progress"]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_json_argument(ap, "bench_reproduce")
    args = ap.parse_args()
    print_header("bench_reproduce: tdsmc reproduce, both plants, every figure")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, TDSMC_CACHE_DIR=os.path.join(tmp, "cache"), MPLBACKEND="Agg")
        env.pop("NUMBA_CACHE_DIR", None)
        cold = run(os.path.join(tmp, "cold"), env)
        warm = [run(os.path.join(tmp, f"warm{i}"), env) for i in range(2)]
    print(f"cold (empty numba cache): {cold:6.1f} s   target <= {TARGET_COLD_S:.0f} s: "
          f"{'meets target' if cold <= TARGET_COLD_S else 'MISSES target'}")  # fmt: skip
    best = min(warm)
    print(f"warm (cache filled):      {best:6.1f} s (runs: {', '.join(f'{w:.1f}' for w in warm)})"
          f"   target <= {TARGET_WARM_S:.0f} s: "
          f"{'meets target' if best <= TARGET_WARM_S else 'MISSES target'}")  # fmt: skip
    write_json(args, "bench_reproduce", {"cold_s": cold, "warm_best_s": best, "warm_s": warm})


if __name__ == "__main__":
    main()
