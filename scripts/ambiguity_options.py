"""Measure how each alternative reading of docs/ambiguities.md changes the paper scenario's RMSE.

python scripts/ambiguity_options.py
"""

from __future__ import annotations

from tdsmc import GNTSMCParams, NFTSMCParams, ProposedParams, Scenario, simulate

CASES = [
    ("1  TDE torque", ProposedParams(), ProposedParams(tde_torque="commanded")),
    ("5  Psi form", ProposedParams(), ProposedParams(psi_form="printed")),
    ("10 NFTSMC P factor h1", NFTSMCParams(), NFTSMCParams(p_form="printed")),
    ("10 GNTSMC Pi factor z1", GNTSMCParams(), GNTSMCParams(pi_form="printed")),
    ("11 GNTSMC cubic", GNTSMCParams(), GNTSMCParams(g_form="printed")),
    ("12 GNTSMC q''(0)", GNTSMCParams(), GNTSMCParams(initial_accel="reference")),
]


def main() -> None:
    sc = Scenario()
    print("| item | reading | status | RMSE joint 1 | joint 2 | joint 3 |")
    print("|---|---|---|---|---|---|")
    for label, default, alt in CASES:
        for tag, params in (("default", default), ("alternative", alt)):
            r = simulate(sc, params)
            rm = " | ".join(f"{v:.4e}" for v in r.rmse)
            print(f"| {label} | {tag} | {r.status} | {rm} |")


if __name__ == "__main__":
    main()
