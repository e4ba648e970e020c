"""The controller's cost per sample in the compiled loop, every registered controller, by replay.

    python benchmarks/bench_controller_cost.py [--repeats N] [--json]

For the FARA AT2 on the paper's scenario and the Panda and the UR5 on their default 20 s tasks
with 10 % heavier links (``bench_adaptive.accuracy_cases``, ideal sensing): each registered
controller with its defaults is run once, then the run is replayed through the loop's own
compiled controller sample (nominal model when the law uses it, kernel, saturation) from a
compiled loop (``_replay.py``), and the replayed commanded torques are checked bit for bit
against the run's before the time is reported. The controllers are replayed in turn, N rounds
(a slow spell of the VM falls on all of them alike); the figure is the best of the N replays
of the 20001 samples (the least disturbed, as benchmarks/_common.py's convention), the median
is recorded as well.

Issue 17's target: the adaptive step costs at most 1.5x the proposed step. The laws that need
the inertia matrix (``scheduled_tde``, ``adaptive_scheduled``; ``ctc`` the whole model) pay for
it here as in the loop: the FARA AT2's closed form, one CRBA of the compiled tree on the other
arms (its time alone is given as well).
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from _common import add_json_argument, print_header, verdict, write_json
from _replay import Replay
from bench_adaptive import accuracy_cases
from tdsmc.robots.rbd import crba_into

#: the variants issue 17's step-cost target is about (docs/adaptive.md)
ADAPTIVE = ("adaptive_tde", "adaptive_s", "adaptive_gain", "ppc", "scheduled_tde",
            "adaptive_scheduled")  # fmt: skip
TARGET_RATIO = 1.5


@numba.njit(cache=False)
def _crba_loop(rb, q, M, work):
    for k in range(q.shape[0]):
        crba_into(rb, q[k], M, work)


def _crba_alone(sc, result, repeats: int) -> float:
    """Seconds per sample of one CRBA of the robot's compiled tree at the run's states (best
    of the repeats)."""
    from tdsmc.robots import rbd

    info = sc.robot_info()
    rb, work = info.rbd.arrays(), rbd.make_work(info.rbd)
    n = sc.n_dof
    q = np.ascontiguousarray(result.q)
    M = np.empty((n, n))
    ts = []
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        _crba_loop(rb, q, M, work)
        ts.append((time.perf_counter() - t0) / q.shape[0])
    return float(min(ts[1:]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="timed replays per figure")
    add_json_argument(ap, "bench_controller_cost")
    args = ap.parse_args()
    print_header("bench_controller_cost: the controller's share of a loop sample, by replay")

    import tdsmc
    from tdsmc.controllers import REGISTRY
    from tdsmc.resolve import controller_for

    names = ["proposed"] + sorted(set(REGISTRY) - {"proposed"})
    out: dict = {}
    ok = True
    for robot, tag, sc in accuracy_cases():
        if tag != "ideal":
            continue
        row: dict = {}
        replays = {}
        for name in names:
            c = controller_for(sc, name)
            r = tdsmc.simulate(sc, c)
            if not r.ok:
                row[name] = {"status": r.status}
                print(f"{robot:9s} {name:20s} run {r.status}: not replayed", flush=True)
                continue
            replays[name] = Replay(sc, c, r)
            replays[name].run()  # compiles
        # the controllers in turn, round after round: a slow spell of the machine falls on
        # all of them alike
        times: dict = {name: [] for name in replays}
        for _ in range(args.repeats):
            for name, rp in replays.items():
                times[name].append(rp.run())
        for name, rp in replays.items():
            m = {"status": "ok", "best_s": float(min(times[name])),
                 "median_s": float(np.median(times[name])), "samples": rp.samples,
                 "equal": rp.equal, "max_abs_diff": rp.max_abs_diff}  # fmt: skip
            ok = ok and m["equal"]
            row[name] = m
        base = row["proposed"]["best_s"]
        for name in replays:
            m = row[name]
            m["ratio"] = m["best_s"] / base
            print(f"{robot:9s} {name:20s} {m['best_s'] * 1e9:7.0f} ns/sample (median "
                  f"{m['median_s'] * 1e9:5.0f}) {m['ratio']:5.2f}x the proposed step"
                  + ("" if m["equal"] else f"  REPLAY DIFFERS ({m['max_abs_diff']:.1e})"),
                  flush=True)  # fmt: skip
        if robot != "fara_at2":  # the FARA AT2 runs on its closed form
            row["crba_alone_s"] = _crba_alone(sc, replays["proposed"].result, args.repeats)
            print(f"{robot:9s} {'(one CRBA alone)':20s} {row['crba_alone_s'] * 1e9:7.0f} ns/sample")
        worst = max((row[a]["ratio"] for a in ADAPTIVE if "ratio" in row.get(a, {})), default=None)
        met = [a for a in ADAPTIVE if row.get(a, {}).get("ratio", np.inf) <= TARGET_RATIO]
        row["adaptive_within_target"] = met
        print(f"{robot:9s} within {TARGET_RATIO}x: {', '.join(met) or 'none'}; worst adaptive "
              f"{worst:.2f}x {verdict(len(met) == len(ADAPTIVE))}\n", flush=True)  # fmt: skip
        out[robot] = row
    out["replays_equal"] = ok
    print("every replay reproduced its run bit for bit" if ok else "SOME REPLAY DIFFERED")
    write_json(args, "bench_controller_cost", out)


if __name__ == "__main__":
    main()
