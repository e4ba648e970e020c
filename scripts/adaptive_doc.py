"""Write the two measured tables of docs/adaptive.md section 5: the accuracy of the extended
laws against the constant-J_bar law, from benchmarks/results/bench_adaptive.json (``python
benchmarks/bench_adaptive.py``), and every registered controller's cost per sample in the
compiled loop, measured by replaying a recorded run, from
benchmarks/results/bench_controller_cost.json (``python benchmarks/bench_controller_cost.py``),
with issue 17's step target (an adaptive variant at most 1.5x the proposed step) judged from
the figures.

    python scripts/adaptive_doc.py            # rewrites the blocks between the markers
    python scripts/adaptive_doc.py --check    # exits 1 when the doc differs from the JSONs
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _readme import check_or_write, replace_section  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "adaptive.md"
RESULTS = ROOT / "benchmarks" / "results" / "bench_controller_cost.json"
ACCURACY = ROOT / "benchmarks" / "results" / "bench_adaptive.json"
KEY, ACC_KEY = "controller-cost", "adaptive-accuracy"
#: the laws of the accuracy table (bench_adaptive.py), the constant-J_bar law first
ACC_LAWS = ("proposed", "adaptive_tde", "adaptive_s", "adaptive_gain", "ppc")
#: the variants the target is about, in the order of docs/adaptive.md's sections
ADAPTIVE = ("adaptive_tde", "adaptive_s", "adaptive_gain", "ppc", "scheduled_tde",
            "adaptive_scheduled")  # fmt: skip
TARGET = 1.5


def _load(machine: list[str]) -> str:
    return machine[-1].split(": ", 1)[1].split(" (")[0]


def _e(x: float) -> str:
    """``1.06e-7`` (three digits, the exponent without padding)."""
    m, e = f"{x:.2e}".split("e")
    return f"{m}e{int(e)}"


def accuracy_block(data: dict) -> str:
    acc = data["figures"]["accuracy"]
    lines = [
        f"Measured by `python benchmarks/bench_adaptive.py` on {data['cpu']} "
        f"({data['logical_cpus']} logical CPUs, load average {_load(data['machine'])} at the "
        "start; the RMSE does not depend on the machine); written here by "
        "`python scripts/adaptive_doc.py`. Worst-joint RMSE (rad, 2-20 s) and its ratio to the "
        "constant law (below 1 the variant is better):",
        "",
        "| robot | sensing | proposed (constant J̄) | adaptive_tde | adaptive_s | adaptive_gain "
        "| ppc (left the funnel?) |",
        "|---|---|---|---|---|---|---|",
    ]
    for case, row in acc.items():
        robot, sensing = case.split("/")
        base = row["proposed"]["rmse_worst"]
        cells = [_e(base)]
        for law in ACC_LAWS[1:]:
            m = row[law]
            if m["status"] != "ok":
                cells.append(m["status"])
                continue
            c = f"{_e(m['rmse_worst'])} ({m['rmse_worst'] / base:.2f}x"
            if m.get("funnel_left") is not None:
                c += ", yes" if m["funnel_left"] else ", no"
            cells.append(c + ")")
        lines.append(f"| {robot} | {sensing} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def block(data: dict) -> str:
    fig = data["figures"]
    robots = [r for r in fig if isinstance(fig[r], dict)]
    names = ["proposed"] + [a for a in ADAPTIVE if a in fig[robots[0]]]
    names += sorted(c for c in fig[robots[0]]
                    if isinstance(fig[robots[0]][c], dict) and c not in names)  # fmt: skip
    lines = [
        f"Measured by `python benchmarks/bench_controller_cost.py` on {data['cpu']} "
        f"({data['logical_cpus']} logical CPUs, 1/5/15-min load average {_load(data['machine'])} "
        "at the start); written here by `python scripts/adaptive_doc.py`. Each "
        "controller with its defaults is run once (the FARA AT2 on the paper's scenario, the "
        "Panda and the UR5 on their 20 s tasks with 10 % heavier links, ideal sensing), then "
        "its run is replayed through the loop's own compiled controller sample (the nominal "
        "model when the law uses it, the kernel, the saturation) from a compiled loop, and the "
        "replayed torques are checked against the run's, bit for bit, before the time is taken"
        + (" (all equal)" if fig.get("replays_equal") else " (SOME DIFFERED)")
        + ". The controllers are replayed in turn, round after round; the best replay per "
        "sample, and the ratio to `proposed`:",
        "",
        "| controller | " + " | ".join(robots) + " |",
        "|---|" + "---:|" * len(robots),
    ]
    for c in names:
        cells = []
        for r in robots:
            m = fig[r].get(c, {})
            cells.append(f"{m['best_s'] * 1e9:.0f} ns ({m['ratio']:.2f}x)"
                         if "best_s" in m else m.get("status", ""))  # fmt: skip
        lines.append(f"| `{c}` | " + " | ".join(cells) + " |")
    lines.append("| one CRBA alone | " + " | ".join(
        f"{fig[r]['crba_alone_s'] * 1e9:.0f} ns" if "crba_alone_s" in fig[r] else ""
        for r in robots) + " |")  # fmt: skip
    within = {a: [r for r in robots if fig[r].get(a, {}).get("ratio", 1e9) <= TARGET]
              for a in ADAPTIVE}  # fmt: skip
    every = [a for a in ADAPTIVE if len(within[a]) == len(robots)]
    some = [a for a in ADAPTIVE if a not in every]
    lines += [
        "",
        f"Within the target ({TARGET}x the proposed step) on every arm: "
        + (", ".join(f"`{a}`" for a in every) or "none")
        + "."
        + (
            ""
            if not some
            else " Not on every arm: "
            + "; ".join(
                f"`{a}` ({max(fig[r][a]['ratio'] for r in robots if 'ratio' in fig[r].get(a, {})):.2f}x"
                f" at worst, within on {', '.join(within[a]) or 'none'})"
                for a in some
            )
            + "."
        ),
    ]
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when the doc is out of date")
    args = ap.parse_args()
    text = DOC.read_text(encoding="utf-8")
    new = text
    for key, path, fn in ((ACC_KEY, ACCURACY, accuracy_block), (KEY, RESULTS, block)):
        if f"<!-- {key}:begin" not in text:
            print(f"{DOC}: no <!-- {key}:begin --> ... <!-- {key}:end --> block", file=sys.stderr)
            return 2
        new = replace_section(new, key, fn(json.loads(path.read_text(encoding="utf-8"))))
    return check_or_write(
        DOC,
        text,
        new,
        args.check,
        "benchmarks/results/bench_adaptive.json and bench_controller_cost.json",
    )


if __name__ == "__main__":
    raise SystemExit(main())
