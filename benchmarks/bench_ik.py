"""The numerical IK of a Cartesian task against the run it feeds.

    python benchmarks/bench_ik.py [--repeat N]

For the bundled Cartesian scenarios (``panda_cartesian``, ``ur5_cartesian``: 20 s at 1 ms,
20,001 samples): wall time of ``tdsmc.robots.ik.solve_path`` on the scenario's path (compiled,
after a warm-up call), beside one ``tdsmc.simulate`` of the proposed controller on the same
scenario (its reference then cached, as for every run of a scenario but the first). Target:
the IK does not dominate a run (it is computed once per scenario and cached).
"""

from __future__ import annotations

import argparse

import numpy as np

from _common import best_median, print_header, repeat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print_header("Numerical IK of a Cartesian task (20,001 samples) vs one run")
    import tdsmc
    from tdsmc.reference import cartesian_path
    from tdsmc.robots import ik

    for name in ("panda_cartesian", "ur5_cartesian"):
        sc = tdsmc.load_scenario(name)
        robot = sc.robot_info()
        t = sc.time_grid()
        x, xd, xdd = (np.ascontiguousarray(a) for a in cartesian_path(t, sc.reference))
        path_args = (robot, t, x, xd, xdd)
        t_ik = repeat(lambda a=path_args: ik.solve_path(*a), args.repeat)
        path = ik.solve_path(*path_args)
        t_run = repeat(lambda s=sc: tdsmc.simulate(s, "proposed"), args.repeat)
        b_ik, m_ik = best_median(t_ik)
        b_run, m_run = best_median(t_run)
        print(f"{name}: IK {b_ik * 1e3:.1f} ms best, {m_ik * 1e3:.1f} ms median "
              f"({int(path.iterations.sum())} iterations, worst residual "
              f"{path.worst_residual_m:.2g} m); one proposed run {b_run * 1e3:.1f} ms best, "
              f"{m_run * 1e3:.1f} ms median; IK / run = {b_ik / b_run:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
