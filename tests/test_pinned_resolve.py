"""tdsmc.resolve pinned: the pre-flight's bounds on both sides (substeps, the memory cap, the
initial state inside the divergence bounds, with the offset's sign), the memory estimate
against a hand count, the loop tables, the controller's funnel and adaptive box, the torque
feasibility against the FARA AT2's closed-form inverse dynamics and the TDE warning's
threshold. Short scenarios (50 ms), so that it is fast also in pure Python (scripts/mutate.py).
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

from tdsmc import Scenario, ScenarioError
from tdsmc.controllers import REGISTRY, ControllerError, resolve
from tdsmc.reference import make_reference
from tdsmc.resolve import controller as C
from tdsmc.resolve import feasibility as FE
from tdsmc.resolve.tables import loop_tables

P = importlib.import_module("tdsmc.resolve.preflight")

SHORT = {"time__duration_s": 0.05, "metrics__rmse_window_s": [0.0, 0.05]}


def short(**over) -> Scenario:
    return Scenario().with_overrides(**{**SHORT, **over})


def problems_of(*args, **kw) -> list[str]:
    try:
        P.preflight(*args, **kw)
    except ScenarioError as exc:
        return list(exc.problems)
    return []


# ------------------------------------------------------------------------------ substeps


@pytest.mark.parametrize("v,good", [(None, True), (1, True), (1000, True), (0, False),
                                    (1001, False), (True, False), (2.0, False), ("2", False),
                                    (np.int64(3), True), (np.bool_(True), False)])  # fmt: skip
def test_check_substeps_both_ends(v, good):
    out = P.check_substeps(v)
    assert (out == []) is good
    if not good:
        assert out[0].endswith("expected an integer in 1..1000 (like time.substeps) or None "
                               "for the scenario's")  # fmt: skip
        assert out[0].startswith("substeps: got ")
    assert P.PLANTS == ("closed-form", "mujoco")


# ------------------------------------------------------------------------------ memory


def test_fmt_bytes_units_at_their_bounds():
    assert P._fmt_bytes(1023) == "1023 B"
    assert P._fmt_bytes(1024) == "1 KiB"
    assert P._fmt_bytes(1536) == "1.5 KiB"
    assert P._fmt_bytes((1 << 20) - 1) == "1.02e+03 KiB"
    assert P._fmt_bytes(1 << 20) == "1 MiB"
    assert P._fmt_bytes(1 << 30) == "1 GiB"
    assert P._fmt_bytes(3 * (1 << 30)) == "3 GiB"


def test_run_memory_hand_count():
    assert P._max_internals() == max(len(c().internals) for c in REGISTRY.values())
    sc = Scenario()
    n, N, ni = 3, 20001, P._max_internals()
    m = P.run_memory(sc)
    assert m == {"outputs": 8 * N * n * (4 + ni), "reference": 8 * N * (1 + 9 + 3 * n),
                 "disturbance_table": 8 * 3 * n * (N - 1) * 2}  # fmt: skip
    assert P.run_memory(sc, "mujoco")["disturbance_table"] == 0
    assert P.run_memory(sc, substeps=5)["disturbance_table"] == 8 * 3 * n * (N - 1) * 5
    assert P.run_memory(sc, n_internals=0)["outputs"] == 8 * N * n * 5
    assert P.run_memory(sc, n_internals=2)["outputs"] == 8 * N * n * 6
    # sensors on: readings, joint torque and the noise samples
    s1 = sc.with_overrides(sensors__delay_samples=1)
    assert P.run_memory(s1)["outputs"] == m["outputs"] + 8 * N * n * 3
    s2 = sc.with_overrides(sensors__position_noise_std_rad=0.1, sensors__velocity_noise_std_rad_s=1.0)
    assert P.run_memory(s2)["outputs"] == m["outputs"] + 8 * N * n * 5
    s3 = sc.with_overrides(actuator__lag_time_constant_s=0.01)
    assert P.run_memory(s3)["outputs"] == m["outputs"] + 8 * N * n * 3
    # the random disturbance: its table and the inverse FFT's work arrays
    s4 = sc.with_overrides(disturbance__random_std_nm=1.0)
    assert P.run_memory(s4)["disturbance_table"] == m["disturbance_table"] + 8 * 20 * (N - 1) * 2 * n
    assert P.run_memory(s4, "mujoco")["disturbance_table"] == 8 * 20 * (N - 1) * 2 * n
    # a joint task: no tool point
    j = Scenario.for_robot("ur5")
    mj = P.run_memory(j)
    assert mj["reference"] == 8 * j.n_steps * (1 + 3 * 6)
    assert mj["disturbance_table"] == 8 * 3 * 6 * (j.n_steps - 1) * 1


def test_memory_cap_both_sides_and_the_field_it_names():
    sc = short()
    pf = P.preflight(sc)
    assert pf.run_bytes == sum(P.run_memory(sc).values())
    assert P.preflight(sc, max_bytes=pf.run_bytes).run_bytes == pf.run_bytes
    ps = problems_of(sc, max_bytes=pf.run_bytes - 1)
    assert len(ps) == 1 and ps[0].startswith("time.duration_s: got 0.05; the run would need about")
    assert "(51 samples at 0.001 s: outputs" in ps[0]
    ps = problems_of(sc, substeps=1000, max_bytes=1 << 20)
    assert len(ps) == 1 and ps[0].startswith("substeps: got 1000;")
    assert "lower substeps, shorten" in ps[0]
    ps = problems_of(sc.with_overrides(time__substeps=1000), max_bytes=1 << 20)
    assert ps[0].startswith("time.substeps: got 1000;")
    assert P.MAX_RUN_BYTES == 1 << 30


def test_summary_line():
    pf = P.preflight(short())
    assert pf.summary() == (f"paper+overrides, 51 samples, 2 substeps, about "
                            f"{P._fmt_bytes(pf.run_bytes)} per run")  # fmt: skip
    assert P.preflight(short(), substeps=3).substeps == 3
    assert pf.plants == ("closed-form",) and pf.controller is None


# ------------------------------------------------------------------------------ arguments


def test_controller_and_plant_arguments():
    sc = short()
    assert P.preflight(sc, "ctc").controller == REGISTRY["ctc"]()
    p = REGISTRY["proposed"]()
    assert P.preflight(sc, p).controller is p
    with pytest.raises(ControllerError) as e:
        P.preflight(sc, "propsed")
    assert "did you mean 'proposed'" in str(e.value)
    assert isinstance(e.value, ScenarioError)
    assert problems_of(sc, plant=()) == ["plant: expected at least one of closed-form, mujoco"]
    ps = problems_of(sc, plant=["closed-form", "mujocoo"])
    assert ps == ["plant: got 'mujocoo'; expected one of closed-form, mujoco (did you mean 'mujoco'?)"]
    assert P.preflight(sc, plant=("closed-form",)).plants == ("closed-form",)
    ps = problems_of(sc, substeps=0, controller="nope")
    assert len(ps) == 2


def test_a_bad_scenario_file_is_named(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("seed = -1\n")
    with pytest.raises(ScenarioError) as e:
        P.preflight(str(f))
    assert e.value.source == str(f)


# ------------------------------------------------------------------------------ initial state


def test_initial_position_inside_the_divergence_bound_both_sides_and_sign():
    base = short(initial__q_offset_rad=[0.0, 0.1, 0.0])
    q0 = make_reference(base).q[0]
    bound = abs(q0[1] + 0.1)  # q(0) = q_d(0) + offset (not minus: q_d(0)[1] > 0)
    assert abs(q0[1] - 0.1) < bound - 0.05
    at = base.with_overrides(divergence__max_abs_q_rad=bound)
    assert problems_of(at) == []
    below = base.with_overrides(divergence__max_abs_q_rad=float(np.nextafter(bound, 0)))
    ps = problems_of(below)
    assert len(ps) == 1 and ps[0].startswith("initial.q_offset_rad: got [0.0, 0.1, 0.0]; ")
    assert "(joint 1)" in ps[0]
    # a bound that excludes q_d(0) itself names the bound
    tight = base.with_overrides(divergence__max_abs_q_rad=abs(q0[1]) * 0.5)
    ps = problems_of(tight)
    assert ps[0].startswith("divergence.max_abs_q_rad: got ")


def test_initial_velocity_inside_the_divergence_bound_both_sides():
    base = short(initial__qd_rad_s=[0.0, 0.0, -2.0])
    assert problems_of(base.with_overrides(divergence__max_abs_qd_rad_s=2.0)) == []
    ps = problems_of(base.with_overrides(divergence__max_abs_qd_rad_s=float(np.nextafter(2.0, 0))))
    assert len(ps) == 1 and ps[0].startswith("initial.qd_rad_s: got [0.0, 0.0, -2.0];")
    assert "(joint 2)" in ps[0]


# ------------------------------------------------------------------------------ loop tables


def test_loop_tables_of_the_paper_and_of_a_changed_plant():
    sc = short(initial__q_offset_rad=[0.1, -0.2, 0.3], initial__qd_rad_s=[1.0, 0.0, 0.0])
    ref = make_reference(sc)
    lt = loop_tables(sc, ref)
    np.testing.assert_array_equal(lt.q0, ref.q[0] + np.array([0.1, -0.2, 0.3]))
    np.testing.assert_array_equal(lt.qd0, [1.0, 0.0, 0.0])
    assert lt.robot_kind == "fara_at2" and lt.robot is None and lt.plant_rbd is None
    np.testing.assert_array_equal(lt.fara_rp, sc.robot_model().rp)
    assert lt.K == 0.001 and lt.max_q == 100.0 and lt.max_qd == sc.divergence.max_abs_qd_rad_s
    np.testing.assert_array_equal(lt.viscous, sc.friction.viscous)
    assert lt.random_disturbance is None and lt.sensing is None
    changed = sc.with_overrides(uncertainty__payload_kg=0.5, uncertainty__damping=[0.1, 0.2, 0.3],
                                disturbance__random_std_nm=[0.0, 2.0, 0.0], seed=9,
                                disturbance__random_bandwidth_hz=20.0)  # fmt: skip
    lt = loop_tables(changed, ref)
    assert lt.robot_kind == "tree" and lt.fara_rp is None and lt.plant_rbd is not None
    np.testing.assert_allclose(lt.viscous, np.array(sc.friction.viscous) + [0.1, 0.2, 0.3])
    seed, std, bw = lt.random_disturbance
    assert seed == 9 and std.tolist() == [0.0, 2.0, 0.0] and bw == 20.0
    assert loop_tables(sc.with_overrides(sensors__delay_samples=2), ref).sensing.meas_delay == 2
    noisy = loop_tables(sc.with_overrides(sensors__position_noise_std_rad=0.01), ref)
    assert noisy.sensing.pos_noise.shape == (ref.n_samples, 3)  # one row per reference sample
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        noisy.K = 1.0


# ------------------------------------------------------------------------------ controller


def test_funnel_must_contain_the_initial_error_both_sides():
    sc = short()  # |e(0)| = (0.15, 0.08, 0.10)
    PPC = REGISTRY["ppc"]
    with pytest.raises(ControllerError) as e:
        C.controller_for(sc, PPC(rho0=0.15))
    assert "rho0[0] = 0.15 <= |e_0(0)| = 0.15" in str(e.value)
    assert "rho0[1]" not in str(e.value)
    C.controller_for(sc, PPC(rho0=float(np.nextafter(0.15, 1))))
    with pytest.raises(ControllerError, match=r"rho0\[1\] = 0.08 <= \|e_1\(0\)\| = 0.08"):
        C.controller_for(sc, PPC(rho0=(0.2, 0.08, 0.2)))


def test_named_controllers_get_the_papers_gains_on_the_paper_robot():
    sc = short()
    for name in ("proposed", "ctc", "ntsmc"):
        assert C.controller_for(sc, name) == resolve(name)
    p = REGISTRY["proposed"]()
    assert C.controller_for(sc, p) is p
    with pytest.raises(ControllerError, match="TDE condition"):
        C.controller_for(sc, REGISTRY["proposed"](J_bar=(5.0, 5.0, 5.0)))


def test_adaptive_box_from_the_robot():
    from tdsmc import gains

    sc = short()
    ctrl = C.controller_for(sc, "adaptive_tde")
    base = REGISTRY["adaptive_tde"]()
    _, Ms = gains.mass_along_reference(sc, true_plant=False)
    lo, hi, _ = gains.adaptive_bounds(Ms, tuple(base.J_bar), base.j_min_ratio, base.j_max_ratio)
    assert ctrl.J_min == tuple(min(a, b) for a, b in zip(lo, base.J_bar, strict=True))
    assert ctrl.J_max == tuple(hi)
    # a J_min given is kept, J_max still from the robot
    given = REGISTRY["adaptive_tde"](J_min=(0.3, 0.3, 0.15))
    got = C.controller_for(sc, given)
    assert got.J_min == (0.3, 0.3, 0.15) and got.J_max == tuple(hi)
    with pytest.raises(ControllerError, match=r"J_max \(the adaptive J_bar's box\)"):
        C.controller_for(sc, REGISTRY["adaptive_tde"](J_min=(0.3, 0.3, 0.15), J_max=(9.0, 9.0, 9.0)))


def test_a_robots_default_controller():
    sc = Scenario.for_robot("ur5").with_overrides(time__duration_s=0.05, metrics__rmse_window_s=[0, 0.05])
    from tdsmc import gains

    assert C.controller_for(sc, "ctc") == gains.default_controller("ctc", sc)


# ------------------------------------------------------------------------------ feasibility


def test_feasibility_against_the_closed_form_inverse_dynamics():
    sc = short()
    ref = make_reference(sc)
    f = FE.feasibility(sc, ref)
    fara = sc.robot_model()
    tau = np.array([fara.mass_matrix(q) @ a + fara.coriolis_matrix(q, v) @ v + fara.gravity(q)
                    for q, v, a in zip(ref.q, ref.qd, ref.qdd, strict=True)])  # fmt: skip
    k = np.argmax(np.abs(tau), axis=0)
    np.testing.assert_allclose(f.nominal_peak, np.abs(tau)[k, range(3)], rtol=1e-9)
    np.testing.assert_array_equal(f.nominal_t, ref.t[k])
    np.testing.assert_allclose(f.true_peak, f.nominal_peak, rtol=1e-12)
    vis, cou = sc.friction_arrays()
    total = tau + vis * ref.qd + cou * np.sign(ref.qd)
    for j, a, w, p in zip(*sc.disturbance_arrays(), strict=True):
        total[:, j] += a * np.sin(w * ref.t + p)
    kt = np.argmax(np.abs(total), axis=0)
    np.testing.assert_allclose(f.total_peak, np.abs(total)[kt, range(3)], rtol=1e-9)
    np.testing.assert_array_equal(f.total_t, ref.t[kt])
    ks = np.argmax(np.abs(ref.qd), axis=0)
    np.testing.assert_array_equal(f.speed_peak, np.abs(ref.qd)[ks, range(3)])
    assert f.worst_ratio == pytest.approx(max(f.nominal_peak / np.array([35.0, 55.0, 30.0])))
    assert FE.feasibility(sc) is FE.feasibility(sc)  # cached for the scenario's own reference
    # a payload: the true plant needs more
    heavy = sc.with_overrides(uncertainty__payload_kg=5.0)
    fh = FE.feasibility(heavy, make_reference(heavy))
    assert (fh.true_peak[1:] > f.true_peak[1:]).all()
    np.testing.assert_allclose(fh.nominal_peak, f.nominal_peak, rtol=1e-12)


def _feas(need, tau_max, nominal=None):
    z = np.zeros(len(need))
    return FE.Feasibility(("a", "b")[: len(need)], np.array(tau_max, float),
                          np.array(need if nominal is None else nominal, float), z,
                          np.array(need, float), z, z, z, z, z, np.full(len(need), math.inf))  # fmt: skip


def test_infeasible_joints_both_sides_of_the_limit():
    assert _feas([10.0, 5.0], [10.0, 5.0]).infeasible() == []
    assert _feas([10.0, 5.0], [10.0, float(np.nextafter(5.0, 0))]).infeasible() == [1]
    assert _feas([1.0, 5.0], [10.0, 10.0], nominal=[11.0, 0.0]).infeasible() == [0]
    assert _feas([2.0, 5.0], [4.0, 10.0], nominal=[3.0, 0.0]).worst_ratio == 0.75


def test_feasibility_problem_message():
    sc = short()
    f = FE.feasibility(sc, make_reference(sc))
    lim = list(sc.limits.tau_max)
    lim[2] = float(np.nextafter(f.nominal_peak[2], 0))
    low = sc.with_overrides(limits__tau_max=lim)
    ps = FE.feasibility_problems(low, make_reference(low))
    assert len(ps) == 1 and ps[0].startswith(f"limits.tau_max.2: got {lim[2]:g}; the reference needs")
    assert "on the" not in ps[0].split("(inverse")[0]  # the nominal plant: no plant named
    assert problems_of(low)[0] == ps[0]
    lim[2] = float(f.nominal_peak[2])
    assert FE.feasibility_problems(sc.with_overrides(limits__tau_max=lim), make_reference(sc)) == []
    heavy = sc.with_overrides(uncertainty__payload_kg=5.0, limits__tau_max=[35, 55, f.nominal_peak[2] * 1.01])
    ps = FE.feasibility_problems(heavy, make_reference(heavy))
    assert len(ps) == 1 and " on the true plant (" in ps[0]
    assert "as described, " in ps[0]


def test_tde_warning_threshold_both_sides():
    assert FE.TDE_WARN == 0.95
    assert FE.tde_warning(float(np.nextafter(0.95, 0)), 1.0) is None
    w = FE.tde_warning(0.95, 1.5)
    assert w.startswith("warning: the TDE condition's worst value 0.9500 (at t = 1.5 s)")
    assert "corrects only 5 % of its error per sample" in w


def test_check_report_lines():
    pf = P.preflight(short())
    lines, warn = FE.check_report(pf)
    assert warn is None
    assert lines[0] == "Cartesian path, worst point of each check:"
    assert any(x.startswith("  joint1: nominal ") for x in lines)
    assert lines[-1].startswith("TDE condition, proposed J_bar = [0.4, 0.4, 0.2]")


def test_mjcf_file_hints(tmp_path):
    from types import SimpleNamespace

    p = tmp_path / "arm.xml"
    p.write_text("""<mujoco><compiler settotalmass="10" boundmass="auto" boundinertia="0.001"
      inertiafromgeom="false"/><worldbody>
      <body name="l1"><joint name="j1" ref="0.5"/><inertial mass="1" pos="0 0 0" diaginertia="1 1 1"/>
        <body name="l2"><joint name="j2" pos="0 0 0.1"/></body></body>
      <body name="fixed"/></worldbody></mujoco>""")
    robot = SimpleNamespace(format="mjcf", _mjcf_path=str(p))
    hint = FE._file_hint(robot, False)
    assert hint.startswith(" (in the file: <compiler settotalmass=\"10\"> rescales the masses in "
                           "MuJoCo only (Pinocchio reads the <inertial> elements as written); "
                           "<compiler boundinertia=\"0.001\"> raises small inertias")  # fmt: skip
    assert "boundmass" not in hint and "inertiafromgeom" not in hint
    assert "joints ['j1'] have a ref (MuJoCo's qpos0)" in hint
    assert "bodies ['l2'] have no <inertial>" in hint
    assert "away from their body's origin" not in hint
    assert "joints ['j2'] are away from their body's origin" in FE._file_hint(robot, True)
    assert hint.endswith(")")
    assert FE._file_hint(SimpleNamespace(format="urdf"), True) == ""
    q = tmp_path / "plain.xml"
    q.write_text('<mujoco><worldbody><body name="a"><joint name="j" ref="0"/>'
                 '<inertial mass="1" pos="0 0 0" diaginertia="1 1 1"/></body></worldbody></mujoco>')
    assert FE._file_hint(SimpleNamespace(format="mjcf", _mjcf_path=str(q)), True) == ""


def test_every_argument_problem_at_once_with_a_bad_scenario():
    ps = problems_of("no-such-scenario", controller="nope", plant=5, substeps=0)
    assert len(ps) == 4
    assert any(p.startswith("plant: got 5; expected one of closed-form, mujoco") for p in ps)
    assert any(p.startswith("controller: got 'nope'") for p in ps)
    assert any(p.startswith("substeps: got 0") for p in ps)
    # a bad substeps stops before any work on a good scenario too
    assert problems_of(short(), substeps=1001) == [P.check_substeps(1001)[0]]


def test_memory_estimate_of_invalid_plants_is_the_closed_forms():
    sc = short()
    cf = sum(P.run_memory(sc, "closed-form").values())
    with pytest.raises(ScenarioError) as e:
        P.preflight(sc, plant="nope", max_bytes=cf - 1)
    assert any(p.startswith("time.duration_s: got 0.05; the run would need") for p in e.value.problems)
    with pytest.raises(ScenarioError) as e:
        P.preflight(sc, plant="nope", max_bytes=cf)
    assert len(e.value.problems) == 1


def test_problem_and_feasibility_are_frozen():
    import dataclasses

    pf = P.preflight(short())
    with pytest.raises(dataclasses.FrozenInstanceError):
        pf.substeps = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        FE.feasibility(pf.scenario, pf.reference).tau_max = None


def test_memory_problem_blames_the_substeps_only_when_the_table_is_larger_than_the_rest():
    sc = short()
    tie = {"outputs": 600, "reference": 400, "disturbance_table": 1000}
    assert P._memory_problem(sc, tie, 2000, 1000, None).startswith("time.duration_s: got 0.05;")
    more = dict(tie, disturbance_table=1001)
    assert P._memory_problem(sc, more, 2001, 1000, None).startswith("time.substeps: got 2;")
    assert P._memory_problem(sc, more, 2001, 1000, 7).startswith("substeps: got 7;")
    assert "(51 samples at 0.001 s: outputs 600 B, reference 400 B, disturbance table 1001 B)" in (
        P._memory_problem(sc, more, 2001, 1000, 7))


def test_adaptive_box_is_the_robot_as_described_not_the_true_plant():
    from tdsmc import gains

    sc = short(uncertainty__payload_kg=0.5)
    base = REGISTRY["adaptive_tde"]()
    box = {}
    for true in (False, True):
        _, Ms = gains.mass_along_reference(sc, true_plant=true)
        box[true] = gains.adaptive_bounds(Ms, tuple(base.J_bar), base.j_min_ratio, base.j_max_ratio)
    assert box[False][1] != box[True][1]  # the payload changes the box ...
    assert C.controller_for(sc, "adaptive_tde").J_max == tuple(box[False][1])  # ... it is not used


def test_adaptive_j_bar_of_the_wrong_length():
    with pytest.raises(ControllerError, match=r"^AdaptiveTDEParams.J_bar: got 2 entries; expected n_dof = 3$"):
        C.controller_for(short(), REGISTRY["adaptive_tde"](J_bar=(0.4, 0.4)))
    # adaptive_box called directly (controller_for checks the length first, by the TDE check)
    with pytest.raises(ControllerError, match=r"^ProposedParams.J_bar: got 2 entries; expected n_dof = 3$"):
        C.adaptive_box(short(), REGISTRY["adaptive_tde"](J_bar=(0.4, 0.4)))


def test_feasibility_of_a_file_robot_is_recomputed_when_the_file_changes(tmp_path):
    import os

    from test_pinned_reference import _arm_urdf

    p = tmp_path / "arm.urdf"
    _arm_urdf(p)
    sc = Scenario.for_robot(p, time__duration_s=0.02, metrics__rmse_window_s=[0, 0.02])
    first = FE.feasibility(sc)
    assert FE.feasibility(sc) is first
    os.utime(p, ns=(p.stat().st_mtime_ns + 10**9,) * 2)
    assert FE.feasibility(sc) is not first


def test_mujoco_plant_agrees_with_the_compiled_one_on_the_paper_and_with_a_payload():
    assert FE.mujoco_plant_problems(short()) == []
    assert FE.mujoco_plant_problems(short(uncertainty__payload_kg=0.5)) == []


def test_later_problems_of_a_scenario_file_name_the_file_and_a_name_does_not(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[time]\nduration_s = 0.05\n[metrics]\nrmse_window_s = [0.0, 0.05]\n")
    with pytest.raises(ScenarioError) as e:
        P.preflight(str(f), max_bytes=1)  # loads, then fails the memory check
    assert e.value.source == str(f)
    with pytest.raises(ScenarioError) as e:
        P.preflight(f, max_bytes=1)
    assert e.value.source == str(f)
    with pytest.raises(ScenarioError) as e:
        P.preflight("paper", max_bytes=1)
    assert e.value.source is None
