"""A 1000-run Monte Carlo of the paper scenario through the study runner, against
``simulate_many`` alone on the same jobs; and the Dask overhead per run.

    python benchmarks/bench_study.py [--samples 250] [--workers N] [--rounds 2] [--dask-samples 25]

The study is ``studies/montecarlo_paper.toml`` (4 controllers x ``--samples`` conditions of the
20 s paper scenario, disturbance amplitudes and inertia scale sampled). Measured, ``--rounds``
times each and interleaved (A B B A ...) so that a change in the machine's load hits both alike:

A. ``simulate_many`` alone on the plan's jobs (pre-flight included, no metrics, no store);
B. ``tdsmc.studies.run_study`` into a fresh folder: planning (every condition pre-flighted),
   the store written once, each condition's runs on the local thread pool with their metrics,
   each row committed in its own transaction.

Printed: each pair and the overhead of B over A in % (target: at most 10 %), the median over
the rounds; ``Result.metrics()`` alone on the results (once); 1000 runs in at most 30 s. Then
the Dask overhead: a ``distributed.LocalCluster`` (127.0.0.1, one single-threaded worker
process per CPU) runs a ``--dask-samples`` study, against the local runner on the same study;
overhead per run = (Dask wall - local wall) / runs (the cluster's start-up excluded).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from _common import add_json_argument, print_header, verdict, write_json

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies" / "montecarlo_paper.toml"


def _study(samples: int):
    from tdsmc.studies import parse_study

    text = STUDY.read_text().replace("samples = 250", f"samples = {samples}")
    return parse_study(text, source=str(STUDY))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=250)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--dask-samples", type=int, default=25)
    add_json_argument(ap, "bench_study")
    args = ap.parse_args()
    print_header("bench_study: study runner vs simulate_many, Dask overhead")

    from tdsmc.sim import default_workers, simulate, simulate_many
    from tdsmc.studies import make_plan, run_study

    workers = args.workers or default_workers()
    study = _study(args.samples)
    plan = make_plan(study)
    jobs = [(plan.scenario_of(r), r.controller) for r in plan.runs]
    n = len(jobs)
    print(f"study   : {n} runs ({len(plan.conditions)} conditions x {len(study.controllers)} "
          f"controllers), 20 s each, {workers} worker threads, load average "
          f"{os.getloadavg()[0]:.1f} at start")  # fmt: skip
    simulate(jobs[0][0], "proposed")  # warm-up: compile / load the kernels
    run_study(_study(1), Path(tempfile.mkdtemp(prefix="bench-warm-")) / "w", progress=False)

    tmp = Path(tempfile.mkdtemp(prefix="bench-study-"))
    t_many: list[float] = []
    t_study: list[float] = []
    cpu_many: list[float] = []
    cpu_study: list[float] = []

    def bare() -> None:
        c0, t0 = time.process_time(), time.perf_counter()
        simulate_many(jobs, n_workers=workers)
        t_many.append(time.perf_counter() - t0)
        cpu_many.append(time.process_time() - c0)

    def through_study() -> None:
        d = tmp / f"mc{len(t_study)}"
        c0, t0 = time.process_time(), time.perf_counter()
        s = run_study(study, d, workers=workers, progress=False)
        t_study.append(time.perf_counter() - t0)
        cpu_study.append(time.process_time() - c0)
        assert s.n_planned == n and s.n_run == n, s

    try:
        for k in range(args.rounds):
            for step in ((bare, through_study) if k % 2 == 0 else (through_study, bare)):
                step()
            over = t_study[-1] / t_many[-1] - 1
            cpu = cpu_study[-1] / cpu_many[-1] - 1
            print(f"round {k + 1}: simulate_many alone {t_many[-1]:7.2f} s, tdsmc study run "
                  f"{t_study[-1]:7.2f} s: study overhead {100 * over:+.1f} % wall, "
                  f"{100 * cpu:+.1f} % CPU time (load average {os.getloadavg()[0]:.1f})")  # fmt: skip
        overs = [b / a - 1 for a, b in zip(t_many, t_study, strict=True)]
        med = statistics.median(overs)
        print(f"simulate_many alone        : median {statistics.median(t_many):7.2f} s "
              f"({1e3 * statistics.median(t_many) / n:.2f} ms/run)")  # fmt: skip
        print(f"tdsmc study run (runner)   : median {statistics.median(t_study):7.2f} s "
              f"({1e3 * statistics.median(t_study) / n:.2f} ms/run)")  # fmt: skip
        print(f"study overhead over bare simulate_many: median {100 * med:+.1f} % over "
              f"{args.rounds} interleaved rounds (target <= 10 %: {verdict(med <= 0.10)})")  # fmt: skip
        cpu_med = statistics.median(b / a - 1 for a, b in zip(cpu_many, cpu_study, strict=True))
        print(f"  in CPU time (all threads; less sensitive to other jobs' load): median "
              f"{100 * cpu_med:+.1f} %")  # fmt: skip
        res = simulate_many(jobs[: min(n, 200)], n_workers=workers)
        t1 = time.perf_counter()
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(lambda r: r.metrics(), res))
        t_metrics = (time.perf_counter() - t1) / len(res)
        del res
        print(f"Result.metrics() alone     : {1e3 * t_metrics:.2f} ms/run on {workers} threads "
              "(the study stores the same values from one compiled pass + the chattering FFT)")  # fmt: skip
        if n >= 1000:
            print(f"1000 runs <= 30 s          : {verdict(min(t_study) <= 30.0)}")
        t0 = time.perf_counter()
        s2 = run_study(study, tmp / "mc0", workers=workers, progress=False)
        print(f"resume of the complete study: {time.perf_counter() - t0:.2f} s "
              f"(planning and pre-flight again, {s2.n_run} runs)")  # fmt: skip
        dask = _dask(args.dask_samples, workers, tmp)
        write_json(args, "bench_study", {
            "runs": n, "workers": workers,
            "study_wall_s": t_study, "simulate_many_wall_s": t_many,
            "study_median_s": statistics.median(t_study),
            "overhead_median": med, "overhead_cpu_median": cpu_med,
            "sensors_on": study.base.sensors.active,
            "dask_overhead_per_run_s": dask,
        })  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _dask(samples: int, workers: int, tmp: Path) -> None:
    try:
        from distributed import LocalCluster
    except ImportError:
        print("dask    : distributed not installed; skipped")
        return None
    from tdsmc.studies import run_study

    study = _study(samples)
    n = samples * len(study.controllers)
    t0 = time.perf_counter()
    local = run_study(study, tmp / "local", workers=workers, progress=False)
    t_local = time.perf_counter() - t0
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None)  # fmt: skip
    try:
        # warm the workers (imports, kernels loaded from numba's cache) with a one-run study
        run_study(_study(1), tmp / "warm", scheduler=cluster.scheduler_address, progress=False)
        t0 = time.perf_counter()
        remote = run_study(study, tmp / "dask", scheduler=cluster.scheduler_address,
                           progress=False)  # fmt: skip
        t_dask = time.perf_counter() - t0
    finally:
        cluster.close()
    assert remote.n_run == n and local.n_run == n
    print(f"dask    : {n} runs: local runner {t_local:.2f} s, Dask LocalCluster ({workers} "
          f"processes x 1 thread) {t_dask:.2f} s; overhead "
          f"{1e3 * (t_dask - t_local) / n:+.2f} ms/run")  # fmt: skip
    return (t_dask - t_local) / n


if __name__ == "__main__":
    main()
