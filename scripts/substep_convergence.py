"""Choose the default RK4 substeps per control sample by a convergence study.

For N = 1, 2, 4, ..., 64 run the paper scenario and report each controller's RMSE (2-20 s) and
the largest relative change per joint when N doubles. The default is the smallest N for which the
RMSE of ``ctc`` and of ``proposed`` changes by less than 1 % on every joint when N doubles.

    python scripts/substep_convergence.py [--out docs/substeps.md]
"""

from __future__ import annotations

import argparse

import numpy as np

from tdsmc import Scenario, simulate
from tdsmc.io import atomic_write_text

NS = (1, 2, 4, 8, 16, 32, 64)
CONTROLLERS = ("ctc", "proposed", "ntsmc", "nftsmc", "gntsmc")
DECIDING = ("ctc", "proposed")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=None, help="write a Markdown table here")
    args = ap.parse_args()
    sc = Scenario()
    rmse = {c: {n: simulate(sc, c, substeps=n).rmse for n in NS} for c in CONTROLLERS}
    lines = [
        "| controller | N | RMSE joint 1 | RMSE joint 2 | RMSE joint 3 | max rel. change N -> 2N |",
        "|---|---|---|---|---|---|",
    ]
    change = {}
    for c in CONTROLLERS:
        for a, b in zip(NS[:-1], NS[1:], strict=True):
            change[c, a] = float(np.max(np.abs(rmse[c][b] - rmse[c][a]) / rmse[c][b]))
        for n in NS:
            r = rmse[c][n]
            ch = f"{100 * change[c, n]:.3g} %" if (c, n) in change else ""
            lines.append(f"| {c} | {n} | {r[0]:.4e} | {r[1]:.4e} | {r[2]:.4e} | {ch} |")
    chosen = next(n for n in NS[:-1] if all(change[c, n] < 0.01 for c in DECIDING))
    lines.append("")
    lines.append(
        f"Smallest N with < 1 % RMSE change on doubling for {' and '.join(DECIDING)}: **N = {chosen}**."
    )
    text = "\n".join(lines)
    print(text)
    if args.out:
        atomic_write_text(args.out, text + "\n")


if __name__ == "__main__":
    main()
