"""Bad settings of the laws beyond the paper, as a user gives them (a --params file, a
parameter object): each named with its field, its value and what was expected, all of them at
once, before any work; checks shared by a family of laws name the class the user gave."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from tdsmc.cli import app
from tdsmc.controllers import (
    AdaptiveScheduledParams,
    AdaptiveTDEParams,
    ControllerError,
    PPCParams,
)
from tdsmc.resolve import controller_for
from tdsmc.scenario import Scenario

runner = CliRunner()
SHORT = {"time.duration_s": 0.2, "metrics.rmse_window_s": [0.1, 0.2]}


def test_every_wrong_per_joint_length_is_named_at_once():
    sc = Scenario().with_overrides(SHORT)
    with pytest.raises(ControllerError) as exc:
        controller_for(sc, PPCParams(rho0=(0.3, 0.3), rho_inf=(0.01,) * 4))
    assert str(exc.value).splitlines() == [
        "PPCParams.rho0: got 2 values; expected 1 or n_dof = 3",
        "PPCParams.rho_inf: got 4 values; expected 1 or n_dof = 3",
    ]
    with pytest.raises(ControllerError, match=r"^AdaptiveTDEParams\.J_bar: got 2 entries; expected n_dof = 3$"):
        controller_for(sc, AdaptiveTDEParams(J_bar=(0.4, 0.4)))


def test_a_shared_check_names_the_class_given():
    """The TDE condition on J_bar (the proposed law's check) and on beta (scheduled_tde's)."""
    sc = Scenario().with_overrides(SHORT)
    with pytest.raises(ControllerError, match=r"^AdaptiveTDEParams\.J_bar: got \[3\.0, 3\.0, 3\.0\]"):
        controller_for(sc, AdaptiveTDEParams(J_bar=(3.0, 3.0, 3.0), J_min=(0.1,) * 3,
                                             J_max=(3.0,) * 3))  # fmt: skip
    with pytest.raises(ControllerError, match=r"^AdaptiveScheduledParams\.beta: got 1\.9"):
        controller_for(sc.with_overrides({"uncertainty.inertia_scale": 1.2}),
                       AdaptiveScheduledParams(beta=1.9, beta_max=1.9))  # fmt: skip


@pytest.mark.parametrize(("kw", "msg"), [
    (dict(beta_min=0.9), r"^AdaptiveScheduledParams\.beta_min: got 0\.9 > beta = 0\.7; expected beta_min <= beta"),
    (dict(beta_max=0.5), r"^AdaptiveScheduledParams\.beta_max: got 0\.5 < beta = 0\.7; expected beta <= beta_max"),
    (dict(beta_min=0.9, beta_max=0.8), r"^AdaptiveScheduledParams\.beta_min: got 0\.9 > beta_max = 0\.8"),
])  # fmt: skip
def test_the_adaptive_interval_names_the_bound_that_is_wrong(kw, msg):
    """A bound the user did not give is not quoted back as if they had (beta_max left to the
    robot is not 'beta_max = 0.7')."""
    with pytest.raises(ControllerError, match=msg):
        AdaptiveScheduledParams(**kw)


def test_a_funnel_faster_than_the_sampling_is_refused():
    sc = Scenario().with_overrides(SHORT)
    with pytest.raises(ControllerError) as exc:
        controller_for(sc, PPCParams(l=(2.0, 1000.0, 1e300)))
    assert str(exc.value) == (
        "PPCParams.l: got l[1] = 1000, l[2] = 1e+300; expected l < 1 / time.sample_time_s = "
        "1000 1/s (the funnel's time constant longer than one sample)")
    controller_for(sc, PPCParams(l=999.0))


def test_the_cli_names_the_params_file_for_every_problem(tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text(Scenario().with_overrides(SHORT).to_toml())
    p = tmp_path / "p.toml"
    p.write_text('controller = "ppc"\n[params]\nrho0 = [0.3, 0.3]\nrho_inf = [0.01, 0.01, 0.01, 0.01]\n')
    r = runner.invoke(app, ["simulate", "-c", "ppc", "-s", str(sc), "--params", str(p), "-o",
                            str(tmp_path / "o")])  # fmt: skip
    assert r.exit_code == 2, r.output
    assert f"{p}: params.rho0: got 2 values; expected 1 or n_dof = 3" in r.output
    assert f"{p}: params.rho_inf: got 4 values; expected 1 or n_dof = 3" in r.output
    assert not (tmp_path / "o").exists()


def test_check_checks_a_controller_as_a_run_would(tmp_path):
    """``tdsmc check -c NAME`` / ``--params FILE``: the controller's own checks on the scenario
    (here a funnel the initial offset is outside of, which the scenario alone passes), exit 2
    with the problem, nothing run; a valid one says what it checked."""
    off = tmp_path / "off.toml"
    off.write_text(Scenario().with_overrides({**SHORT, "initial.q_offset_rad": [0.35, -0.08, 0.1]}).to_toml())
    r = runner.invoke(app, ["check", str(off)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["check", str(off), "-c", "ppc"])
    assert r.exit_code == 2 and "PPCParams.rho0: got rho0[0] = 0.3 <= |e_0(0)| = 0.35" in r.output
    r = runner.invoke(app, ["check", str(off), "-c", "adaptive_scheduled"])
    assert r.exit_code == 0, r.output
    assert ("controller adaptive_scheduled (the robot's default gains): valid on this scenario; "
            "beta interval [0.7, 1.176]") in r.output  # fmt: skip
    p = tmp_path / "p.toml"
    p.write_text('controller = "ppc"\n[params]\nrho0 = 0.5\nl = 5e3\n')
    r = runner.invoke(app, ["check", str(off), "--params", str(p)])
    assert r.exit_code == 2 and f"{p}: params.l: got l[0] = 5000" in r.output
    r = runner.invoke(app, ["check", str(off), "--params", str(p), "-c", "proposed"])
    assert r.exit_code == 2 and "--controller: got 'proposed', but --params" in r.output
    r = runner.invoke(app, ["check", str(off), "-c", "adaptive_tde"])
    assert r.exit_code == 0 and "J_bar box per joint [" in r.output


def test_export_c_says_why_a_scheduled_law_is_not_exported(tmp_path):
    for name in ("scheduled_tde", "adaptive_scheduled"):
        r = runner.invoke(app, ["export-c", "-c", name, "-o", str(tmp_path / name)])
        assert r.exit_code == 2, r.output
        assert f"controller: got '{name}' (it needs the inertia matrix at every sample" in r.output
        assert not (tmp_path / name).exists()


def test_export_c_names_a_file_robot_by_its_file(tmp_path):
    from pathlib import Path

    arm = Path(__file__).resolve().parent / "data" / "mjcf" / "servo6.xml"
    r = runner.invoke(app, ["export-c", "-c", "proposed", "-r", str(arm), "-o", str(tmp_path / "c")])
    assert r.exit_code == 0, r.output
    assert "(servo6.xml, K = 0.001 s)" in r.output and "None" not in r.output
    assert "robot servo6.xml" in (tmp_path / "c" / "tdsmc_ctrl.h").read_text()


@pytest.mark.parametrize(("scale", "beta", "top"), [(2.5, 0.7, "0.3999"), (5.0, 0.3, "0.1999")])
def test_an_interval_with_no_room_above_beta_is_refused_whatever_the_rate(scale, beta, top):
    """The robot's top (from the robot as described, ``1 / inertia_scale`` here, 4 digits) at
    or below beta: refused for any positive rate, accepted with the rate 0 or a beta below it."""
    sc = Scenario().with_overrides({**SHORT, "uncertainty.inertia_scale": scale})
    hi = controller_for(sc, AdaptiveScheduledParams(beta=0.1)).bounds()[1]
    assert hi == pytest.approx(float(top))
    for kw in (dict(beta=beta), dict(beta=beta, beta_rate=0.1), dict(beta=hi)):
        with pytest.raises(ControllerError, match=rf"needs beta_max <= {top} with ratio 1;"):
            controller_for(sc, AdaptiveScheduledParams(**kw))
    assert controller_for(sc, AdaptiveScheduledParams(beta=beta, beta_rate=0.0)).bounds() == (beta, beta)


def test_the_interval_comes_from_the_robot_as_described_not_the_true_plant():
    """A true plant 30 % heavier than described does not widen the interval: the controller
    knows the robot file, not the plant (its top stays 1 / 0.85 = 1.176)."""
    sc = Scenario().with_overrides({**SHORT, "uncertainty.link_mass_scale": 1.3,
                                    "uncertainty.link_inertia_scale": 1.3})  # fmt: skip
    assert controller_for(sc, AdaptiveScheduledParams()).bounds() == (0.7, 1.176)


def test_the_checked_step_of_a_law_that_uses_M0_refuses_a_matrix_that_is_no_inertia():
    """make_step: M0 = -I would flip a scheduled law's torque, a zero or transposed one would
    pass silently; a law that uses M0 refuses what is not symmetric positive definite (in the
    compiled check and in its Python twin), naming M0. An inertia-only law needs no h0; a
    model-free law ignores M0 as before."""
    import numpy as np

    from tdsmc.controllers import REGISTRY, StepInputError
    from tdsmc.controllers import base as B
    from tdsmc.controllers import scheduled as SC
    from tdsmc.controllers._checked import BAD_INPUT, OK

    tmax = [35.0, 55.0, 30.0]
    ref = (np.zeros(3), np.zeros(3), np.zeros(3))
    q, qd = np.array([0.1, -0.2, 0.3]), np.zeros(3)
    good = np.array([[0.5, 0.05, 0.0], [0.05, 0.4, 0.01], [0.0, 0.01, 0.2]])
    bad = {"negative": -np.eye(3), "zero": np.zeros((3, 3)),
           "not symmetric": np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
           "indefinite": np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])}  # fmt: skip
    for name in ("scheduled_tde", "adaptive_scheduled", "ctc"):
        ctrl = REGISTRY[name](**({"beta_max": 1.0} if name == "adaptive_scheduled" else {}))
        step = ctrl.make_step(3, sample_time=1e-3, tau_max=tmax)
        st = ctrl.init(3)
        h0 = None if name != "ctc" else np.zeros(3)  # the scheduled laws read no h0
        tau, _ = step(st, 0.0, q, qd, ref, good, h0)
        assert np.isfinite(tau).all()
        for what, M in bad.items():
            with pytest.raises(StepInputError, match=r"^M0: got .*not symmetric positive definite"):
                step(st, 0.0, q, qd, ref, M, h0)
    proposed = REGISTRY["proposed"]()
    tau, _ = proposed.make_step(3, sample_time=1e-3, tau_max=tmax)(proposed.init(3), 0.0, q, qd, ref,
                                                                    -np.eye(3), np.zeros(3))  # fmt: skip
    assert np.isfinite(tau).all()  # ignored, as before
    with pytest.raises(StepInputError, match=r"^M0: got None; expected the nominal inertia"):
        REGISTRY["scheduled_tde"]().make_step(3, sample_time=1e-3, tau_max=tmax)(
            REGISTRY["scheduled_tde"]().init(3), 0.0, q, qd, ref)
    # the Python twin of the compiled check (a law numba cannot compile goes through it)
    prm = REGISTRY["scheduled_tde"]()
    p_full = np.concatenate([prm.pack(3, 1e-3, np.array(tmax)), tmax, [3, prm.state_size(3), 1.0, 5, 1.0]])
    chk = B._python_checked(SC.scheduled_kernel.py_func, p_full, 3, prm.state_size(3), 5,
                            np.array(tmax), True, True)  # fmt: skip
    out, ns = np.empty(3), np.empty(prm.state_size(3))
    args = (p_full, prm.init(3), 0.0, q, qd, *ref)
    assert chk(*args, good, np.zeros(3), out, ns) == OK
    for M in bad.values():
        assert chk(*args, M, np.zeros(3), out, ns) == BAD_INPUT
