"""The scheduled TDE gain ``J_bar(q) = beta M0(q)`` (``scheduled_tde``, docs/adaptive.md section 6)
against the constant-J_bar law: accuracy, the choice of its default ``beta``, the corpus of
arms, and the cost of a step.

    python benchmarks/bench_scheduled.py [--skip-corpus] [--skip-accuracy] [--json]

1. Accuracy (not timed), the cases of benchmarks/bench_adaptive.py: the Panda and the UR5 on
   their default 20 s tasks with 10 % heavier links and the default disturbance, the FARA AT2
   on the paper's scenario (``bench_adaptive.accuracy_cases``); ideal sensing and with sensors
   (a 2^20-count encoder, velocity by finite differences). Worst-joint RMSE over 2-20 s of ``proposed`` (the robot's default gains
   and J_bar) and of ``scheduled_tde`` with the same gains, for beta = 0.3, 0.5, 0.7 (the
   default) and 1; and of ``adaptive_scheduled`` (beta adapted online from 0.7) with its
   default settings and, for information, smaller boundary layers (``LAYERS``), with the
   adapted beta's peak, mean over the window and final value. Targets (issue): 10x below the
   constant law on the Panda and the UR5; on the FARA AT2 no worse than 1.2x.
2. The corpus of docs/robots.md (tests/_corpus.py: each arm as a user takes it, 2 s default
   task, RMSE over 1-2 s, closed-form plant): ``ctc``, ``proposed``, ``scheduled_tde`` and
   ``adaptive_scheduled`` with default settings. Target: 1e-3 rad wherever ``ctc`` tracks to 2e-2.
3. What limits the sensed runs: the Panda and the UR5 (10 % heavier links) with a 2^20- and a
   2^28-count encoder, the velocity by finite differences or measured exactly: ``proposed``
   and ``scheduled_tde``, worst-joint RMSE, and the encoder's own floor, one count / sqrt(12)
   (the RMS of a uniform quantisation error).
4. The cost of a step is measured with every other controller by
   ``benchmarks/bench_controller_cost.py`` (the loop's controller sample replayed from a
   compiled loop, the inertia matrix included; docs/adaptive.md section 5).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from _common import add_json_argument, print_header, verdict, write_json
from bench_adaptive import accuracy_cases

BETAS = (0.3, 0.5, 0.7, 1.0)
CORPUS_LAWS = ("ctc", "proposed", "scheduled_tde", "adaptive_scheduled")
#: boundary layers of ``adaptive_scheduled`` measured (the default, 0.1 rad/s, first; the
#: others are reported, not used to choose it: docs/adaptive.md section 7)
LAYERS = (0.1, 0.01, 1e-3, 1e-4)


def _rmse(r) -> float | None:
    """The worst joint's RMSE, None when the run did not give one (diverged: JSON is strict)."""
    w = float(np.max(r.rmse))
    return w if np.isfinite(w) else None
ROOT = Path(__file__).resolve().parent.parent


def _fmt(x, spec=".3g") -> str:
    return "n/a" if x is None else format(x, spec)


def accuracy() -> dict:
    import tdsmc
    from tdsmc.resolve import controller_for

    out = {}
    for robot, tag, sc in accuracy_cases():
        base = tdsmc.simulate(sc, "proposed")
        b = float(np.max(base.rmse))
        row = {"proposed": {"status": base.status, "rmse_worst": b}}
        default = controller_for(sc, "scheduled_tde")
        for beta in BETAS:
            r = tdsmc.simulate(sc, default.model_copy(update={"beta": beta}))
            w = _rmse(r)
            row[f"beta={beta:g}"] = {"status": r.status, "rmse_worst": w,
                                     "gain": b / w if w else None}  # fmt: skip
        adapt = controller_for(sc, "adaptive_scheduled")
        lo = int(round(sc.metrics.rmse_window_s[0] / sc.time.sample_time_s))
        for layer in LAYERS:
            r = tdsmc.simulate(sc, adapt.model_copy(update={"beta_layer": layer}))
            w = _rmse(r)
            be = r.internals["beta"][:, 0]
            key = "adaptive_scheduled" if layer == adapt.beta_layer else f"layer={layer:g}"
            row[key] = {"status": r.status, "rmse_worst": w, "gain": b / w if w else None,
                        "beta_layer": layer, "beta_max_bound": adapt.bounds()[1],
                        "beta_peak": float(np.max(be)),
                        "beta_mean_window": float(np.mean(be[lo:])),
                        "beta_final": float(be[-1])}  # fmt: skip
            print(f"{robot:9s} {tag:8s} adaptive_scheduled layer {layer:g}: {_fmt(w)} "
                  f"({_fmt(row[key]['gain'], '.2f')}x) beta peak {np.max(be):.3f}, mean over "
                  f"the window {np.mean(be[lo:]):.3f}, final {be[-1]:.3f}", flush=True)  # fmt: skip
        out[f"{robot}/{tag}"] = row
        print(f"{robot:9s} {tag:8s} proposed {b:.3g}  " + "  ".join(
            f"beta {beta:g}: {_fmt(row[f'beta={beta:g}']['rmse_worst'])} "
            f"({_fmt(row[f'beta={beta:g}']['gain'], '.2f')}x)" for beta in BETAS), flush=True)  # fmt: skip
    from tdsmc.controllers import ScheduledTDEParams

    beta_d = ScheduledTDEParams.model_fields["beta"].default
    d = f"beta={beta_d:g}"
    pu = min(out[f"{r}/ideal"][d]["gain"] or 0.0 for r in ("panda", "ur5"))
    fa = out["fara_at2/ideal"][d]["gain"] or 0.0
    print(f"default beta {beta_d:g}: Panda/UR5 at least {pu:.1f}x better (target 10x) "
          f"{verdict(pu >= 10.0)}; FARA AT2 {1 / fa if fa else float('inf'):.2f}x the constant law's RMSE (limit 1.2x) "
          f"{verdict(fa > 0 and 1 / fa <= 1.2)}")  # fmt: skip
    d = "adaptive_scheduled"
    pu = min(out[f"{r}/ideal"][d]["gain"] or 0.0 for r in ("panda", "ur5"))
    ps = min(out[f"{r}/sensors"][d]["gain"] or 0.0 for r in ("panda", "ur5"))
    fa = out["fara_at2/ideal"][d]["gain"] or 0.0
    print(f"adaptive_scheduled (defaults): Panda/UR5 at least {pu:.2f}x better (target 10x) "
          f"{verdict(pu >= 10.0)}, with sensors on at least {ps:.2f}x {verdict(ps >= 10.0)}; FARA AT2 "
          f"{1 / fa if fa else float('inf'):.2f}x the constant law's RMSE (limit 1.2x) "
          f"{verdict(fa > 0 and 1 / fa <= 1.2)}")  # fmt: skip
    return out


