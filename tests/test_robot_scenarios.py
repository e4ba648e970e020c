"""Any robot through the scenario, the API and the CLI: small URDFs written here (2 and 4
joints), the bundled Panda and UR5, locked joints, limits, the TDE condition, uncertainty in the
true plant, the MuJoCo plant, and clear errors for wrong robot files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc import gains, plant, sim
from tdsmc.cli import app
from tdsmc.controllers import ControllerError, ProposedParams
from tdsmc.robots import rbd
from tdsmc.scenario import Scenario, ScenarioError

runner = CliRunner()


def _link(name, mass, com_z, inertia=(0.02, 0.02, 0.004)):
    ixx, iyy, izz = inertia
    return (
        f'<link name="{name}"><inertial><origin xyz="0 0 {com_z}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>'
    )


def _joint(name, parent, child, z, axis="0 1 0", lim=(-2.0, 2.0), effort=20.0, vel=3.0):
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 {z}"/><axis xyz="{axis}"/>'
        f'<limit lower="{lim[0]}" upper="{lim[1]}" effort="{effort}" velocity="{vel}"/></joint>'
    )


def arm_urdf(n: int) -> str:
    """A serial arm of ``n`` revolute joints (z, y, y, z, ...), links 0.3 m, 1.5 .. kg."""
    parts = [f'<robot name="arm{n}">', '<link name="base"/>']
    parent = "base"
    for i in range(n):
        child = f"l{i + 1}"
        axis = "0 0 1" if i % 3 == 0 else "0 1 0"
        parts.append(_link(child, 2.0 - 0.3 * i, 0.15))
        parts.append(_joint(f"j{i + 1}", parent, child, 0.1 if i == 0 else 0.3, axis,
                            effort=40.0 - 5 * i, vel=2.5))  # fmt: skip
        parent = child
    parts.append('<link name="tool"/>')
    parts.append(
        f'<joint name="tool_fixed" type="fixed"><parent link="{parent}"/><child link="tool"/>'
        '<origin xyz="0 0 0.3"/></joint>'
    )
    parts.append("</robot>")
    return "".join(parts)


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    d = tmp_path_factory.mktemp("arms")
    out = {}
    for n in (2, 4):
        p = d / f"arm{n}.urdf"
        p.write_text(arm_urdf(n))
        out[n] = p
    return out


# ----------------------------------------------------------------------------- CLI, end to end


@pytest.mark.parametrize("n", [2, 4])
def test_urdf_arm_runs_end_to_end_through_the_cli(arms, tmp_path, n):
    out = tmp_path / "run"
    r = runner.invoke(
        app, ["simulate", "--robot", str(arms[n]), "--controller", "proposed", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok" and len(m["rmse"]) == n and all(np.isfinite(m["rmse"]))
    res = tdsmc.Result.load(out / "result.npz")
    assert res.q.shape == (20001, n) and np.all(np.isfinite(res.tau_applied))
    sc = Scenario.from_toml((out / "scenario.toml").read_text())
    assert sc.robot.urdf == str(arms[n].resolve()) and sc.n_dof == n
    # the proposed law tracks: after 2 s the error is small against the task's amplitude
    assert max(m["rmse"]) < 1e-2 * min(sc.joint_reference.amplitude_rad)


def test_scenario_file_with_a_relative_urdf_and_a_locked_joint(arms, tmp_path):
    (tmp_path / "arm4.urdf").write_text(arms[4].read_text())
    text = Scenario.for_robot(arms[4], locked_joints=["j4"]).to_toml()
    text = text.replace(f'urdf = "{arms[4].resolve()}"', 'urdf = "arm4.urdf"')
    (tmp_path / "s.toml").write_text(text)
    sc = tdsmc.load_scenario(tmp_path / "s.toml")
    assert sc.n_dof == 3 and sc.robot.locked_joints == ("j4",)
    assert sc.robot_info().joint_names == ("j1", "j2", "j3")
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "-s", str(tmp_path / "s.toml"), "-c", "ctc", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert len(json.loads((out / "metrics.json").read_text())["rmse"]) == 3


def test_robot_and_scenario_together_is_bad_input(arms, tmp_path):
    # the CLI takes a scenario file's fields onto --robot's defaults (issue 16); a missing file,
    # or a file that names a robot too, is bad input
    r = runner.invoke(app, ["simulate", "--robot", "ur5", "-s", "x.toml", "-o", str(tmp_path)])
    assert r.exit_code == 2 and "x.toml: no such file" in r.output
    both = tmp_path / "both.toml"
    both.write_text('[robot]\nmodel = "panda"\n')
    r = runner.invoke(app, ["simulate", "--robot", "ur5", "-s", str(both), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "expected one of them" in r.output
    with pytest.raises(ValueError, match="either a scenario or a robot"):
        tdsmc.simulate("x.toml", robot="ur5")


@pytest.mark.parametrize(
    ("text", "shown"),
    [
        (arm_urdf(2).replace('<inertial><origin xyz="0 0 0.15"/><mass value="1.7"/>'
                             '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" '
                             'izz="0.004"/></inertial>', ""), "mass"),  # fmt: skip
        ("<robot name='x'><link name='a'/>", "arm.urdf"),
        (arm_urdf(2).replace('<parent link="base"/>', '<parent link="l2"/>'), "arm.urdf"),
    ],
    ids=["missing-inertia", "not-xml", "loop"],
)
def test_a_wrong_urdf_gets_a_clear_error_and_exit_code_2(tmp_path, text, shown):
    p = tmp_path / "arm.urdf"
    p.write_text(text)
    r = runner.invoke(app, ["simulate", "--robot", str(p), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert "error:" in r.output and shown in r.output and "Traceback" not in r.output
    with pytest.raises(ScenarioError, match=r"robot\.urdf: got "):
        Scenario.for_robot(p)


def test_an_unknown_robot_file_and_name(tmp_path):
    r = runner.invoke(app, ["simulate", "--robot", str(tmp_path / "nope.urdf"), "-o", str(tmp_path)])
    assert r.exit_code == 2 and "no such file" in r.output
    r = runner.invoke(app, ["simulate", "--robot", "pandaa", "-o", str(tmp_path)])
    assert r.exit_code == 2 and "did you mean 'panda'" in r.output


# ------------------------------------------------------------------------------ limits, task


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_default_task_inside_the_limits_and_torque_limits_from_the_urdf(name):
    sc = Scenario.for_robot(name)
    robot = sc.robot_info()
    assert sc.limits.tau_max == tuple(robot.effort_limit)
    ref = tdsmc.reference.make_reference(sc)
    assert ref.q.shape == (sc.n_steps, robot.n_dof)
    assert np.all(ref.q >= robot.position_lower) and np.all(ref.q <= robot.position_upper)
    assert np.all(np.abs(ref.qd) <= robot.velocity_limit)
    w = np.asarray(sc.joint_reference.omega_rad_s)
    assert len(set(w.tolist())) == robot.n_dof  # a different frequency for every joint
    q0, _ = tdsmc.reference.initial_state(sc, ref)
    assert np.allclose(q0 - ref.q[0], [(0.15, -0.08, 0.10)[i % 3] for i in range(robot.n_dof)])
    np.testing.assert_allclose(ref.qd[1:-1], (ref.q[2:] - ref.q[:-2]) / 2e-3, atol=1e-5)


def test_a_joint_task_outside_the_limits_is_rejected(arms):
    sc = Scenario.for_robot(arms[2])
    with pytest.raises(ScenarioError) as info:
        sc.with_overrides({"joint_reference.amplitude_rad": [0.1, 2.5],
                           "joint_reference.omega_rad_s": [30.0, 0.5]})  # fmt: skip
    msg = str(info.value)
    assert "joint_reference.amplitude_rad.1: got 2.5; expected an amplitude <= 2 (center +- " \
        "amplitude inside the limits [-2, 2] rad of joint 'j2', center 0)" in msg
    assert "joint_reference.omega_rad_s.0: got 30.0; expected omega <= " in msg


def test_a_cartesian_reference_for_a_urdf_robot_is_rejected(arms):
    with pytest.raises(ScenarioError, match=r"reference: got .*expected \[joint_reference\] for arm2"):
        Scenario.from_dict({"robot": {"urdf": str(arms[2])}, "reference": {}})


# ---------------------------------------------------------------------------- TDE condition


def _tde_by_hand(sc, J_bar, stride=10):
    """max over the path of the spectral radius of I - M^-1 J_bar, M from Pinocchio."""
    robot = sc.robot_info()
    ref = tdsmc.reference.make_reference(sc)
    worst = 0.0
    for q in ref.q[::stride]:
        ev = np.linalg.eigvals(np.eye(robot.n_dof) - np.linalg.solve(robot.mass_matrix(q),
                                                                     np.diag(J_bar)))  # fmt: skip
        worst = max(worst, float(np.max(np.abs(ev))))
    return worst


@pytest.mark.parametrize("name", ["ur5", "arm4"])
def test_chosen_j_bar_meets_the_tde_condition_on_the_whole_path(arms, name):
    sc = Scenario.for_robot(arms[4] if name == "arm4" else name)
    ctrl = sim.controller_for(sc, "proposed")
    worst = _tde_by_hand(sc, ctrl.J_bar)
    assert worst < 1.0
    t, Ms = gains.mass_along_reference(sc)
    assert gains.tde_condition(Ms, ctrl.J_bar)[0] == pytest.approx(worst, rel=1e-9)
    # J_bar <= M(q) along the path: no eigenvalue of I - M^-1 J_bar is negative
    lam = np.linalg.eigvals(np.eye(sc.n_dof) - np.linalg.solve(Ms, np.diag(ctrl.J_bar)))
    assert lam.real.min() > -1e-9


def test_a_user_j_bar_violating_the_tde_condition_is_rejected_with_the_value(arms):
    sc = Scenario.for_robot(arms[2])
    J = (50.0, 50.0)
    expected = _tde_by_hand(sc, J)
    with pytest.raises(ControllerError, match="TDE condition") as info:
        tdsmc.simulate(sc, ProposedParams(J_bar=J))
    assert f"{expected:.4g}" in str(info.value)
    with pytest.raises(ControllerError, match="expected n_dof = 2"):
        tdsmc.simulate(sc, ProposedParams())  # the paper's 3 entries


def test_check_prints_the_worst_tde_value(tmp_path):
    r = runner.invoke(app, ["check", "paper"])
    assert r.exit_code == 0, r.output
    assert "worst ||I - M(q)^-1 J_bar|| = 0.8822" in r.output and "at t = " in r.output


# ------------------------------------------------------------------ the loop for any robot


def test_the_fara_on_the_compiled_tree_equals_its_closed_form():
    """The same paper run (2 s) with the plant and the nominal model on the compiled tree
    built from the FARA AT2's URDF instead of its closed form."""
    import dataclasses

    sc = Scenario().with_overrides({"time.duration_s": 2.0, "metrics.rmse_window_s": [0.0, 2.0]})
    robot = sc.robot_info()
    for name in ("proposed", "ntsmc"):
        ctrl = sim.controller_for(sc, name)
        li = sim.prepare(sc, ctrl)
        assert li.robot_kind == "fara_at2"
        tree = dataclasses.replace(li, robot_kind="tree",
                                   plant_model=plant.tree_plant_data(robot.rbd),
                                   nominal_data=plant.tree_plant_data(robot.rbd))  # fmt: skip
        c1, n1, (q1, *_r1) = sim._run_closed_form(li)
        c2, n2, (q2, *_r2) = sim._run_closed_form(tree)
        assert c1 == c2 == 0 and n1 == n2
        assert np.abs(q1 - q2).max() < 1e-9, name


