"""The per-controller table of docs/robots.md: every controller on the FARA AT2, the Panda and
the UR5, on their standard task with the same uncertainty, on both plants.

    python scripts/robots_table.py [--plants closed-form,mujoco] [--duration 20]

Standard task: the FARA AT2's is the paper's (section 4); the Panda's and the UR5's their default
joint-space task (``tdsmc.Scenario.for_robot``). The same uncertainty for all three: the
model-based baselines' nominal model scaled by 0.85 (the paper's), and a true plant whose link
masses and rotational inertias are 10 % larger than the description (``[uncertainty]
link_mass_scale = link_inertia_scale = 1.1``), with each scenario's friction and disturbance.
Gains: each robot's defaults (``tdsmc.gains.default_controller``, scripts/default_gains.py).

Columns (after convergence means over the RMSE window, 2-20 s): RMSE and max |e| (rad, the
largest over the joints), convergence time (s, the last joint to stay within 1e-3 rad; "never"
if one does not), peak |tau| / tau_max (largest over the joints), time in saturation (share of
samples with any joint's commanded torque beyond its limit), chattering (RMS of the torque
above 50 Hz relative to tau_max, largest joint), wall time of the run after a short warm-up
run (s; the compiled loop, or MuJoCo's Python loop), and the
worst TDE-condition value of the proposed controller's J_bar on the true plant.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from tdsmc import gains
from tdsmc.scenario import Scenario
from tdsmc.sim import controller_for, simulate

ROBOTS = ("fara_at2", "panda", "ur5")
CONTROLLERS = ("proposed", "ntsmc", "nftsmc", "gntsmc", "ctc", "pdg")
UNCERTAINTY = {"uncertainty.link_mass_scale": 1.1, "uncertainty.link_inertia_scale": 1.1}


def scenario(robot: str, duration: float) -> Scenario:
    sc = Scenario.for_robot(robot).with_overrides(UNCERTAINTY)
    if duration != sc.time.duration_s:
        sc = sc.with_overrides({"time.duration_s": duration,
                                "metrics.rmse_window_s": [min(2.0, duration / 2), duration]})  # fmt: skip
    return sc


def row(sc, name, plant):
    ctrl = controller_for(sc, name)
    simulate(sc.with_overrides({"time.duration_s": 0.1, "metrics.rmse_window_s": [0.0, 0.1]}),
             ctrl, plant=plant)  # fmt: skip  (warm-up: compiles or loads the kernels)
    r = simulate(sc, ctrl, plant=plant)
    tau_max = sc.tau_max_array()
    if not r.ok:
        return f"{r.status} at {r.t_stop:.3g} s", None
    m = r.metrics()
    conv = m["convergence_time_s"]
    conv_s = "never" if any(c is None or not math.isfinite(c) for c in conv) else f"{max(conv):.3g}"
    sat = float(np.mean(np.any(np.abs(r.tau_cmd) > tau_max, axis=1)))
    chat = max(c / tm for c, tm in zip(m["chattering"], tau_max, strict=True))
    peak = float(np.max(np.abs(r.tau_applied) / tau_max))
    cells = (f"{max(m['rmse']):.3g}", f"{max(m['max_abs_error']):.3g}", conv_s, f"{peak:.3g}",
             f"{sat:.3g}", f"{chat:.3g}", f"{r.wall_time_s:.3f}")  # fmt: skip
    return None, cells


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", default="closed-form,mujoco")
    ap.add_argument("--duration", type=float, default=20.0)
    args = ap.parse_args()
    plants = args.plants.split(",")
    for robot in ROBOTS:
        sc = scenario(robot, args.duration)
        J = controller_for(sc, "proposed").J_bar
        t, Ms = gains.mass_along_reference(sc)
        worst, k = gains.tde_condition(Ms, J)
        task = Scenario.for_robot(robot).name
        print(f"\n**{robot}** ({sc.n_dof} joints, {task}): worst TDE-condition value of the "
              f"proposed J_bar on the true plant {worst:.4f} (t = {t[k]:.3g} s)\n")  # fmt: skip
        print("| controller | plant | RMSE (rad) | max abs e (rad) | convergence (s) | peak tau / "
              "tau_max | time in saturation | chattering / tau_max | wall (s) |")  # fmt: skip
        print("|---|---|---|---|---|---|---|---|---|")
        for name in CONTROLLERS:
            for plant in plants:
                bad, cells = row(sc, name, plant)
                if bad:
                    print(f"| {name} | {plant} | {bad} |||||||")
                else:
                    print(f"| {name} | {plant} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
