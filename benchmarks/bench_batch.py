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
"""

from __future__ import annotations

import argparse
import gc
import resource
import time

from _common import print_header, repeat, verdict

TARGET_1000_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,2,8,32,128,1000")
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--workers", type=int, default=None, help="default: one per available CPU")
    ap.add_argument("--serial-up-to", type=int, default=32)
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]

    from tdsmc.scenario import Scenario
    from tdsmc.sim import default_workers, simulate, simulate_many

    workers = args.workers or default_workers()
    print_header(f"bench_batch: simulate_many, 20 s paper runs of {args.controller!r}")
    sc = Scenario()
    single = min(repeat(lambda: simulate(sc, args.controller), 7, warmup=2))
    simulate_many([(sc, args.controller)] * 2)  # warm-up of the pool path
    print(f"one run with simulate: {single * 1e3:.1f} ms (best of 7); {workers} worker threads")
    print()
    print(f"{'jobs':>5s} {'wall':>9s} {'per job':>9s} {'jobs/s':>7s} {'speed-up':>9s}"
          f" {'wall, 1 worker':>15s}")  # fmt: skip
    for n in sizes:
        jobs = [(sc, args.controller)] * n
        gc.collect()
        t0 = time.perf_counter()
        res = simulate_many(jobs, n_workers=workers)
        wall = time.perf_counter() - t0
        assert len(res) == n and all(r.ok for r in res)
        del res
        gc.collect()
        serial = ""
        if n <= args.serial_up_to:
            t0 = time.perf_counter()
            res = simulate_many(jobs, n_workers=1)
            serial = f"{time.perf_counter() - t0:13.3f} s"
            del res
            gc.collect()
        line = (f"{n:5d} {wall:7.3f} s {wall / n * 1e3:6.1f} ms {n / wall:7.1f}"
                f" {single * n / wall:8.2f}x {serial:>15s}")  # fmt: skip
        if n == 1000:
            line += f"  target <= {TARGET_1000_S:.0f} s: {verdict(wall <= TARGET_1000_S)}"
        print(line)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    print(f"\npeak resident size of this process: {rss:.2f} GB")


if __name__ == "__main__":
    main()