def test_plant_uncertainty_reaches_the_plant_only(arms):
    sc = Scenario.for_robot(arms[2], time__duration_s=3.0, metrics__rmse_window_s=[1.0, 3.0])
    heavy = sc.with_overrides({"uncertainty.payload_kg": 2.0, "uncertainty.armature": [0.05, 0.05]})
    for name in ("proposed", "ntsmc"):
        a, b = tdsmc.simulate(sc, name), tdsmc.simulate(heavy, name)
        assert a.ok and b.ok and not np.array_equal(a.q, b.q)
        again = tdsmc.simulate(heavy, name)
        assert np.array_equal(b.q, again.q) and np.array_equal(b.tau_cmd, again.tau_cmd)
    # the nominal model the baselines get is the robot as described
    li = sim.prepare(heavy, sim.controller_for(heavy, "ntsmc"))
    mass = rbd.MASS_COL  # the model tables' mass column
    assert li.nominal_data[0][:, mass].tolist() == list(heavy.robot_info().rbd.mass)
    assert li.plant_model[0][-1, mass] == pytest.approx(heavy.robot_info().rbd.mass[-1] + 2.0)


def test_true_plant_payload_matches_pinocchio(arms):
    """Payload, link scales and armature against Pinocchio's own inertia algebra."""
    import pinocchio as pin

    sc = Scenario.for_robot(arms[4]).with_overrides({
        "uncertainty.payload_kg": 1.3, "uncertainty.payload_com_m": [0.02, -0.01, 0.05],
        "uncertainty.payload_inertia_kgm2": [0.01, 0.02, 0.03],
        "uncertainty.link_mass_scale": 1.2, "uncertainty.link_inertia_scale": 0.7,
        "uncertainty.armature": [0.1, 0.2, 0.3, 0.4]})  # fmt: skip
    robot = sc.robot_info()
    pm = robot.pin_model.copy()
    for j in range(1, pm.njoints):
        Y = pm.inertias[j]
        I_c = np.array(Y.inertia)
        pm.inertias[j] = pin.Inertia(1.2 * Y.mass, np.array(Y.lever), 0.7 * I_c)
    f = pm.frames[pm.getFrameId(robot.ee_frame)]
    payload = pin.Inertia(1.3, np.array([0.02, -0.01, 0.05]), np.diag([0.01, 0.02, 0.03]))
    pm.inertias[f.parentJoint] = pm.inertias[f.parentJoint] + f.placement.act(payload)
    pm.armature = np.array([0.1, 0.2, 0.3, 0.4])
    pd = pm.createData()
    tp = plant.true_plant(robot, sc.uncertainty)
    from tdsmc.robots import rbd

    rb, work = tp.arrays(), rbd.make_work(tp)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, qd, tau = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4), rng.uniform(-5, 5, 4)
        out = np.empty(4)
        rbd.aba_into(rb, q, qd, tau, out, work)
        np.testing.assert_allclose(out, pin.aba(pm, pd, q, qd, tau), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_mujoco_plant_agrees_with_the_compiled_plant(name):
    """Forward dynamics to 1e-8 (with plant uncertainty) and the closed-loop RMSE within 5 %."""
    import mujoco

    from tdsmc.robots import rbd

    sc = Scenario.for_robot(name)
    n = sc.n_dof
    unc = sc.with_overrides({"uncertainty.payload_kg": 1.0, "uncertainty.link_mass_scale": 1.1,
                             "uncertainty.armature": [0.05] * n})  # fmt: skip
    tp = plant.true_plant(unc.robot_info(), unc.uncertainty)
    m = sim.mujoco_robot_model(unc, 1e-3)
    d = mujoco.MjData(m)
    rb, work, out = tp.arrays(), rbd.make_work(tp), np.empty(n)
    rng = np.random.default_rng(4)
    for _ in range(100):
        q, qd, tau = rng.uniform(-1.5, 1.5, n), rng.uniform(-1, 1, n), rng.uniform(-9, 9, n)
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, qd, tau
        mujoco.mj_forward(m, d)
        rbd.aba_into(rb, q, qd, tau, out, work)
        assert np.abs(out - d.qacc).max() <= 1e-8 * max(1.0, np.abs(out).max())
    a = tdsmc.simulate(sc, "proposed")
    b = tdsmc.simulate(sc, "proposed", plant="mujoco")
    assert a.ok and b.ok
    np.testing.assert_allclose(b.rmse, a.rmse, rtol=0.05)


def test_simulate_by_robot_name_and_many_jobs():
    r = tdsmc.simulate(robot="ur5", controller="ctc")
    assert r.ok and r.q.shape[1] == 6
    sc = Scenario.for_robot("panda", time__duration_s=1.0, metrics__rmse_window_s=[0.5, 1.0])
    jobs = [(sc, "proposed"), (sc, "ntsmc"), (sc, "proposed")]
    many = tdsmc.simulate_many(jobs, n_workers=2)
    for job, res in zip(jobs, many, strict=True):
        one = tdsmc.simulate(*job)
        assert np.array_equal(one.q, res.q) and np.array_equal(one.tau_cmd, res.tau_cmd)


def test_default_gains_scale_the_torque_gains_only():
    sc = Scenario.for_robot("ur5")
    p = sim.controller_for(sc, "proposed")
    s = gains.gain_scale(p.J_bar, sc.tau_max_array())
    paper = ProposedParams()
    for f in gains.TORQUE_GAINS["proposed"]:
        np.testing.assert_allclose(p.vec(f, 6), paper.vec(f, 6) * s, rtol=1e-3)
    for f in ("m3", "m4", "m5", "m6", "l3", "chi"):
        assert getattr(p, f) == getattr(paper, f)
    assert sim.controller_for(sc, "ntsmc") == tdsmc.NTSMCParams()
    assert math.isclose(gains.J_PAPER, 1.0 / 3.0)


@pytest.mark.parametrize("plant_name", ["closed-form", "mujoco"])
def test_an_mjcf_robot_runs_through_the_cli_on_both_plants(tmp_path, plant_name):
    from tdsmc.robots import export

    path = export.write_mjcf(tmp_path / "fara.xml")
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--robot", str(path), "-c", "proposed", "--plant",
                            plant_name, "-o", str(out), "-q"])  # fmt: skip
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok" and m["plant"] == plant_name and max(m["rmse"]) < 1e-5
    sc = Scenario.from_toml((out / "scenario.toml").read_text())
    assert sc.robot.mjcf == str(path.resolve()) and sc.joint_reference is not None


