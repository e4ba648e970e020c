"""Run the fuzz tests (every ``tests/test_fuzz_*.py``) for a long run and print a summary.

    python scripts/fuzz.py --examples 10000 [--only scenario] [pytest args...]

Each fuzz test runs under the hypothesis profile ``long`` (tests/conftest.py) with ``N``
examples; the summary gives, per test, the examples run, the failures and the wall time, and the
machine. A failing example is printed by hypothesis with the ``@reproduce_failure`` blob that
replays it. Exit code 0 when nothing failed.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_GENERATE = re.compile(
    r"during generate phase[^\n]*\n(?:[^\n]*\n)*?[^\n]*?(\d+) passing, (\d+) failing, and \d+ invalid"
)
_ERRORS = re.compile(r"Found (\d+) distinct error")


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.system()} {platform.release()}, {cpu}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--examples", type=int, default=10000, help="examples per fuzz test")
    ap.add_argument("--only", action="append", default=[], help="run tests/test_fuzz_ONLY.py")
    args, extra = ap.parse_known_args(argv)
    if args.examples < 1:
        ap.error("--examples: expected an integer >= 1")
    files = sorted((ROOT / "tests").glob("test_fuzz_*.py"))
    if args.only:
        files = [f for f in files if f.stem.removeprefix("test_fuzz_") in args.only]
    if not files:
        ap.error("no tests/test_fuzz_*.py to run")
    env = dict(os.environ, HYPOTHESIS_PROFILE="long", TDSMC_FUZZ_EXAMPLES=str(args.examples))
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT / "src")] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    rows, any_failed = [], False
    for f in files:
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:randomly", "-p", "no:cacheprovider",
               "--rootdir", str(ROOT), "-c", str(ROOT / "pyproject.toml"),
               "--hypothesis-show-statistics", str(f), *extra]  # fmt: skip
        t0 = time.perf_counter()
        # run from a scratch folder: MuJoCo writes MUJOCO_LOG.TXT into the working directory
        with tempfile.TemporaryDirectory(prefix="tdsmc-fuzz-") as cwd:
            proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        out = proc.stdout + proc.stderr
        # examples of the generate phase (the shrink and explain phases replay failures)
        passing = failing = 0
        for m in _GENERATE.finditer(out):
            passing += int(m[1])
            failing += int(m[2])
        errors = sum(int(m[1]) for m in _ERRORS.finditer(out))
        failed_tests = len(re.findall(r"^FAILED ", out, flags=re.M))
        ok = proc.returncode == 0
        any_failed |= not ok
        rows.append((f.name, passing + failing, errors, failed_tests, wall, ok))
        sys.stdout.write(out if not ok else "")
        events = re.findall(r"^\s+\* (\d+\.?\d*%, .+)$", out, flags=re.M)
        if events:
            print(f"{f.name} events: " + "; ".join(events))
    print(f"\nfuzz run: {args.examples} examples per test; {_machine()}")
    print("examples: test cases run in hypothesis' generate phase, summed over the file's tests;")
    print("errors: distinct failures hypothesis found (each printed above with its reproducer)")
    print(f"{'file':<28} {'examples':>9} {'errors':>7} {'failed tests':>13} {'wall':>9}")
    for name, n, errors, failed_tests, wall, ok in rows:
        flag = "" if ok else "  FAILED"
        print(f"{name:<28} {n:>9} {errors:>7} {failed_tests:>13} {wall:>8.1f}s{flag}")
    return 1 if any_failed else 0


if __name__ == "__main__":
    sys.exit(main())