def corpus() -> dict:
    import tdsmc
    from tdsmc.scenario import Scenario

    sys.path.insert(0, str(ROOT / "tests"))
    import _corpus

    out = {}
    for arm in _corpus.ARMS:
        try:
            locks = _corpus._locks(arm.source, arm.keep)
            sc = Scenario.for_robot(arm.source, locked_joints=locks,
                                    time__duration_s=_corpus.DURATION_S,
                                    metrics__rmse_window_s=list(_corpus.WINDOW_S))  # fmt: skip
            row = {}
            for c in CORPUS_LAWS:
                r = tdsmc.simulate(sc, c)
                row[c] = {"status": r.status, "rmse_worst": _rmse(r)}
        except Exception as exc:  # noqa: BLE001 - a refused arm is a row too
            row = {"refused": str(exc).splitlines()[0][:160]}
        out[arm.name] = row
        print(f"{arm.name:28s} " + ("refused" if "refused" in row else "  ".join(
            f"{c} {_fmt(v['rmse_worst'])} {v['status']}" for c, v in row.items())), flush=True)  # fmt: skip
    judged = {k: v for k, v in out.items()
              if "ctc" in v and v["ctc"]["status"] == "ok" and v["ctc"]["rmse_worst"] <= 2e-2}  # fmt: skip
    res = {"arms": out, "judged": len(judged)}
    for law in ("scheduled_tde", "adaptive_scheduled"):
        met = [k for k, v in judged.items()
               if v[law]["status"] == "ok" and v[law]["rmse_worst"] <= 1e-3]  # fmt: skip
        missed = sorted(set(judged) - set(met))
        print(f"arms where ctc tracks to 2e-2: {len(judged)}; {law} to 1e-3 on {len(met)} "
              f"{verdict(not missed)}" + (f"; not on: {', '.join(missed)}" if missed else ""))
        suffix = "" if law == "scheduled_tde" else f"_{law}"
        res["met" + suffix], res["missed" + suffix] = len(met), missed
    return res


#: (counts per revolution, velocity source) of the sensing-floor runs
FLOOR_SENSING = ((2**20, "finite_difference"), (2**20, "measured"), (2**28, "finite_difference"),
                 (2**28, "measured"))  # fmt: skip


def sensing_floor() -> dict:
    import tdsmc

    out = {}
    for robot, tag, sc in accuracy_cases():
        if robot == "fara_at2" or tag != "ideal":
            continue
        for counts, vel in FLOOR_SENSING:
            s = sc.with_overrides({"sensors.encoder_counts_per_rev": counts,
                                   "sensors.velocity_source": vel})  # fmt: skip
            row = {"counts_per_rev": counts, "velocity_source": vel,
                   "count_rms_rad": 2.0 * np.pi / counts / np.sqrt(12.0)}  # fmt: skip
            for c in ("proposed", "scheduled_tde"):
                r = tdsmc.simulate(s, c)
                row[c] = {"status": r.status, "rmse_worst": _rmse(r),
                          "worst_joint": int(np.argmax(r.rmse)) + 1}  # fmt: skip
            key = f"{robot}/2^{int(round(np.log2(counts)))}/{vel}"
            out[key] = row
            print(f"{key:34s} proposed {_fmt(row['proposed']['rmse_worst'])}  scheduled_tde "
                  f"{_fmt(row['scheduled_tde']['rmse_worst'])}  one count / sqrt(12) "
                  f"{row['count_rms_rad']:.2g}", flush=True)  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-corpus", action="store_true", help="not the corpus of arms")
    ap.add_argument("--skip-accuracy", action="store_true", help="not the three bundled arms")
    add_json_argument(ap, "bench_scheduled")
    args = ap.parse_args()
    print_header("bench_scheduled: J_bar(q) = beta M0(q) against the constant-J_bar law")
    out = {}
    if not args.skip_accuracy:
        out["accuracy"] = accuracy()
        out["sensing_floor"] = sensing_floor()
    if not args.skip_corpus:
        out["corpus"] = corpus()
    write_json(args, "bench_scheduled", out)


if __name__ == "__main__":
    main()