@pytest.mark.parametrize("name", ["panda", "ur5", "fara_at2"])
def test_run_memory_counts_the_arrays_a_run_allocates(name):
    """``run_memory``'s reference and disturbance-table parts equal the bytes of the arrays
    themselves, for any number of joints (not 3-wide arrays)."""
    from tdsmc.reference import make_reference
    from tdsmc.resolve import run_memory

    sc = Scenario.for_robot(name, time__duration_s=0.2, metrics__rmse_window_s=[0.1, 0.2],
                            time__substeps=2)  # fmt: skip
    ref = make_reference(sc)
    table = plant.disturbance_table(sc.time.sample_time_s, sc.n_steps, 2,
                                    *sc.disturbance_arrays(), sc.n_dof)  # fmt: skip
    mem = run_memory(sc)
    assert mem["reference"] == sum(getattr(ref, f).nbytes
                                   for f in ("t", "x", "xd", "xdd", "q", "qd", "qdd"))  # fmt: skip
    assert mem["disturbance_table"] == table.nbytes
    assert run_memory(sc, "mujoco")["disturbance_table"] == 0
    assert mem["outputs"] >= 4 * sc.n_steps * sc.n_dof * 8


# ------------------------------------------- every controller on the Panda and the UR5, both plants

#: initial offset of the default task (the paper's, repeated): its largest entry (rad)
_OFFSET = 0.15
#: the convergence threshold of the metrics and docs/robots.md (rad)
_CONVERGED = 1e-3
#: known failures, kept visible (strict: the day one passes, the test says so); measured on
#: the default tasks, 20 s, both plants alike
_KNOWN = {
    ("ur5", "ntsmc"): "the elbow's error grows to 0.41 rad between 2 and 4.5 s: its perturbation "
    "acceleration (the default disturbance through the shoulder-elbow coupling, friction, the "
    "15 % model error; up to 12.5 rad/s^2) exceeds the paper's switching gain through J0, "
    "0.85 x 14 = 11.9 rad/s^2 (gone without the disturbance or with the exact nominal model)",
    ("ur5", "nftsmc"): "the same elbow excursion as ntsmc (0.19 rad)",
    ("panda", "ntsmc"): "joint 6 (wrist) goes to 0.35 rad near t = 11 s: the same cause as on "
    "the UR5 (its perturbation acceleration reaches 12.4 rad/s^2; below 4.4e-4 rad without the "
    "disturbance or with the exact nominal model)",
}


