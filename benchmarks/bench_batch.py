"""Target 4: ``tdsmc.sim.simulate_many`` against the batch size.

    python benchmarks/bench_batch.py [--sizes 1,2,8,32,128,1000] [--controller proposed]
                                     [--workers N] [--serial-up-to 32]

Each batch is N runs of the 20 s paper scenario with one controller (default: the proposed
one, the most expensive), all sharing one scenario object as a parameter study would, run with
the default number of worker threads (one per available CPU) after a warm-up batch. For each
size: wall time, time per job, throughput, and the speed-up over N one-by-one ``simulate``
calls (measured: the single-run time of this process times N); for sizes up to
``--serial-up-to`` also the same batch with ``n_workers=1``. The results are kept until the
batch returns (the API returns them), so the 1000-job batch holds ~4 GB of arrays; the peak
resident size of the process is printed at the end. Target: 1000 runs <= 60 s.

Every result of every timed batch is checked (after the timing) to be bit-identical to the
result of one ``simulate`` call of the same job: every array (q, qd, tau_cmd, tau_applied,
t and the references, and each controller internal) and the status. A mismatch stops the
benchmark with an error. The figures are also written to benchmarks/results/bench_batch.json
(``--json``; read by scripts/readme_numbers.py).
"""

from __future__ import annotations

import argparse
import gc
import resource
import time

import numpy as np

from _common import add_json_argument, print_header, repeat, verdict, write_json

TARGET_1000_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,2,8,32,128,1000")
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--workers", type=int, default=None, help="default: one per available CPU")
    ap.add_argument("--serial-up-to", type=int, default=32)
    add_json_argument(ap, "bench_batch")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]

    from tdsmc.scenario import Scenario
    from tdsmc.sim import default_workers, simulate, simulate_many

    workers = args.workers or default_workers()
    print_header(f"bench_batch: simulate_many, 20 s paper runs of {args.controller!r}")
    sc = Scenario()
    single = min(repeat(lambda: simulate(sc, args.controller), 7, warmup=2))
    one_by_one = simulate(sc, args.controller)  # what every job of every batch must equal
    simulate_many([(sc, args.controller)] * 2)  # warm-up of the pool path
    print(f"one run with simulate: {single * 1e3:.1f} ms (best of 7); {workers} worker threads")
    print()
    print(f"{'jobs':>5s} {'wall':>9s} {'per job':>9s} {'jobs/s':>7s} {'speed-up':>9s}"
          f" {'wall, 1 worker':>15s}")  # fmt: skip
    rows = []
    for n in sizes:
        jobs = [(sc, args.controller)] * n
        gc.collect()
        t0 = time.perf_counter()
        res = simulate_many(jobs, n_workers=workers)
        wall = time.perf_counter() - t0
        check_identical(res, one_by_one, n, "default workers")
        del res
        gc.collect()
        serial = ""
        serial_s = None
        if n <= args.serial_up_to:
            t0 = time.perf_counter()
            res = simulate_many(jobs, n_workers=1)
            serial_s = time.perf_counter() - t0
            serial = f"{serial_s:13.3f} s"
            check_identical(res, one_by_one, n, "1 worker")
            del res
            gc.collect()
        line = (f"{n:5d} {wall:7.3f} s {wall / n * 1e3:6.1f} ms {n / wall:7.1f}"
                f" {single * n / wall:8.2f}x {serial:>15s}")  # fmt: skip
        if n == 1000:
            line += f"  target <= {TARGET_1000_S:.0f} s: {verdict(wall <= TARGET_1000_S)}"
        print(line)
        rows.append({"jobs": n, "wall_s": wall, "wall_1_worker_s": serial_s,
                     "bit_identical_to_one_by_one": True})  # fmt: skip
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    print(f"\npeak resident size of this process: {rss:.2f} GB")
    print("every result of every batch: bit-identical to one simulate() call of the same job")
    write_json(args, "bench_batch", {
        "controller": args.controller,
        "workers": workers,
        "single_run_best_s": single,
        "batches": rows,
        "peak_rss_gb": rss,
    })  # fmt: skip


def check_identical(results, expected, n, what) -> None:
    """Every result equals ``expected`` bit for bit (arrays, internals, status)."""
    if len(results) != n:
        raise SystemExit(f"{what}: {len(results)} results for {n} jobs")
    names = ("t", "q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau_cmd", "tau_applied")
    for k, r in enumerate(results):
        bad = [a for a in names if not np.array_equal(getattr(r, a), getattr(expected, a))]
        if set(r.internals) != set(expected.internals):
            bad.append("internals (keys)")
        else:
            bad += [f"internals[{a}]" for a in r.internals
                    if not np.array_equal(r.internals[a], expected.internals[a])]  # fmt: skip
        if r.status != expected.status or not r.ok:
            bad.append(f"status {r.status!r}")
        if bad:
            raise SystemExit(f"{what}, batch of {n}, job {k}: differs from simulate() in {bad}")


if __name__ == "__main__":
    main()
