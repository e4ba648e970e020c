"""Default J_bar and gains of every bundled robot, from the rule of tdsmc.gains (no tuning).

    python scripts/default_gains.py

For each robot on its default task (the FARA AT2: the paper's scenario): J_bar (the paper's for
the FARA AT2; otherwise ``tdsmc.gains.choose_j_bar`` on the mass matrix along the path), the
worst value of the TDE condition ||I - M(q)^-1 J_bar|| on that path and where, the per-joint
factor ``s_i = min(J_bar_i / J_paper, tau_max_i / tau_paper)`` and the torque-unit gains it
gives the proposed controller and ``pdg`` (``tdsmc.gains.default_controller``). The baselines'
and ``ctc``'s gains act through the nominal inertia J0 (acceleration units) and are the paper's
on every robot. Prints Markdown (docs/robots.md, "Default gains").
"""

from __future__ import annotations

import numpy as np

from tdsmc import gains
from tdsmc.robots.loader import BUNDLED
from tdsmc.scenario import Scenario
from tdsmc.sim import controller_for


def fmt(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in np.atleast_1d(v)) + "]"


def main() -> None:
    print("| robot | n | J_bar (kg·m^2) | worst TDE value (at t) | s_i | proposed zeta_bar, m7 = m8, "
          "dW_bar | pdg Kp, Kd |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for name in BUNDLED:
        sc = Scenario.for_robot(name)
        n = sc.n_dof
        prop = controller_for(sc, "proposed")
        pdg = controller_for(sc, "pdg")
        t, Ms = gains.mass_along_reference(sc)
        worst, k = gains.tde_condition(Ms, prop.J_bar)
        s = gains.gain_scale(prop.J_bar, sc.tau_max_array())
        if name == "fara_at2":
            s = np.ones(n)  # the paper's gains themselves
        print(f"| {name} | {n} | {fmt(prop.J_bar)} | {worst:.4f} ({t[k]:.3g} s) | {fmt(s)} | "
              f"{fmt(prop.vec('zeta_bar', n))}, {fmt(prop.vec('m7', n))}, "
              f"{fmt(prop.vec('dW_bar', n))} | {fmt(pdg.vec('Kp', n))}, {fmt(pdg.vec('Kd', n))} |")  # fmt: skip


if __name__ == "__main__":
    main()