def _params_with_known_failures():
    out = []
    for robot in ("panda", "ur5"):
        for name in ("proposed", "ntsmc", "nftsmc", "gntsmc", "ctc", "pdg"):
            reason = _KNOWN.get((robot, name))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            out.append(pytest.param(robot, name, marks=marks, id=f"{robot}-{name}"))
    return out


@pytest.mark.parametrize(("robot", "name"), _params_with_known_failures())
def test_every_controller_tracks_on_the_panda_and_the_ur5_on_both_plants(robot, name):
    """Every controller on the robot's default task (20 s), on the compiled plant and on MuJoCo:
    status ok (inside the divergence bounds) and finite. The tracking laws (all but ``pdg``,
    a PD + gravity regulator without feedforward, which lags any moving reference) must remove
    the error the run starts with: after the transient (t >= 2 s, past the proposed law's
    fixed-time bound and GNTSMC's t_bar + Xi = 0.55 s) every joint's error stays below the
    0.15 rad initial offset, i.e. no limit cycle or excursion of that size. The two laws that
    reject a bounded TDE / model error in finite time (proposed, GNTSMC) must also track inside
    the convergence threshold on average: RMSE over 2-20 s below 1e-3 rad."""
    sc = Scenario.for_robot(robot)
    ctrl = sim.controller_for(sc, name)
    for plant_name in ("closed-form", "mujoco"):
        r = sim.simulate(sc, ctrl, plant=plant_name)
        assert r.ok, (plant_name, r.status, r.t_stop, r.message)
        assert np.isfinite(r.q).all() and np.isfinite(r.tau_applied).all()
        if name == "pdg":
            continue
        err = np.abs(r.q - r.q_ref)[r.t >= 2.0].max()
        assert err < _OFFSET, (plant_name, err)
        if name in ("proposed", "gntsmc"):
            assert np.max(r.rmse) < _CONVERGED, (plant_name, r.rmse)


