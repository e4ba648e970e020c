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

``--baseline-tree DIR`` also measures the step against the proposed step *of the day issue 17
was filed* (its wording: "at most 1.5x today's proposed step"): ``DIR`` is a checkout of commit
``ISSUE_DAY_COMMIT`` (``git worktree add DIR 2f0928f``), whose proposed law computed its powers
with ``pow`` (the shared logarithm of ``common.exp_log_power`` came with issue 17). Each tree is
measured in its own processes (``_cost_worker.py``), the two trees alternately, ``--processes``
times each; the figure is the best over them (one process of this VM can run a few per cent
slower than the next). The baseline run's worst-joint RMSE identifies the tree (the issue's
3.1e-4 rad on the Panda, 4.7e-6 on the UR5).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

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
#: main's head the day issue 17 was filed (2026-12-22 00:17 UTC), before any of its work
ISSUE_DAY_COMMIT = "2f0928fcbb2fa869dc1d1741f6fd2af12c3ea33a"
HERE = Path(__file__).resolve().parent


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


def _worker(src: Path, laws, rounds: int) -> dict:
    cmd = [sys.executable, str(HERE / "_cost_worker.py"), str(src), ",".join(laws), str(rounds)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=HERE)
    if done.returncode != 0:
        raise SystemExit(f"_cost_worker.py on {src} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def issue_day(tree: Path, rounds: int, processes: int) -> dict:
    """The current laws of ``ADAPTIVE`` and ``proposed`` against the baseline tree's
    ``proposed`` (module docstring), per robot: best seconds per sample over ``processes``
    worker processes of each tree, alternately."""
    head = subprocess.run(["git", "-C", str(tree), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=False).stdout.strip()  # fmt: skip
    if head != ISSUE_DAY_COMMIT:
        print(f"note: {tree} is at {head or '(not a git checkout)'}, not the issue's day "
              f"{ISSUE_DAY_COMMIT[:7]}", flush=True)  # fmt: skip
    best: dict = {"baseline": {}, "current": {}}
    for _ in range(processes):
        for which, src, laws in (("baseline", tree / "src", ["proposed"]),
                                 ("current", HERE.parent / "src", ["proposed", *ADAPTIVE])):
            got = _worker(src, laws, rounds)
            for robot, row in got.items():
                if robot == "tdsmc":
                    continue
                for name, m in row.items():
                    cell = best[which].setdefault(robot, {}).setdefault(name, dict(m))
                    cell["best_s"] = min(cell["best_s"], m["best_s"])
                    cell["equal"] = cell["equal"] and m["equal"]
    out: dict = {"baseline_commit": head, "processes": processes, "rounds": rounds}
    for robot, row in best["current"].items():
        base = best["baseline"][robot]["proposed"]
        cells = {"baseline_proposed": base}
        for name, m in row.items():
            cells[name] = {**m, "ratio_to_issue_day": m["best_s"] / base["best_s"]}
            print(f"{robot:9s} {name:20s} {m['best_s'] * 1e9:7.0f} ns/sample  "
                  f"{cells[name]['ratio_to_issue_day']:5.2f}x the issue day's proposed step "
                  f"({base['best_s'] * 1e9:.0f} ns, RMSE {base['rmse_worst']:.3g} rad)", flush=True)
        out[robot] = cells
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="timed replays per figure")
    ap.add_argument("--baseline-tree", type=Path, default=None,
                    help="a checkout of ISSUE_DAY_COMMIT: also the ratio to that day's step")
    ap.add_argument("--processes", type=int, default=3,
                    help="worker processes per tree with --baseline-tree")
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
    if args.baseline_tree is not None:
        print("against the proposed step of the day issue 17 was filed (separate processes):")
        out["issue_day"] = issue_day(args.baseline_tree.resolve(), args.repeats, args.processes)
        ok = ok and all(m["equal"] for r in out["issue_day"].values() if isinstance(r, dict)
                        for m in r.values())  # fmt: skip
    out["replays_equal"] = ok
    print("every replay reproduced its run bit for bit" if ok else "SOME REPLAY DIFFERED")
    write_json(args, "bench_controller_cost", out)


if __name__ == "__main__":
    main()
