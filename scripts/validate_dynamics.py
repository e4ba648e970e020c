"""Print the validation table of docs/robots.md: compiled dynamics vs Pinocchio vs MuJoCo.

    python scripts/validate_dynamics.py [--states N]

For each bundled robot, N seeded random states inside its limits (positions in the position
limits, or [-pi, pi] where there are none; velocities within the velocity limits, or 3 rad/s;
torques within the effort limits): the largest max-norm relative error of

* the compiled ``tdsmc.robots.rbd`` functions against Pinocchio (crba, nonLinearEffects,
  computeGeneralizedGravity, rnea, aba; fd_crba against aba);
* the FARA AT2's compiled model against its closed form;
* MuJoCo (``tdsmc.robots.loader.mujoco_model``: mj_fullM, qfrc_bias, qacc) against Pinocchio.

The same checks, with pass/fail thresholds (1e-10 and 1e-8), are in tests/test_rbd.py and
tests/test_robots.py.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from tdsmc.robots import load_robot, rbd  # noqa: E402
from tdsmc.robots.loader import mujoco_model, sample_states  # noqa: E402


def rel(x, y):
    return float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300))


states = sample_states


def validate(name: str, n_states: int) -> dict[str, float]:
    robot = load_robot(name)
    pm, pd = robot.pin_model, robot.pin_model.createData()
    model = robot.rbd
    rb, work, n = model.arrays(), rbd.make_work(model), model.n_dof
    M, h, g, t, a, a2 = (np.zeros((n, n)),) + tuple(np.zeros(n) for _ in range(5))
    mj = mujoco_model(robot)
    md = mujoco.MjData(mj)
    Mm = np.zeros((n, n))
    keys = ["crba", "bias", "gravity", "rnea", "aba", "fd_crba", "mj_M", "mj_bias", "mj_qacc"]
    if robot.closed_form is not None:
        keys += ["cf_M", "cf_bias", "cf_qdd"]
    worst = dict.fromkeys(keys, 0.0)
    for q, qd, qdd, tau in states(robot, n_states, seed=2024):
        pq = robot.pin_q(q)
        rbd.crba_into(rb, q, M, work)
        rbd.bias_into(rb, q, qd, h, work)
        rbd.gravity_into(rb, q, g, work)
        rbd.rnea_into(rb, q, qd, qdd, t, work)
        rbd.aba_into(rb, q, qd, tau, a, work)
        rbd.fd_crba_into(rb, q, qd, tau, a2, work)
        Mp = pin.crba(pm, pd, pq)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        ap = pin.aba(pm, pd, pq, qd, tau).copy()
        errs = {
            "crba": rel(M, Mp),
            "bias": rel(h, pin.nonLinearEffects(pm, pd, pq, qd)),
            "gravity": rel(g, pin.computeGeneralizedGravity(pm, pd, pq)),
            "rnea": rel(t, pin.rnea(pm, pd, pq, qd, qdd)),
            "aba": rel(a, ap),
            "fd_crba": rel(a2, ap),
        }
        md.qpos[:] = q
        md.qvel[:] = qd
        md.qfrc_applied[:] = tau
        mujoco.mj_forward(mj, md)
        mujoco.mj_fullM(mj, md, Mm)
        errs["mj_M"] = rel(Mm, Mp)
        errs["mj_bias"] = rel(md.qfrc_bias, pin.nonLinearEffects(pm, pd, pq, qd))
        errs["mj_qacc"] = rel(md.qacc, ap)
        if robot.closed_form is not None:
            cf = robot.closed_form
            errs["cf_M"] = rel(M, cf.mass_matrix(q))
            errs["cf_bias"] = rel(h, cf.bias(q, qd))
            errs["cf_qdd"] = rel(a, cf.forward_dynamics(q, qd, tau))
        for k, v in errs.items():
            worst[k] = max(worst[k], v)
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=1000)
    args = ap.parse_args()
    rows = {name: validate(name, args.states) for name in ("fara_at2", "ur5", "panda")}
    print(f"Largest relative error over {args.states} random states (max-norm):\n")
    print("| comparison | " + " | ".join(rows) + " |")
    print("|---|" + "---:|" * len(rows))
    labels = {
        "crba": "rbd `crba_into` vs `pin.crba`",
        "bias": "rbd `bias_into` vs `pin.nonLinearEffects`",
        "gravity": "rbd `gravity_into` vs `pin.computeGeneralizedGravity`",
        "rnea": "rbd `rnea_into` vs `pin.rnea`",
        "aba": "rbd `aba_into` vs `pin.aba`",
        "fd_crba": "rbd `fd_crba_into` vs `pin.aba`",
        "mj_M": "MuJoCo `mj_fullM` vs `pin.crba`",
        "mj_bias": "MuJoCo `qfrc_bias` vs `pin.nonLinearEffects`",
        "mj_qacc": "MuJoCo `qacc` vs `pin.aba`",
        "cf_M": "rbd M vs FARA AT2 closed form",
        "cf_bias": "rbd bias vs FARA AT2 closed form",
        "cf_qdd": "rbd ABA vs FARA AT2 closed form",
    }
    for k, label in labels.items():
        cells = [f"{r[k]:.1e}" if k in r else "n/a" for r in rows.values()]
        print(f"| {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
