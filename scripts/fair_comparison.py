"""The README's "Fair comparison" section, from the result of the equal-budget tuning.

    python scripts/fair_comparison.py --run fair      # tune + evaluate (a few minutes), then write
    python scripts/fair_comparison.py --from fair     # take fair/comparison.json, then write
    python scripts/fair_comparison.py [--check]       # from the stored result only

``--run DIR`` runs ``tdsmc tune --study studies/fair_comparison.toml --controller all --out DIR``
(resumable: rerun it after an interruption). ``--run`` and ``--from`` copy
``DIR/comparison.json`` to ``studies/fair_comparison.json`` (the stored result, committed). The
section between the ``<!-- fair:begin -->`` / ``<!-- fair:end -->`` markers of README.md is then
written from the stored result. ``--check`` writes nothing and exits 1 when README.md differs
(tests/test_tune.py does the same).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _readme import check_or_write, replace_section, wrap_words  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
STUDY = ROOT / "studies" / "fair_comparison.toml"
RESULT = ROOT / "studies" / "fair_comparison.json"
LABELS = {"ntsmc": "NTSMC", "nftsmc": "NFTSMC", "gntsmc": "GNTSMC", "proposed": "Proposed"}
NAME = "fair"


def _g(x, spec=".3g") -> str:
    return "n/a" if x is None else format(x, spec)


def _ranking(summary: dict, which: str, key: str = "rmse_rad_median") -> list[str]:
    have = [(d[which][key], c) for c, d in summary.items() if which in d and d[which][key] is not None]
    return [c for _, c in sorted(have)]


def render(doc: dict) -> str:
    s = doc["summary"]
    obj = doc["objective"]
    n_h = doc["n_holdout_conditions"]
    study = Path(doc["study"]).name
    out = wrap_words(
        f"Would the baselines lose if they were tuned as carefully as the proposed controller? "
        f"Each controller of the paper was tuned by Optuna (TPE, seed {doc['seed']}) with the "
        f"same budget, {doc['trials_per_controller']} trials (diverged ones included), the same "
        f"objective (mean RMSE + {obj['effort_weight_rad']:g} rad x effort + "
        f"{obj['chattering_weight_rad']:g} rad x chattering, torques divided by their limits; "
        f"[docs/tuning.md](docs/tuning.md)) and the same {doc['n_tuning_conditions']} sampled "
        f"conditions of `studies/{study}`, then run beside the paper's Table 1 gains on {n_h} "
        f"held-out conditions (the same factors, seed {doc['holdout_seed']}; paired). Over the "
        "held-out conditions: RMSE (mean over joints, rad) mean, median and worst; effort (RMS "
        "torque / limit), chattering (RMS torque above 50 Hz / limit) and J, means; how many "
        "conditions the tuned gains do better on:"
    ) + [
        "",
        "| controller | gains | RMSE mean | RMSE median | RMSE worst | effort | chattering | objective J | tuned better (J; RMSE) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in doc["controllers"]:
        d = s[c]
        for which in ("paper", "tuned"):
            if which not in d:
                out.append(f"| {LABELS.get(c, c)} | {which} | no completed trial | | | | | | |")
                continue
            e = d[which]
            fails = "" if e["n_ok"] == e["n"] else f" ({e['n'] - e['n_ok']} of {e['n']} runs failed)"
            better = ""
            if which == "tuned":
                better = f"{d['tuned_better_value']}/{d['n_pairs']}; {d['tuned_better_rmse']}/{d['n_pairs']}"
            out.append(
                f"| {LABELS.get(c, c)} | {which} | {_g(e['rmse_rad'])}{fails} | "
                f"{_g(e['rmse_rad_median'])} | {_g(e['rmse_rad_max'])} | {_g(e['effort'])} | "
                f"{_g(e['chattering'])} | {_g(e['value'])} | {better} |"
            )
    out.append("")
    rp, rt = _ranking(s, "paper"), _ranking(s, "tuned")
    lab = lambda xs: " < ".join(LABELS.get(c, c) for c in xs)  # noqa: E731
    txt = (
        f"Ranking by median held-out RMSE with the paper's gains: {lab(rp)}; with the tuned gains: "
        f"{lab(rt)}" + (" (the same order)." if rp == rt else " (the order changes).")
    )
    if "proposed" in s and "tuned" in s["proposed"] and len(rt) > 1:
        base_t = [c for c in rt if c != "proposed"][0]
        base_p = [c for c in rp if c != "proposed"][0]
        key = "rmse_rad_median"
        pt = s["proposed"]["tuned"][key]
        pp = s["proposed"]["paper"][key]
        txt += (
            f" The proposed controller's median RMSE is {s[base_p]['paper'][key] / pp:.3g}x below "
            f"the best baseline's with the paper's gains ({LABELS.get(base_p, base_p)}) and "
            f"{s[base_t]['tuned'][key] / pt:.3g}x below the best tuned baseline's "
            f"({LABELS.get(base_t, base_t)}) when every controller is tuned."
        )
    spread = [c for c in doc["controllers"] if s[c]["paper"]["rmse_rad_max"] is not None
              and s[c]["paper"]["rmse_rad_max"] > 10 * s[c]["paper"]["rmse_rad_median"]]  # fmt: skip
    if spread:
        txt += (
            " With the paper's gains, "
            + ", ".join(f"{LABELS.get(c, c)}'s worst held-out RMSE is "
                        f"{s[c]['paper']['rmse_rad_max'] / s[c]['paper']['rmse_rad_median']:.3g}x "
                        "its median" for c in spread)  # fmt: skip
            + " (see `comparison.csv` for the conditions)."
        )
    chat = [c for c in doc["controllers"] if "tuned" in s[c]
            and s[c]["tuned"]["chattering"] is not None and s[c]["paper"]["chattering"] is not None
            and s[c]["tuned"]["chattering"] > 1.1 * s[c]["paper"]["chattering"]]  # fmt: skip
    if chat:
        txt += (
            " Tuned, " + ", ".join(
                f"{LABELS.get(c, c)} ({s[c]['paper']['chattering']:.3g} to "
                f"{s[c]['tuned']['chattering']:.3g})" for c in chat)  # fmt: skip
            + " chatter more than with the paper's gains: at this chattering weight the "
            "objective lets a law trade chattering for accuracy."
        )
    worse = [c for c in doc["controllers"] if "tuned" in s[c]
             and s[c]["tuned"]["value"] is not None and s[c]["paper"]["value"] is not None
             and s[c]["tuned"]["value"] > s[c]["paper"]["value"]]  # fmt: skip
    if worse:
        txt += (
            " With this budget the tuner did not beat the paper's hand-tuned gains on the "
            f"held-out objective for {', '.join(LABELS.get(c, c) for c in worse)}."
        )
    tw = sum(t["wall_time_s"] for t in doc["tuning"].values())
    m = doc["machine"]
    load = m.get("load_1_5_15_min_at_end")
    txt += (
        f" Cost: {tw:.0f} s of tuning ({len(doc['controllers'])} x "
        f"{doc['trials_per_controller']} trials x {doc['n_tuning_conditions']} runs of 20 s) and "
        f"{doc['evaluation_wall_time_s']:.0f} s of held-out evaluation on {m['cpu']}, "
        f"{m['logical_cpus']} logical CPUs"
        + (f" (1-min load {load[0]:.1f} at the end"
           + (": a busy machine, so these times are pessimistic)" if load[0] > m["logical_cpus"]
              else ")") if load else "")  # fmt: skip
        + ". Reproduce: `tdsmc tune --study studies/fair_comparison.toml --controller all --out "
        "fair`, then `python scripts/fair_comparison.py --from fair`."
    )
    out += wrap_words(txt)
    return "\n".join(out)


def section(text: str) -> str:
    begin, end = f"<!-- {NAME}:begin", f"<!-- {NAME}:end -->"
    a = text.index(begin)
    a = text.index("\n", a) + 1
    return text[a : text.index(end, a)].rstrip("\n")


def replace(text: str, body: str) -> str:
    return replace_section(text, NAME, body + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--run", metavar="DIR", help="tune and evaluate into DIR first")
    g.add_argument("--from", dest="from_", metavar="DIR", help="take DIR/comparison.json")
    ap.add_argument("--readme", type=Path, default=README)
    ap.add_argument("--result", type=Path, default=RESULT)
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md differs")
    args = ap.parse_args(argv)
    src = args.run or args.from_
    if args.run:
        # compile the kernels first, so that the tuning's wall times are the tuning's
        warm = ("import tdsmc; sc = tdsmc.Scenario().with_overrides({'time.duration_s': 0.01, "
                "'metrics.rmse_window_s': [0.0, 0.01]}); "
                "tdsmc.simulate_many([(sc, c) for c in ('ntsmc', 'nftsmc', 'gntsmc', 'proposed')])")
        subprocess.check_call([sys.executable, "-c", warm])
        out = Path(args.run).resolve()
        out = str(out.relative_to(ROOT)) if out.is_relative_to(ROOT) else str(out)
        cmd = [sys.executable, "-m", "tdsmc", "tune", "--study",
               str(STUDY.relative_to(ROOT)), "--controller", "all", "--out", out]  # fmt: skip
        code = subprocess.call(cmd, cwd=ROOT)  # the result names the study as the README does
        if code:
            return code
    if src:
        shutil.copyfile(Path(src) / "comparison.json", args.result)
        print(f"{args.result} updated")
    doc = json.loads(args.result.read_text())
    text = args.readme.read_text()
    new = replace(text, render(doc))
    return check_or_write(args.readme, text, new, args.check, "the stored fair comparison")


if __name__ == "__main__":
    sys.exit(main())
