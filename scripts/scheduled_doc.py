"""Write the measured tables of docs/adaptive.md sections 6-7 (the scheduled J_bar, fixed and
adapted) from
benchmarks/results/bench_scheduled.json (``python benchmarks/bench_scheduled.py`` writes it).

    python scripts/scheduled_doc.py            # rewrites the block between the markers
    python scripts/scheduled_doc.py --check    # exits 1 when the doc differs from the JSON
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "adaptive.md"
RESULTS = ROOT / "benchmarks" / "results" / "bench_scheduled.json"
BEGIN, END = "<!-- scheduled:begin -->", "<!-- scheduled:end -->"


def _g(x) -> str:
    return "diverged" if x is None else f"{x:.3g}"


def block(data: dict) -> str:
    fig = data["figures"]
    acc, corpus = fig["accuracy"], fig["corpus"]
    betas = [k for k in next(iter(acc.values())) if k.startswith("beta=")]
    lines = [
        f"Measured by `python benchmarks/bench_scheduled.py` on {data['cpu']} "
        f"({data['logical_cpus']} logical CPUs; 1/5/15-min load average "
        f"{data['machine'][-1].split(': ', 1)[1].split(' (')[0]} at the start: the RMSE does not "
        "depend on the machine); written here by "
        "`python scripts/scheduled_doc.py`.",
        "",
        "Worst-joint RMSE (rad, 2-20 s) of the constant-J_bar law and of `scheduled_tde` with its "
        "gains, and the ratio (constant / scheduled: above 1 the schedule is better):",
        "",
        "| case | `proposed` | " + " | ".join(f"`{b.replace('=', ' = ')}`" for b in betas) + " |",
        "|---|---:|" + "---:|" * len(betas),
    ]
    for case, row in acc.items():
        cells = [f"{_g(row[b]['rmse_worst'])} ({row[b]['gain']:.2f}x)" if row[b]["gain"]
                 else "diverged" for b in betas]  # fmt: skip
        lines.append(f"| {case} | {_g(row['proposed']['rmse_worst'])} | " + " | ".join(cells) + " |")
    layers = [k for k in next(iter(acc.values()))
              if k == "adaptive_scheduled" or k.startswith("layer=")]  # fmt: skip
    if layers:
        lines += [
            "",
            "`adaptive_scheduled` (section 7: beta adapted online from 0.7 in [0.7, beta_max], "
            "`beta_max` the robot's), worst-joint RMSE and ratio to the constant law, and the "
            "adapted beta (peak over the run / mean over the RMSE window). The default layer "
            "is 0.1 rad/s; the smaller layers are reported, not chosen from:",
            "",
            "| case | beta_max | " + " | ".join(
                "default (`beta_layer = 0.1`)" if k == "adaptive_scheduled"
                else f"`beta_layer = {k.split('=')[1]}`" for k in layers) + " |",
            "|---|---:|" + "---:|" * len(layers),
        ]
        for case, row in acc.items():
            cells = []
            for k in layers:
                v = row[k]
                cells.append(f"{_g(v['rmse_worst'])} ({v['gain']:.2f}x; beta {v['beta_peak']:.2f}"
                             f" / {v['beta_mean_window']:.2f})" if v["gain"] else "diverged")  # fmt: skip
            lines.append(f"| {case} | {row[layers[0]]['beta_max_bound']:.4g} | "
                         + " | ".join(cells) + " |")  # fmt: skip
    floor = fig.get("sensing_floor")
    if floor:
        lines += [
            "",
            "What limits the sensed runs (the Panda and the UR5 with 10 % heavier links, the "
            "default disturbance): worst-joint RMSE (and its joint) with a 2^20- and a 2^28-count "
            "encoder, the velocity by finite differences of the measured position or measured "
            "exactly; the last column is the encoder's own floor, one count / sqrt(12) (the RMS "
            "of a uniform quantisation error):",
            "",
            "| case | `proposed` | `scheduled_tde` (constant / scheduled) | one count / sqrt(12) |",
            "|---|---:|---:|---:|",
        ]
        for case, row in floor.items():
            a, b = row["proposed"], row["scheduled_tde"]
            cell_a = (f"{_g(a['rmse_worst'])} (joint {a['worst_joint']})"
                      if a["status"] == "ok" else a["status"])  # fmt: skip
            cell_b = (f"{_g(b['rmse_worst'])} (joint {b['worst_joint']}; "
                      f"{a['rmse_worst'] / b['rmse_worst']:.2f}x)"
                      if b["status"] == "ok" and a["status"] == "ok" else b["status"])  # fmt: skip
            lines.append(f"| {case.replace('_', ' ')} | {cell_a} | {cell_b} | "
                         f"{row['count_rms_rad']:.2g} |")  # fmt: skip
    laws = [c for c in ("ctc", "proposed", "scheduled_tde", "adaptive_scheduled")
            if all(c in r for r in corpus["arms"].values() if "refused" not in r)]  # fmt: skip
    lines += [
        "",
        "The corpus of [robots.md](robots.md) (2 s default task, RMSE over 1-2 s, closed-form "
        "plant), default settings:",
        "",
        "| arm | " + " | ".join(f"`{c}`" for c in laws) + " |",
        "|---|" + "---:|" * len(laws),
    ]
    for arm, row in corpus["arms"].items():
        if "refused" in row:
            lines.append(f"| `{arm}` | refused before the run (see robots.md) |" + " |" * (len(laws) - 1))
            continue
        cells = []
        for c in laws:
            v = row[c]
            cells.append(_g(v["rmse_worst"]) if v["status"] == "ok" else v["status"])
        lines.append(f"| `{arm}` | " + " | ".join(cells) + " |")
    missed = corpus["missed"]
    lines += [
        "",
        f"Arms where `ctc` tracks to 2e-2 rad: {corpus['judged']}; `scheduled_tde` tracks to "
        f"1e-3 rad or better on {corpus['met']} of them"
        + (f" (not on {', '.join(missed)})." if missed else ".")
        + (f" `adaptive_scheduled`: on {corpus['met_adaptive_scheduled']}"
           + (f" (not on {', '.join(corpus['missed_adaptive_scheduled'])})."
              if corpus["missed_adaptive_scheduled"] else ".")
           if "met_adaptive_scheduled" in corpus else ""),
        "",
        "The cost of a step, with the inertia matrix these laws need: section 5's table "
        "(`benchmarks/bench_controller_cost.py`).",
    ]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when the doc is out of date")
    args = ap.parse_args()
    data = json.loads(RESULTS.read_text(encoding="utf-8"))
    text = DOC.read_text(encoding="utf-8")
    pat = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if not pat.search(text):
        print(f"{DOC}: no {BEGIN} ... {END} block", file=sys.stderr)
        return 2
    new = pat.sub(lambda _: f"{BEGIN}\n{block(data)}\n{END}", text)
    if args.check:
        return 0 if new == text else 1
    DOC.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