def test_gntsmc_on_the_panda_through_the_cli(tmp_path):
    """The run that used to diverge at 0.22 s (exit 1) on the Panda's former mid-range task."""
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--robot", "panda", "--controller", "gntsmc",
                            "--duration", "3", "--out", str(out), "-q"])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert json.loads((out / "metrics.json").read_text())["status"] == "ok"
    assert (out / "overview.png").is_file()


def test_the_pandas_default_task_is_centred_on_its_documented_ready_posture():
    """The centre is the ``default`` group state of the upstream SRDF (example-robot-data),
    not the middle of the ranges (joint 2 = 0, joints 1 and 3 collinear); the UR5 has none
    and keeps the middle of its ranges."""
    import xml.etree.ElementTree as ET

    from tdsmc.robots import loader

    sc = Scenario.for_robot("panda")
    robot = tdsmc.load_robot("panda")
    erd = loader.example_robot_data_dir()
    if erd is not None:
        srdf = ET.parse(erd / "panda_description" / "srdf" / "panda.srdf").getroot()
        state = next(g for g in srdf.iter("group_state") if g.get("name") == "default")
        ready = {j.get("name"): float(j.get("value")) for j in state.iter("joint")}
        assert list(sc.joint_reference.center_rad) == [ready[n] for n in robot.joint_names]
    assert sc.joint_reference.center_rad[1] == -0.785398
    # away from the alignment: 1 - M13^2 / (M11 M33), 0.025 at the middle of the ranges, stays
    # above 0.1 along the whole task (0.136 measured)
    _, Ms = gains.mass_along_reference(sc, true_plant=False)
    assert (1.0 - Ms[:, 0, 2] ** 2 / (Ms[:, 0, 0] * Ms[:, 2, 2])).min() > 0.1
    ur5 = tdsmc.load_robot("ur5")
    mid = 0.5 * (np.asarray(ur5.position_lower) + np.asarray(ur5.position_upper))
    np.testing.assert_allclose(Scenario.for_robot("ur5").joint_reference.center_rad, mid, atol=1e-6)
