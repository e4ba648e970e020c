"""Time per run against the run's duration and the RK4 substeps per sample.

    python benchmarks/bench_scaling.py [--controller proposed] [--durations 5,20,80]
                                       [--substeps 1,2,4,8]

The paper scenario with ``time.duration_s`` set to each duration (RMSE window [2 s, end]) and
each number of substeps, closed-form plant: wall time of ``simulate`` (best and median of
repeats after a warm-up, so the reference and the disturbance table of each scenario are
cached, as for every run but the first of a scenario) and the time per control step; per
duration, the time per RK4 substep and per step without the plant, from the straight line
through the smallest and largest substeps. The first (cold) run of each scenario and substeps
is printed too: it computes the reference trajectory and the disturbance table.
"""

from __future__ import annotations

import argparse
import time

from _common import best_median, print_header, repeat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--durations", default="5,20,80")
    ap.add_argument("--substeps", default="1,2,4,8")
    args = ap.parse_args()
    durations = [float(x) for x in args.durations.split(",")]
    substeps = [int(x) for x in args.substeps.split(",")]

    from tdsmc.scenario import Scenario
    from tdsmc.sim import simulate

    print_header(f"bench_scaling: paper scenario, {args.controller!r}, closed-form plant")
    simulate(Scenario().with_overrides({"time.duration_s": 1.0,
                                        "metrics.rmse_window_s": [0.0, 1.0]}),
             args.controller)  # compile / load the kernels  # fmt: skip
    print(f"{'duration':>8s} {'substeps':>8s} {'samples':>8s} {'cold run':>10s} {'best':>10s}"
          f" {'median':>10s} {'per step':>9s}")  # fmt: skip
    for d in durations:
        sc = Scenario().with_overrides({"time.duration_s": d, "metrics.rmse_window_s": [2.0, d]})
        bests = {}
        for s in substeps:
            t0 = time.perf_counter()
            simulate(sc, args.controller, substeps=s)
            cold = time.perf_counter() - t0
            n = 3 if d * s > 200 else 7
            best, med = best_median(
                repeat(lambda sc=sc, s=s: simulate(sc, args.controller, substeps=s), n)
            )
            bests[s] = best
            print(f"{d:6.0f} s {s:8d} {sc.n_steps:8d} {cold * 1e3:7.1f} ms {best * 1e3:7.1f} ms"
                  f" {med * 1e3:7.1f} ms {best / sc.n_steps * 1e6:6.2f} us")  # fmt: skip
        lo, hi = min(bests), max(bests)
        if hi > lo:
            per_sub = (bests[hi] - bests[lo]) / ((hi - lo) * sc.n_steps)
            rest = bests[lo] / sc.n_steps - lo * per_sub
            print(f"{'':8s} -> per RK4 substep {per_sub * 1e6:.3f} us; controller, loop and "
                  f"Python overhead {rest * 1e6:.3f} us per step")  # fmt: skip


if __name__ == "__main__":
    main()
