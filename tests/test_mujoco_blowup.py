"""A run that blows up on the MuJoCo plant is reported as failed, not silently reset.

MuJoCo's default answer to a NaN, Inf or huge value in qpos/qvel/qacc is to print a warning,
append it to ``MUJOCO_LOG.TXT`` in the working directory, and reset the state to the model's
initial one, after which the run carries on and ends with status "ok". The simulator disables
that auto-reset and keeps the warning off the terminal: the state goes non-finite or out of the
divergence bounds, and the run gets the same kind of status as on the closed-form plant.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import tdsmc
from tdsmc.controllers import PDGParams
from tdsmc.scenario import Scenario


def _blowing_up(robot: str) -> Scenario:
    base = Scenario() if robot == "fara_at2" else Scenario.for_robot(robot)
    return base.with_overrides({"time.duration_s": 0.3, "metrics.rmse_window_s": [0.0, 0.3],
                                "limits.tau_max": [1e9] * base.n_dof})  # fmt: skip (the largest limit)


# absurd gains with no saturation: the discrete loop is unstable from the first sample
HUGE_GAINS = PDGParams(Kp=1e12, Kd=1e11)


@pytest.mark.parametrize("robot", ["fara_at2", "ur5"])
def test_a_blown_up_mujoco_run_is_reported_and_not_printed(robot, tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    sc = _blowing_up(robot)
    closed = tdsmc.simulate(sc, HUGE_GAINS)
    r = tdsmc.simulate(sc, HUGE_GAINS, plant="mujoco")
    assert closed.status in ("nonfinite", "diverged")
    assert r.status in ("nonfinite", "diverged"), r.status
    assert not r.ok
    # the stored samples are the ones before the failure, all finite
    assert np.isfinite(r.q).all() and len(r.t) < sc.n_steps
    out, err = capfd.readouterr()
    assert "QACC" not in out + err and "unstable" not in out + err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("robot", ["fara_at2", "ur5"])
def test_a_normal_mujoco_run_is_unchanged_by_the_flag(robot, monkeypatch):
    """Disabling the auto-reset changes nothing, to the bit, for a run that does not blow up."""
    import mujoco

    from tdsmc import sim
    from tdsmc.robots import mujoco_plant

    base = Scenario() if robot == "fara_at2" else Scenario.for_robot(robot)
    sc = base.with_overrides({"time.duration_s": 0.3, "metrics.rmse_window_s": [0.0, 0.3]})
    flag = mujoco.mjtDisableBit.mjDSBL_AUTORESET
    assert sim.mujoco_robot_model(sc, 1e-3).opt.disableflags & flag
    assert mujoco_plant.MujocoPlant().model.opt.disableflags & flag
    a = tdsmc.simulate(sc, "proposed", plant="mujoco")
    monkeypatch.setattr(mujoco_plant, "disable_autoreset", lambda m: m)
    monkeypatch.setattr(mujoco_plant, "silence_bad_state_warnings", lambda d: d)
    assert not sim.mujoco_robot_model(sc, 1e-3).opt.disableflags & flag
    b = tdsmc.simulate(sc, "proposed", plant="mujoco")
    assert a.ok and b.ok
    for x, y in ((a.q, b.q), (a.qd, b.qd), (a.tau_applied, b.tau_applied)):
        np.testing.assert_array_equal(x, y)


def test_cli_exits_1_on_a_blown_up_mujoco_run(tmp_path):
    """A disturbance of 1e20 N·m: the CLI reports the failure (exit 1) on the MuJoCo plant as
    on the closed-form one, and MuJoCo's warning reaches neither the terminal nor a log file."""
    scenario = tmp_path / "huge.toml"
    scenario.write_text(
        "[time]\nduration_s = 0.2\n[metrics]\nrmse_window_s = [0.0, 0.2]\n"
        "[disturbance]\nterms = [{ joint = 1, amplitude = 1e20, omega_rad_s = 1.0, "
        "phase_rad = 1.5707963267948966 }]\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    for plant in ("closed-form", "mujoco"):
        out = tmp_path / plant
        p = subprocess.run(
            [sys.executable, "-m", "tdsmc", "simulate", "--scenario", str(scenario), "--plant",
             plant, "--out", str(out)],
            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert p.returncode == 1, (plant, p.stdout, p.stderr)
        assert "diverged" in p.stdout + p.stderr or "nonfinite" in p.stdout + p.stderr
        assert "QACC" not in p.stdout + p.stderr and "unstable" not in p.stdout + p.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
