"""Write the measured tables of docs/adaptive.md section 6 (the scheduled J_bar) from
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
    acc, corpus, step = fig["accuracy"], fig["corpus"], fig["step"]
    betas = [k for k in next(iter(acc.values())) if k.startswith("beta=")]
    lines = [
        f"Measured by `python benchmarks/bench_scheduled.py` on {data['cpu']} "
        f"({data['logical_cpus']} logical CPUs; 1/5/15-min load average "
        f"{data['machine'][-1].split(': ', 1)[1].split(' (')[0]} at the start: the RMSE does not "
        "depend on the machine, the step times do); written here by "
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
    lines += [
        "",
        "The corpus of [robots.md](robots.md) (2 s default task, RMSE over 1-2 s, closed-form "
        "plant), default settings:",
        "",
        "| arm | `ctc` | `proposed` | `scheduled_tde` |",
        "|---|---:|---:|---:|",
    ]
    for arm, row in corpus["arms"].items():
        if "refused" in row:
            lines.append(f"| `{arm}` | refused before the run (see robots.md) | | |")
            continue
        cells = []
        for c in ("ctc", "proposed", "scheduled_tde"):
            v = row[c]
            cells.append(_g(v["rmse_worst"]) if v["status"] == "ok" else v["status"])
        lines.append(f"| `{arm}` | " + " | ".join(cells) + " |")
    missed = corpus["missed"]
    lines += [
        "",
        f"Arms where `ctc` tracks to 2e-2 rad: {corpus['judged']}; `scheduled_tde` tracks to "
        f"1e-3 rad or better on {corpus['met']} of them"
        + (f" (not on {', '.join(missed)})." if missed else "."),
        "",
        "Step cost (compiled kernel alone on ready arrays, median; the loop also computes the "
        "inertia matrix, one CRBA):",
        "",
        "| robot | `proposed` | `scheduled_tde` | CRBA | ratio, kernel | ratio, with the CRBA |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for robot, r in step.items():
        lines.append(f"| {robot} | {r['proposed'] * 1e9:.0f} ns | {r['scheduled_tde'] * 1e9:.0f} ns | "
                     f"{r['crba'] * 1e9:.0f} ns | {r['ratio_kernel']:.2f} | "
                     f"{r['ratio_with_crba']:.2f} |")  # fmt: skip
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
