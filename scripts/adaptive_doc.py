"""Write the measured blocks of docs/adaptive.md section 5 from the benchmarks' JSON files:

* ``adaptive-accuracy``: the extended laws against the constant-J_bar law, from
  benchmarks/results/bench_adaptive.json (``python benchmarks/bench_adaptive.py``);
* ``controller-cost``: every registered controller's cost per sample in the compiled loop,
  measured by replaying a recorded run, from benchmarks/results/bench_controller_cost.json
  (``python benchmarks/bench_controller_cost.py``);
* ``adaptive-corpus``: the corpus of arms, from benchmarks/results/adaptive_corpus.json
  (``python scripts/adaptive_corpus.py --json benchmarks/results/adaptive_corpus.json``);
* ``adaptive-targets``: issue 17's targets against every variant, judged here from those three
  and benchmarks/results/bench_scheduled.json (the scheduled laws, section 7).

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
SCHEDULED = ROOT / "benchmarks" / "results" / "bench_scheduled.json"
CORPUS = ROOT / "benchmarks" / "results" / "adaptive_corpus.json"
KEY, ACC_KEY, CORPUS_KEY, GLANCE_KEY = (
    "controller-cost",
    "adaptive-accuracy",
    "adaptive-corpus",
    "adaptive-targets",
)
CTC_TOL, CORPUS_TARGET = 2e-2, 1e-3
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


def _robots(fig: dict) -> list[str]:
    """The robots of bench_controller_cost's figures (not its ``issue_day`` part)."""
    return [r for r in fig if isinstance(fig[r], dict) and r != "issue_day"]


def block(data: dict) -> str:
    fig = data["figures"]
    robots = _robots(fig)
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
        f"Within {TARGET}x the proposed step as it is now, on every arm: "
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
    if "issue_day" in fig:
        lines += ["", *issue_day_lines(fig["issue_day"])]
    return "\n".join(lines) + "\n"


def issue_day_lines(day: dict) -> list[str]:
    """The table of ``bench_controller_cost.py --baseline-tree``: the step against the proposed
    step of the day issue 17 was filed."""
    robots = [r for r in day if isinstance(day[r], dict)]
    lines = [
        "Against the proposed step *of the day issue 17 was filed* (its wording: \"at most 1.5x "
        f"today's proposed step\"): commit `{day['baseline_commit'][:7]}`, whose proposed law "
        "computed its fractional powers with `pow`, measured by `python "
        "benchmarks/bench_controller_cost.py --baseline-tree DIR` (DIR a checkout of that "
        "commit). Each tree runs in its own processes, the two alternately, "
        f"{day['processes']} processes each of {day['rounds']} replays; the best per sample and "
        "the ratio to that day's proposed step (its run's worst-joint RMSE identifies it):",
        "",
        "| controller | " + " | ".join(robots) + " |",
        "|---|" + "---:|" * len(robots),
        "| `proposed` of the issue's day | " + " | ".join(
            f"{day[r]['baseline_proposed']['best_s'] * 1e9:.0f} ns (RMSE "
            f"{_e(day[r]['baseline_proposed']['rmse_worst'])} rad)" for r in robots) + " |",
    ]  # fmt: skip
    for c in ["proposed", *ADAPTIVE]:
        if c not in day[robots[0]]:
            continue
        lines.append(f"| `{c}` | " + " | ".join(
            f"{day[r][c]['best_s'] * 1e9:.0f} ns ({day[r][c]['ratio_to_issue_day']:.2f}x)"
            for r in robots) + " |")  # fmt: skip
    every = [a for a in ADAPTIVE
             if all(day[r].get(a, {}).get("ratio_to_issue_day", 1e9) <= TARGET for r in robots)]  # fmt: skip
    lines += ["", f"Within {TARGET}x the issue day's proposed step on every arm: "
              + (", ".join(f"`{a}`" for a in every) or "none") + "."]  # fmt: skip
    return lines


def _cell(v) -> str:
    if v is None:
        return ""
    return v if isinstance(v, str) else f"{v:.2e}"


def _in_scope(row: dict) -> bool:
    ctc = row.get("runs", {}).get("ctc")
    return "refused" not in row and isinstance(ctc, float) and ctc <= CTC_TOL


def corpus_block(rows: list) -> str:
    """The corpus table of ``scripts/adaptive_corpus.py --json`` and its verdict."""
    laws = ACC_LAWS
    lines = [
        "| arm | ctc | " + " | ".join(laws) + " | best extended law <= 1e-3 |",
        "|---|---:|" + "---:|" * len(laws) + "---|",
    ]
    missed = []
    for o in rows:
        if "refused" in o:
            lines.append(f"| `{o['arm']}` | refused | " + " | ".join("" for _ in laws) + " | |")
            continue
        runs = o["runs"]
        ext = [runs[c] for c in laws[1:] if isinstance(runs.get(c), float)]
        verdict = ""
        if _in_scope(o):
            best = min(ext) if ext else None
            ok = best is not None and best <= CORPUS_TARGET
            verdict = ("yes" if ok else "no") + (
                f" ({best:.1e})" if best is not None else " (none ran)"
            )
            if not ok:
                missed.append(o["arm"])
        lines.append(f"| `{o['arm']}` | {_cell(runs.get('ctc'))} | "
                     + " | ".join(_cell(runs.get(c)) for c in laws) + f" | {verdict} |")  # fmt: skip
    n = sum(_in_scope(o) for o in rows)
    lines += [
        "",
        f"Arms where `ctc` tracks to {CTC_TOL:g} rad: {n}; one of the four laws above "
        f"tracks to {CORPUS_TARGET:g} rad or better on {n - len(missed)}"
        + (f" (not on {', '.join(f'`{m}`' for m in missed)})." if missed else "."),
    ]
    return "\n".join(lines) + "\n"


