"""Any robot: the Panda's 20 s run against the bare MuJoCo loop, every bundled robot, and a
batch of Panda jobs on all cores.

    python benchmarks/bench_robots.py [--repeat N]

1. ``tdsmc.simulate(Scenario.for_robot(r), c)`` on its default task (20 s at 1 kHz, 1 RK4
   substep per sample, docs/robots.md), compiled loop on the rigid-body tree, best and median of
   N warm runs (``simulate`` end to end and the compiled loop alone, ``Result.wall_time_s``),
   for the proposed controller and the model-based NTSMC, on the Panda, the UR5 and the FARA AT2
   (its default task is the paper's, on its closed form). Also the best CPU time of ``simulate``
   (``time.process_time``): on a loaded machine it is the closer estimate of a quiet one.
2. The floor: a bare Python loop of 20,000 RK4 ``mujoco.mj_step`` calls on the same Panda
   (``tdsmc.robots.loader.mujoco_model``, 1 ms), ``qfrc_applied`` set before each step, no
   controller. Target: the tdsmc Panda run (controller included) is no slower; aim 100 ms.
3. ``simulate_many`` of 2, 8 and 16 Panda jobs (proposed), on ``default_workers()`` threads,
   against running them one by one.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import add_json_argument, best_median, print_header, repeat, verdict, write_json

N_MUJOCO_STEPS = 20_000
AIM_S = 0.100


def mujoco_loop(robot):
    import mujoco

    from tdsmc.robots.loader import mujoco_model

    model = mujoco_model(robot, timestep=1e-3, integrator="RK4")
    data = mujoco.MjData(model)
    tau = np.full(robot.n_dof, 0.5)

    def run():
        mujoco.mj_resetData(model, data)
        for _ in range(N_MUJOCO_STEPS):
            data.qfrc_applied[:] = tau
            mujoco.mj_step(model, data)

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    add_json_argument(ap, "bench_robots")
    args = ap.parse_args()

    from tdsmc.scenario import Scenario
    from tdsmc.sim import controller_for, default_workers, simulate, simulate_many

    print_header("bench_robots: default tasks, 20 s at 1 kHz, compiled")
    best = {}
    print(f"{'robot':9s} {'controller':10s} {'substeps':>8s} {'simulate best':>14s} {'median':>9s}"
          f" {'loop only best':>15s} {'per step':>9s} {'CPU best':>9s}")  # fmt: skip
    cpu_best = {}
    for robot in ("panda", "ur5", "fara_at2"):
        sc = Scenario.for_robot(robot)
        for name in ("proposed", "ntsmc"):
            ctrl = controller_for(sc, name)
            inner, cpu = [], []

            def run(sc=sc, ctrl=ctrl, inner=inner, cpu=cpu):
                c0 = time.process_time()
                inner.append(simulate(sc, ctrl).wall_time_s)
                cpu.append(time.process_time() - c0)

            ts = repeat(run, args.repeat, warmup=2)
            b, med = best_median(ts)
            best[(robot, name)] = b
            cpu_best[(robot, name)] = min(cpu[2:])
            print(f"{robot:9s} {name:10s} {sc.time.substeps:8d} {b * 1e3:11.1f} ms "
                  f"{med * 1e3:6.1f} ms {min(inner[2:]) * 1e3:12.1f} ms "
                  f"{b / sc.n_steps * 1e6:6.2f} us {min(cpu[2:]) * 1e3:6.1f} ms")  # fmt: skip

    panda = Scenario.for_robot("panda")
    mj_run, mj_cpu = mujoco_loop(panda.robot_info()), []

    def mj_timed():
        c0 = time.process_time()
        mj_run()
        mj_cpu.append(time.process_time() - c0)

    mj = repeat(mj_timed, max(3, args.repeat // 2), warmup=1)
    mj_best, mj_med = best_median(mj)
    ours = best[("panda", "proposed")]
    print(f"\nbare MuJoCo Python loop on the Panda, {N_MUJOCO_STEPS} RK4 mj_step at 1 ms: best "
          f"{mj_best * 1e3:.1f} ms, median {mj_med * 1e3:.1f} ms "
          f"({mj_best / N_MUJOCO_STEPS * 1e6:.2f} us per step)")  # fmt: skip
    print(f"Panda proposed run {ours * 1e3:.1f} ms: {mj_best / ours:.2f}x the MuJoCo loop's speed "
          f"(floor >= 1x: {verdict(ours <= mj_best)}; aim {AIM_S * 1e3:.0f} ms: "
          f"{verdict(ours <= AIM_S)})")  # fmt: skip
    ours_cpu = cpu_best[("panda", "proposed")]
    print(f"CPU time: Panda proposed run {ours_cpu * 1e3:.1f} ms, MuJoCo loop "
          f"{min(mj_cpu[1:]) * 1e3:.1f} ms ({min(mj_cpu[1:]) / ours_cpu:.2f}x)")  # fmt: skip

    print(f"\nsimulate_many, Panda proposed, {default_workers()} worker threads:")
    ctrl = controller_for(panda, "proposed")
    many = {}
    for n in (2, 8, 16):
        jobs = [(panda, ctrl)] * n
        simulate_many(jobs[:2])
        t0 = time.perf_counter()
        simulate_many(jobs)
        wall = time.perf_counter() - t0
        many[str(n)] = {"wall_s": wall, "speedup": ours * n / wall}
        print(f"  {n:3d} jobs: {wall:6.2f} s, {wall / n * 1e3:6.1f} ms per job, "
              f"{ours * n / wall:4.2f}x one by one")  # fmt: skip
    write_json(args, "bench_robots", {
        "run_best_s": {f"{r}/{c}": b for (r, c), b in best.items()},
        "mujoco_loop_panda_best_s": mj_best,
        "aim_panda_proposed_s": AIM_S,
        "simulate_many_panda": many,
        "workers": default_workers(),
    })  # fmt: skip


if __name__ == "__main__":
    main()
