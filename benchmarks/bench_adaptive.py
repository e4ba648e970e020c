"""The targets of the extended laws (docs/adaptive.md): accuracy against the constant-J_bar law,
and the cost of one step.

    python benchmarks/bench_adaptive.py [--calls N] [--json]

1. Accuracy (not timed): the Panda and the UR5 on their default tasks with the 10 % heavier
   plant of docs/robots.md (``uncertainty.link_mass_scale = link_inertia_scale = 1.1``) and the
   default disturbance, and the FARA AT2 on the paper's scenario; each variant with its default
   settings and otherwise the constant law's gains (the robot's defaults); worst-joint RMSE over
   2-20 s and its ratio to the constant law's. Also with sensors on (a 2^20-count encoder and the
   velocity by finite differences). Targets (issue): an adaptive-J_bar variant 10x below the
   constant law on the Panda and the UR5; on the FARA AT2 no worse than 1.2x.
2. Step cost from Python: the compiled kernel called from Python (ready arrays) and the
   checked step of ``make_step``, median of N calls, ``adaptive_tde`` (a box given) against
   ``proposed`` on the paper's robot. Both figures are mostly the call's overhead (numba's
   dispatch of a 12-argument call, 1.5-2 us), so no verdict is drawn from them: the step-cost
   target (at most 1.5x) is judged by ``bench_controller_cost.py``, which replays runs through
   the loop's compiled controller sample.
"""

from __future__ import annotations

import argparse

import numpy as np

from _common import add_json_argument, print_header, write_json


def accuracy_cases():
    """``(robot, tag, scenario)`` of the accuracy targets (module docstring): the FARA AT2's
    paper scenario, the Panda and the UR5 with 10 % heavier links, each ideal and sensed."""
    from tdsmc.scenario import Scenario

    for robot in ("fara_at2", "panda", "ur5"):
        sc = Scenario.for_robot(robot)
        if robot != "fara_at2":
            sc = sc.with_overrides({"uncertainty.link_mass_scale": 1.1,
                                    "uncertainty.link_inertia_scale": 1.1})  # fmt: skip
        sensed = sc.with_overrides({"sensors.encoder_counts_per_rev": 2**20,
                                    "sensors.velocity_source": "finite_difference"})  # fmt: skip
        yield robot, "ideal", sc
        yield robot, "sensors", sensed


def accuracy() -> dict:
    import tdsmc

    out = {}
    names = ("proposed", "adaptive_tde", "adaptive_s", "adaptive_gain", "ppc")
    for robot, tag, s in accuracy_cases():
        row = {}
        for name in names:
            r = tdsmc.simulate(s, name)
            m = r.metrics()
            row[name] = {"status": r.status, "rmse_worst": float(np.max(r.rmse)),
                         "funnel_left": m.get("funnel_left")}  # fmt: skip
        base = row["proposed"]["rmse_worst"]
        print(f"{robot:9s} {tag:8s} " + "  ".join(
            f"{n} {row[n]['rmse_worst']:.3g} ({row[n]['rmse_worst'] / base:.2f}x)"
            + (f" funnel left: {row[n]['funnel_left']}" if n == "ppc" else "")
            for n in names))  # fmt: skip
        out[f"{robot}/{tag}"] = row
    return out


def step_cost(calls: int) -> dict:
    from bench_step import per_call
    from tdsmc.controllers import AdaptiveTDEParams, ProposedParams
    from tdsmc.reference import make_reference
    from tdsmc.scenario import Scenario

    sc = Scenario()
    ref = make_reference(sc)
    K, tau_max = sc.time.sample_time_s, sc.tau_max_array()
    k = 1000
    q = ref.q[k] + np.array([1e-3, -2e-3, 1e-3])
    qd = ref.qd[k] + np.array([1e-2, 0.0, -1e-2])
    r = (ref.q[k].copy(), ref.qd[k].copy(), ref.qdd[k].copy())
    res = {}
    for ctrl in (
        ProposedParams(),
        AdaptiveTDEParams(J_min=(0.2, 0.2, 0.1), J_max=(3.0, 1.19, 0.265)),
    ):
        fast = ctrl.make_step(3, sample_time=K, tau_max=tau_max)
        state = ctrl.init(3)
        for _ in range(6):
            _, state = fast(state, 1.0, q, qd, r)
        kern = type(ctrl).kernel
        p = np.array(fast.packed_params)
        st = state.copy()
        tau, io = np.empty(3), np.empty((len(ctrl.internals), 3))
        Z, z = np.zeros((3, 3)), np.zeros(3)
        t_k = np.median(per_call(lambda: kern(p, st, 1.0, q, qd, *r, Z, z, tau, io), calls))  # noqa: B023
        t_s = np.median(per_call(lambda: fast(state, 1.0, q, qd, r), calls))  # noqa: B023
        res[ctrl.name] = {"kernel": float(t_k), "make_step": float(t_s)}
        print(f"{ctrl.name:13s} kernel {t_k * 1e9:7.0f} ns   make_step {t_s * 1e6:6.2f} us")
    ratio = res["adaptive_tde"]["kernel"] / res["proposed"]["kernel"]
    ratio_s = res["adaptive_tde"]["make_step"] / res["proposed"]["make_step"]
    print(f"adaptive / proposed: kernel {ratio:.2f}x, make_step {ratio_s:.2f}x from Python (the "
          "call's overhead; the target is judged by bench_controller_cost.py)")  # fmt: skip
    res["ratio_kernel"], res["ratio_make_step"] = float(ratio), float(ratio_s)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000, help="timed calls per step figure")
    ap.add_argument("--skip-accuracy", action="store_true", help="only the step cost")
    add_json_argument(ap, "bench_adaptive")
    args = ap.parse_args()
    print_header("bench_adaptive: the extended laws against the constant-J_bar law")
    out = {"step": step_cost(args.calls)}
    if not args.skip_accuracy:
        out["accuracy"] = accuracy()
    write_json(args, "bench_adaptive", out)


if __name__ == "__main__":
    main()
