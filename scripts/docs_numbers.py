"""Write the generated sections of docs/ from the shipped files they describe.

    python scripts/docs_numbers.py [--check]

* docs/studies.md, ``shipped-studies``: the table of the shipped study files, every figure
  (factors and their ranges, fixed overrides, conditions, controllers, runs) read from the file
  and its plan (``tdsmc.studies.make_plan``); only the question each study asks is prose.

A section is the text between ``<!-- KEY:begin ... -->`` and ``<!-- KEY:end -->`` (as in the
README, scripts/_readme.py). ``--check`` writes nothing and exits 1 when a page differs from
what the files give (tests/test_docs.py runs it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))

from _readme import replace_section  # noqa: E402

#: the shipped studies of docs/studies.md's table, in its order, with the question each asks
#: (words only: every figure of the table is read from the file)
STUDIES = {
    "montecarlo_paper": "the paper's scenario with sensors on (quantising encoder, position "
    "noise, finite-difference velocity) over the disturbance amplitudes and the baselines' "
    "inertia scale",
    "sampling": "the sampling period K, which is also the TDE delay (the plant integrated at "
    "K/10, the paper's gains at every K)",
    "model_error": "a payload and heavier or lighter links in the true plant, on the FARA AT2 "
    "(the file's comments: how to run it on the Panda)",
    "sensors": "encoder resolution, position noise and measurement delay, with "
    "finite-difference velocity (a full grid: each factor's effect with the others fixed)",
}


def _num(x) -> str:
    """A value as the file writes it (an integer power of two >= 1024 as 2^k)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return f"`{x!r}`" if isinstance(x, str) else str(x)
    if isinstance(x, int):
        return f"2^{x.bit_length() - 1}" if x >= 1024 and x & (x - 1) == 0 else str(x)
    return repr(float(x)) if x != int(x) else str(int(x))


def describe_factor(f) -> str:
    """One factor of a study file, as written in it: ``path``: distribution and its bounds or
    values."""
    if f.values is not None:
        vals = f.values
        shown = ", ".join(_num(v) for v in vals)
        kind = f.distribution or "values"
        return f"`{f.path}`: {kind} of {len(vals)} ({shown})"
    if f.distribution == "normal":
        return f"`{f.path}`: normal, mean {_num(f.mean)}, std {_num(f.std)}"
    return f"`{f.path}`: {f.distribution} {_num(f.low)} to {_num(f.high)}"


def study_row(name: str) -> tuple[str, dict]:
    """The table row of ``studies/NAME.toml`` and the numbers it quotes."""
    from tdsmc.studies import load_study, make_plan

    study = load_study(ROOT / "studies" / f"{name}.toml")
    plan = make_plan(study)
    spec = study.spec
    factors = "; ".join(describe_factor(f) for f in spec.factor) or "none"
    fixed = "; ".join(f"`{k}` = {_num(v)}" for k, v in spec.overrides.items())
    what = factors + (f". Fixed: {fixed}" if fixed else "")
    n_c, n_ctrl, n_r = len(plan.conditions), len(spec.study.controllers), len(plan.runs)
    mode = "grid" if spec.study.mode == "grid" else "random, seed " + str(spec.study.seed)
    row = (f"| `studies/{name}.toml` | {STUDIES[name]} | {what} | {n_c} conditions ({mode}) "
           f"x {n_ctrl} controllers = **{n_r}** |")  # fmt: skip
    return row, {"conditions": n_c, "controllers": n_ctrl, "runs": n_r}


def render_shipped_studies() -> str:
    lines = [
        "| file | question | factors (as sampled) | runs |",
        "|---|---|---|---|",
    ]
    lines += [study_row(name)[0] for name in STUDIES]
    return "\n".join(lines) + "\n"


#: (page, section key, renderer)
SECTIONS = [("studies.md", "shipped-studies", render_shipped_studies)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a page differs")
    ap.add_argument("--docs", default=str(DOCS), help="the docs folder (default: docs/)")
    args = ap.parse_args(argv)
    docs = Path(args.docs)
    rc = 0
    for page, key, render in SECTIONS:
        path = docs / page
        old = path.read_text(encoding="utf-8")
        new = replace_section(old, key, render())
        if new == old:
            continue
        if args.check:
            print(f"{path}: section {key} differs from the files it describes "
                  "(run python scripts/docs_numbers.py)", file=sys.stderr)  # fmt: skip
            rc = 1
        else:
            path.write_text(new, encoding="utf-8")
            print(f"{path} updated")
    return rc


if __name__ == "__main__":
    sys.exit(main())
