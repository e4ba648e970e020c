"""Target 1: one 20 s paper run per controller, and the bare MuJoCo loop it is compared with.

    python benchmarks/bench_loop.py [--repeat N]

For each paper controller (and ``ctc``): wall time of ``tdsmc.simulate(Scenario(), name)``
(closed-form plant, the scenario's 2 RK4 substeps per 1 ms sample, 20001 samples) after a
warm-up run that compiles or loads the kernels, best and median of N runs; also the compiled
loop alone (``Result.wall_time_s``). Target: <= 50 ms per run.

Then a bare MuJoCo loop on the same robot (rigid-body model from
``tdsmc.robots.export.to_mjcf(rigid_only=True)``, RK4, 1 ms): 20,000 ``mujoco.mj_step`` calls from a Python for-loop, setting ``qfrc_applied`` before
each step as a user would, no controller. Target: the tdsmc run, controller included, is at
least 4x faster; the ratio is printed per controller from the best times of this run. The
timed runs find the scenario's reference trajectory and disturbance table cached, as every run
of a scenario but the first; the first run (both computed) is timed last.
"""

from __future__ import annotations

import argparse

import numpy as np

from _common import add_json_argument, best_median, print_header, repeat, verdict, write_json

TARGET_RUN_S = 0.050
TARGET_RATIO = 4.0
N_MUJOCO_STEPS = 20_000


def mujoco_loop():
    """A function running the bare MuJoCo loop once (model built outside the timing)."""
    import mujoco

    from tdsmc.robots.export import to_mjcf

    model = mujoco.MjModel.from_xml_string(to_mjcf(rigid_only=True))
    data = mujoco.MjData(model)
    q0 = np.array([0.0, 0.065827, -0.033817])  # the paper's q_d(0)
    tau = np.array([0.0, 20.0, 5.0])

    def run():
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q0
        for _ in range(N_MUJOCO_STEPS):
            data.qfrc_applied[:] = tau
            mujoco.mj_step(model, data)

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15, help="timed runs per figure")
    add_json_argument(ap, "bench_loop")
    args = ap.parse_args()

    from tdsmc.scenario import Scenario
    from tdsmc.sim import simulate

    print_header("bench_loop: 20 s paper scenario, closed-form plant, 2 substeps")
    sc = Scenario()
    ours = {}
    medians = {}
    print(f"{'controller':10s} {'simulate best':>14s} {'median':>9s} {'loop only best':>15s}"
          f" {'per step':>9s}  target <= {TARGET_RUN_S * 1e3:.0f} ms")  # fmt: skip
    for name in ("proposed", "ntsmc", "nftsmc", "gntsmc", "ctc"):
        inner = []

        def run(name=name, inner=inner):
            inner.append(simulate(sc, name).wall_time_s)

        ts = repeat(run, args.repeat, warmup=2)
        best, med = best_median(ts)
        loop_best = min(inner[2:])
        ours[name] = best
        medians[name] = med
        tag = verdict(best <= TARGET_RUN_S) if name != "ctc" else "(not a paper controller)"
        print(f"{name:10s} {best * 1e3:11.2f} ms {med * 1e3:6.2f} ms {loop_best * 1e3:12.2f} ms"
              f" {best / sc.n_steps * 1e6:6.2f} us  {tag}")  # fmt: skip

    print()
    mj = repeat(mujoco_loop(), max(5, args.repeat // 2), warmup=2)
    mj_best, mj_med = best_median(mj)
    print(f"bare MuJoCo Python loop, {N_MUJOCO_STEPS} mj_step (RK4, 1 ms), qfrc_applied set each "
          f"step: best {mj_best * 1e3:.1f} ms, median {mj_med * 1e3:.1f} ms "
          f"({mj_best / N_MUJOCO_STEPS * 1e6:.2f} us per step)")  # fmt: skip
    print(f"ratio MuJoCo loop / tdsmc run (best times), target >= {TARGET_RATIO:.0f}x:")
    for name, best in ours.items():
        r = mj_best / best
        tag = verdict(r >= TARGET_RATIO) if name != "ctc" else ""
        print(f"  {name:10s} {r:5.2f}x  {tag}")

    # The runs above find the scenario's reference trajectory and disturbance table cached
    # (as every run of a scenario but the first does). The first run computes them:
    import time

    from tdsmc import sim
    from tdsmc.reference import paths

    firsts = []
    for _ in range(3):
        paths._cached.cache_clear()  # the FARA AT2's closed-form reference, tdsmc.reference.paths
        sim._cached_disturbance_table.cache_clear()
        t0 = time.perf_counter()
        simulate(sc, "proposed")
        firsts.append(time.perf_counter() - t0)
    first = min(firsts)
    print(f"\nfirst run of a scenario (computes its reference and disturbance table), proposed:"
          f" {first * 1e3:.1f} ms, ratio {mj_best / first:.2f}x")  # fmt: skip
    write_json(args, "bench_loop", {
        "run_best_s": ours,
        "run_median_s": medians,
        "n_steps": sc.n_steps,
        "mujoco_loop_best_s": mj_best,
        "mujoco_loop_median_s": mj_med,
        "first_run_proposed_s": first,
    })  # fmt: skip


if __name__ == "__main__":
    main()