def _corpus_met(rows: list, law: str) -> tuple[int, int]:
    scope = [o for o in rows if _in_scope(o)]
    met = [o for o in scope if isinstance(o["runs"].get(law), float)
           and o["runs"][law] <= CORPUS_TARGET]  # fmt: skip
    return len(met), len(scope)


def targets_block(data: dict) -> str:
    """Issue 17's targets against every variant, judged from the four JSON files."""
    from tdsmc.controllers import ScheduledTDEParams

    acc = data["accuracy"]["figures"]["accuracy"]
    sch = data["scheduled"]["figures"]
    cost = data["cost"]["figures"]
    rows = data["corpus"]
    beta = f"beta={ScheduledTDEParams().beta:g}"

    def ratio(case: str, law: str):
        if law in ACC_LAWS:
            a = acc[case]
            return (
                a[law]["rmse_worst"] / a["proposed"]["rmse_worst"]
                if a[law]["status"] == "ok"
                else None
            )
        g = sch["accuracy"][case][beta if law == "scheduled_tde" else law]["gain"]
        return 1.0 / g if g else None

    def mark(ok: bool) -> str:
        return "**met**" if ok else "missed"

    header = "| target | " + " | ".join(f"`{a}`" for a in ADAPTIVE) + " |"
    lines = [header, "|---|" + "---|" * len(ADAPTIVE)]
    for robot, name in (("panda", "Panda"), ("ur5", "UR5")):
        cells = []
        for a in ADAPTIVE:
            r = ratio(f"{robot}/ideal", a)
            cells.append("diverged" if r is None else f"{r:.3g}x: {mark(r <= 0.1)}")
        lines.append(
            f"| {name}, 10 % heavier links: RMSE <= 0.1x the constant law's | "
            + " | ".join(cells)
            + " |"
        )
    cells = []
    for a in ADAPTIVE:
        r = ratio("fara_at2/ideal", a)
        cells.append("diverged" if r is None else f"{r:.3g}x: {mark(r <= 1.2)}")
    lines.append("| FARA AT2, paper scenario: RMSE <= 1.2x | " + " | ".join(cells) + " |")
    def step_row(against: str, rows: dict, robots: list, key: str) -> str:
        worst = [max(rows[r][a][key] for r in robots) for a in ADAPTIVE]
        return (f"| step <= {TARGET}x the proposed step {against} (worst of the three arms) | "
                + " | ".join(f"{w:.2f}x: {mark(w <= TARGET)}" for w in worst) + " |")  # fmt: skip

    lines.append(step_row("as it is now", cost, _robots(cost), "ratio"))
    day = cost.get("issue_day")
    if day is not None:  # the issue's wording: "today's proposed step", the day it was filed
        days = [r for r in day if isinstance(day[r], dict)]
        lines.append(step_row("of the issue's day", day, days, "ratio_to_issue_day"))
    left = [c for c, row in acc.items() if row["ppc"].get("funnel_left")]
    cells = ["" for _ in ADAPTIVE]
    cells[ADAPTIVE.index("ppc")] = f"left in {len(left)} of {len(acc)} runs: " + mark(not left)
    lines.append("| prescribed performance: never leaves its funnel | " + " | ".join(cells) + " |")
    cells = []
    for a in ADAPTIVE:
        if a in ACC_LAWS:
            m, n = _corpus_met(rows, a)
        else:
            c = sch["corpus"]
            m, n = (
                (c["met"], c["judged"])
                if a == "scheduled_tde"
                else (c["met_adaptive_scheduled"], c["judged"])
            )
        cells.append(f"{m} of {n}: {mark(m == n)}")
    lines.append(
        f"| corpus: <= {CORPUS_TARGET:g} rad where `ctc` tracks to {CTC_TOL:g} | "
        + " | ".join(cells)
        + " |"
    )
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when the doc is out of date")
    args = ap.parse_args()
    text = DOC.read_text(encoding="utf-8")
    data = {k: json.loads(p.read_text(encoding="utf-8")) for k, p in
            (("accuracy", ACCURACY), ("scheduled", SCHEDULED), ("cost", RESULTS), ("corpus", CORPUS))}  # fmt: skip
    blocks = ((ACC_KEY, accuracy_block(data["accuracy"])), (KEY, block(data["cost"])),
              (CORPUS_KEY, corpus_block(data["corpus"])), (GLANCE_KEY, targets_block(data)))  # fmt: skip
    new = text
    for key, body in blocks:
        if f"<!-- {key}:begin" not in text:
            print(f"{DOC}: no <!-- {key}:begin --> ... <!-- {key}:end --> block", file=sys.stderr)
            return 2
        new = replace_section(new, key, body)
    return check_or_write(DOC, text, new, args.check,
                          "benchmarks/results/bench_{adaptive,scheduled,controller_cost}.json "
                          "and adaptive_corpus.json")  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())
