"""The scenario's validators pinned on both sides of every bound (tdsmc.scenario: fields,
sections, the cross-field rules of the schema, the TOML helpers): a value exactly at a bound is
accepted or refused as documented, one step (one ulp, or 1 for an integer) past it the other
way; the documented defaults; the derived arrays against hand computations. Fast (no run, no
reference), also in pure Python for scripts/mutate.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdsmc import Scenario, ScenarioError
from tdsmc.scenario import fields as F
from tdsmc.scenario import sections as S
from tdsmc.scenario import toml as T
from tdsmc.scenario.schema import _CHANGES_PREFIX, describe_changes
from tdsmc.scenario.sections import _PAPER_DESCRIPTION

UP = math.inf
DOWN = -math.inf


def problems(data) -> list[str]:
    """Every problem ``Scenario.from_dict(data)`` reports ([] when valid)."""
    try:
        Scenario.from_dict(data)
    except ScenarioError as exc:
        return list(exc.problems)
    return []


def bad(data, field: str) -> str:
    """The one problem of ``data`` at ``field`` (asserting there is exactly one)."""
    ps = [p for p in problems(data) if p.startswith(field + ":")]
    assert len(ps) == 1, problems(data)
    return ps[0]


def ok(data) -> None:
    assert problems(data) == []


def short(**sections) -> dict:
    """A 1 s scenario (so that grid-relative bounds are small numbers)."""
    d = {"time": {"duration_s": 1.0}, "metrics": {"rmse_window_s": [0.0, 1.0]}}
    for k, v in sections.items():
        d[k] = {**d.get(k, {}), **v}
    return d


# ------------------------------------------------------------------------------ constants


def test_documented_constants():
    assert F.DEFAULT_SUBSTEPS == 2
    assert F.SUBSTEPS_RANGE == (1, 1000)
    assert F.MAX_RUN_BYTES == 2**30
    assert F.MAX_FILE_BYTES == 2**20
    assert F.MAX_NESTING == 32
    assert F.MAX_SAMPLES == 100_000_000
    assert F.ROBOT_N_DOF == {"fara_at2": 3}
    assert F._INT64_MAX == 9223372036854775807


def test_number_formatting_and_bound_texts():
    assert F._fmt_num(3.0) == "3"
    assert F._fmt_num(2.5) == "2.5"
    assert F._fmt_num(999999999999999.0) == "999999999999999"
    assert F._fmt_num(1e15) == "1000000000000000.0"
    assert F._fmt_num(-1e15) == "-1000000000000000.0"
    assert F._bounds_text() == ""
    assert F._bounds_text(gt=0) == "> 0"
    assert F._bounds_text(ge=1) == ">= 1"
    assert F._bounds_text(lt=2) == "< 2"
    assert F._bounds_text(le=0.5) == "<= 0.5"
    assert F._bounds_text(gt=0, le=10) == "> 0 and <= 10"


def test_field_texts_in_messages():
    assert bad({"time": {"duration_s": 0.0}}, "time.duration_s").endswith("expected a number > 0")
    assert bad({"initial": {"q_offset_rad": [0.0, math.nan, 0.0]}},
               "initial.q_offset_rad.1").endswith("expected a finite number")  # fmt: skip
    assert bad({"uncertainty": {"payload_kg": -1.0}}, "uncertainty.payload_kg").endswith(
        "expected a number >= 0 and <= 10000")
    assert bad({"time": {"substeps": 0}}, "time.substeps").endswith("an integer in 1..1000")
    assert bad({"disturbance": {"terms": [{"joint": -1, "amplitude": 1.0, "omega_rad_s": 1.0}]}},
               "disturbance.terms.0.joint").endswith("an integer >= 0")  # fmt: skip
    assert bad({"sensors": {"delay_samples": -1}}, "sensors.delay_samples").endswith(
        "an integer in 0..100000000")
    assert bad({"seed": -1}, "seed").endswith("an integer >= 0 and < 2**63")
    assert bad({"reference": {"offset_m": [1.0, 2.0]}}, "reference.offset_m").endswith(
        "a list of 3 finite numbers (X, Y, Z)")
    assert bad({"friction": {"viscous": []}}, "friction.viscous").endswith(
        "a list of numbers >= 0 (one per joint)")


# ------------------------------------------------------------------------------ integer bounds


@pytest.mark.parametrize("v,good", [(0, False), (1, True), (1000, True), (1001, False)])
def test_substeps_bounds(v, good):
    d = {"time": {"substeps": v}}
    if good:
        ok(d)
        assert Scenario.from_dict(d).time.substeps == v
    else:
        bad(d, "time.substeps")


@pytest.mark.parametrize("v,good", [(-1, False), (0, True), (2**63 - 1, True), (2**63, False)])
def test_seed_bounds(v, good):
    (ok if good else lambda d: bad(d, "seed"))({"seed": v})


@pytest.mark.parametrize("sec", ["sensors", "actuator"])
def test_delay_samples_bounds(sec):
    # field bound 0..MAX_SAMPLES, and the cross-field rule: fewer than the run's samples
    n = 1001  # 1 s at 1 ms
    ok(short(**{sec: {"delay_samples": 0}}))
    ok(short(**{sec: {"delay_samples": n - 1}}))
    p = bad(short(**{sec: {"delay_samples": n}}), f"{sec}.delay_samples")
    assert "fewer than the run's 1001 samples" in p
    bad(short(**{sec: {"delay_samples": -1}}), f"{sec}.delay_samples")
    bad({sec: {"delay_samples": F.MAX_SAMPLES + 1}}, f"{sec}.delay_samples")
    bad({sec: {"delay_samples": True}}, f"{sec}.delay_samples")


@pytest.mark.parametrize("v,good", [(0, True), (1, False), (2, True), (2**53 - 1, True),
                                    (2**53, False), (-2, False), (True, False), (2.0, False)])  # fmt: skip
def test_encoder_counts_bounds(v, good):
    d = {"sensors": {"encoder_counts_per_rev": v}}
    if good:
        sc = Scenario.from_dict(d)
        assert sc.sensors.encoder_counts_per_rev == v
        assert type(sc.sensors.encoder_counts_per_rev) is int
    else:
        bad(d, "sensors.encoder_counts_per_rev")
    dl = {"sensors": {"encoder_counts_per_rev": [2, v, 0]}}
    if good:
        assert Scenario.from_dict(dl).sensors.encoder_counts_per_rev == (2, v, 0)
    else:
        bad(dl, "sensors.encoder_counts_per_rev")


def test_disturbance_term_joint_index_bounds():
    term = {"amplitude": 1.0, "omega_rad_s": 1.0}
    ok({"disturbance": {"terms": [{"joint": 0, **term}, {"joint": 2, **term}]}})
    p = bad({"disturbance": {"terms": [{"joint": 0, **term}, {"joint": 3, **term}]}},
            "disturbance.terms.1.joint")  # fmt: skip
    assert "a joint index in 0..2 (fara_at2 has 3 joints)" in p


# ------------------------------------------------------------------------------ float bounds


def _step(x, direction):
    return float(np.nextafter(x, direction))


@pytest.mark.parametrize("path,lo,lo_incl,hi,hi_incl", [
    ("metrics.convergence_tol_rad", 0.0, False, None, None),
    ("uncertainty.inertia_scale", 0.0, False, 10.0, True),
    ("uncertainty.coriolis_scale", 0.0, False, 10.0, True),
    ("uncertainty.gravity_scale", 0.0, False, 10.0, True),
    ("uncertainty.link_mass_scale", 0.0, False, 10.0, True),
    ("uncertainty.link_inertia_scale", 0.0, False, 10.0, True),
    ("uncertainty.payload_kg", 0.0, True, 1e4, True),
    ("actuator.lag_time_constant_s", 0.0, True, None, None),
    ("divergence.max_abs_q_rad", 0.0, False, None, None),
    ("divergence.max_abs_qd_rad_s", 0.0, False, None, None),
    ("disturbance.random_bandwidth_hz", 0.0, False, None, None),
])  # fmt: skip
def test_scalar_float_bounds_both_sides(path, lo, lo_incl, hi, hi_incl):
    sec, key = path.split(".")

    def d(v):
        return {sec: {key: v}}

    at_lo, past_lo = d(lo), d(_step(lo, DOWN))
    (ok if lo_incl else lambda x: bad(x, path))(at_lo)
    bad(past_lo, path)
    ok(d(_step(lo, UP)))
    if hi is not None:
        (ok if hi_incl else lambda x: bad(x, path))(d(hi))
        bad(d(_step(hi, UP)), path)
    for v in (math.inf, math.nan):
        bad(d(v), path)
    bad(d("1"), path)  # strict: no strings for numbers


@pytest.mark.parametrize("path,le", [
    ("disturbance.random_std_nm", 1e9),
    ("sensors.position_noise_std_rad", 1e3),
    ("sensors.velocity_noise_std_rad_s", 1e6),
])  # fmt: skip
def test_one_or_per_joint_float_bounds_both_sides(path, le):
    sec, key = path.split(".")
    extra = {"disturbance": {"random_bandwidth_hz": 1.0}} if sec == "disturbance" else {}

    def d(v):
        return {**extra, sec: {**extra.get(sec, {}), key: v}}

    ok(d(0))
    ok(d(le))
    ok(d([0.0, le, 1]))
    bad(d(_step(0.0, DOWN)), path)
    bad(d(_step(le, UP)), path)
    bad(d([0.0, _step(le, UP), 1.0]), path)
    bad(d([]), path)
    bad(d(True), path)
    bad(d([1.0, True, 1.0]), path)
    bad(d(math.inf), path)
    bad(d(math.nan), path)
    sc = Scenario.from_dict(d(1))
    v = getattr(getattr(sc, sec), key)
    assert v == 1.0 and type(v) is float
    sc = Scenario.from_dict(d([1, 2, 3]))
    assert getattr(getattr(sc, sec), key) == (1.0, 2.0, 3.0)


def test_tau_max_bounds_both_sides():
    ok({"limits": {"tau_max": [1e9, 1e9, 1e9]}})
    bad({"limits": {"tau_max": [1e9, _step(1e9, UP), 1.0]}}, "limits.tau_max.1")
    bad({"limits": {"tau_max": [0.0, 1.0, 1.0]}}, "limits.tau_max.0")
    ok({"limits": {"tau_max": [5e-324, 1.0, 1.0]}})


def test_vector_lengths():
    ok({"reference": {"offset_m": [0.43, 0.0, 0.26]}})
    bad({"reference": {"offset_m": [0.43, 0.0]}}, "reference.offset_m")
    bad({"reference": {"offset_m": [0.43, 0.0, 0.26, 0.0]}}, "reference.offset_m")
    bad({"friction": {"viscous": []}}, "friction.viscous")
    bad({"metrics": {"rmse_window_s": [1.0]}}, "metrics.rmse_window_s")
    bad({"uncertainty": {"payload_com_m": [0.0, 0.0]}}, "uncertainty.payload_com_m")
    bad({"uncertainty": {"payload_inertia_kgm2": [0.0, -1.0, 0.0]}},
        "uncertainty.payload_inertia_kgm2.1")  # fmt: skip
    sc = Scenario.from_dict({"friction": {"viscous": [1, 2, 3]}})
    assert sc.friction.viscous == (1.0, 2.0, 3.0) and isinstance(sc.friction.viscous, tuple)


def test_strict_frozen_no_unknown_keys_and_constructor_errors():
    p = problems({"time": {"durations": 1.0}})
    assert len(p) == 1 and p[0].startswith("time.durations")
    sc = Scenario()
    with pytest.raises(Exception):  # noqa: B017 - pydantic's frozen-instance error
        sc.time.substeps = 3
    with pytest.raises(ScenarioError):
        S.TimeSection(substeps=0)


def test_ints_accepted_for_floats():
    assert S.TimeSection(duration_s=1).duration_s == 1.0
    assert isinstance(S.TimeSection(duration_s=1), S.TimeSection)


# ------------------------------------------------------------------------------ section rules


def test_sample_time_at_most_the_duration_both_sides():
    ok({"time": {"duration_s": 0.5, "sample_time_s": 0.5}, "metrics": {"rmse_window_s": [0, 0.5],
        "chattering_cutoff_hz": 0.5}})  # fmt: skip
    with pytest.raises(ScenarioError) as e:
        S.TimeSection(duration_s=0.5, sample_time_s=_step(0.5, UP))
    assert "a number <= time.duration_s (0.5)" in str(e.value)
    S.TimeSection(duration_s=0.5, sample_time_s=0.5)


def test_rmse_window_start_before_end_both_sides():
    S.MetricsSection(rmse_window_s=(1.0, _step(1.0, UP)))
    with pytest.raises(ScenarioError) as e:
        S.MetricsSection(rmse_window_s=(1.0, 1.0))
    assert "0 <= start < end" in str(e.value)
    with pytest.raises(ScenarioError):
        S.MetricsSection(rmse_window_s=(2.0, 1.0))


def test_rmse_window_end_at_most_the_duration_both_sides():
    ok({"time": {"duration_s": 1.0}, "metrics": {"rmse_window_s": [0.0, 1.0]}})
    p = bad({"time": {"duration_s": 1.0}, "metrics": {"rmse_window_s": [0.0, _step(1.0, UP)]}},
            "metrics.rmse_window_s.1")  # fmt: skip
    assert "a number <= time.duration_s (1.0)" in p


def test_chattering_cutoff_below_nyquist_both_sides():
    # K = 1 ms: Nyquist 500 Hz, refused at 500, accepted just below
    ok(short(metrics={"chattering_cutoff_hz": _step(500.0, DOWN)}))
    p = bad(short(metrics={"chattering_cutoff_hz": 500.0}), "metrics.chattering_cutoff_hz")
    assert "Nyquist frequency 0.5 / time.sample_time_s = 500 Hz" in p


def test_random_bandwidth_between_one_line_and_nyquist_both_sides():
    # T = 1 s, K = 1 ms: at least 1 / (2 T) = 0.5 Hz, below 500 Hz
    on = {"random_std_nm": 1.0}
    ok(short(disturbance={**on, "random_bandwidth_hz": 0.5}))
    ok(short(disturbance={**on, "random_bandwidth_hz": _step(500.0, DOWN)}))
    p = bad(short(disturbance={**on, "random_bandwidth_hz": _step(0.5, DOWN)}),
            "disturbance.random_bandwidth_hz")  # fmt: skip
    assert ">= 1 / (2 time.duration_s) = 0.5 Hz and < the Nyquist frequency" in p
    bad(short(disturbance={**on, "random_bandwidth_hz": 500.0}), "disturbance.random_bandwidth_hz")
    # off: not checked
    ok(short(disturbance={"random_bandwidth_hz": 500.0}))
    ok(short(disturbance={"random_std_nm": [0.0, 0.0, 0.0], "random_bandwidth_hz": 500.0}))
    bad(short(disturbance={"random_std_nm": [0.0, 2.0, 0.0], "random_bandwidth_hz": 500.0}),
        "disturbance.random_bandwidth_hz")  # fmt: skip


def test_whole_number_of_steps_tolerance():
    ok({"time": {"duration_s": 1.0, "sample_time_s": 0.1}, "metrics": {"rmse_window_s": [0, 1],
        "chattering_cutoff_hz": 1.0}})  # fmt: skip
    p = bad({"time": {"duration_s": 1.0, "sample_time_s": 0.3}, "metrics": {
        "rmse_window_s": [0, 1], "chattering_cutoff_hz": 1.0}}, "time.sample_time_s")  # fmt: skip
    assert "into a whole number of steps (it gives 3.33333)" in p
    # a relative error of 1e-9 of the step count: 1000 steps +- 1e-6 steps
    K = 1.0 / (1000 + 0.9e-6)
    ok(short(time={"sample_time_s": K}))
    K = 1.0 / (1000 + 1.2e-6)
    bad(short(time={"sample_time_s": K}), "time.sample_time_s")


def test_sample_count_bound_both_sides():
    K = 1e-3
    at = {"time": {"duration_s": (F.MAX_SAMPLES - 1) * K, "sample_time_s": K}}
    ok(at)
    over = {"time": {"duration_s": F.MAX_SAMPLES * K, "sample_time_s": K}}
    p = bad(over, "time.sample_time_s")
    assert f"at most {F.MAX_SAMPLES} samples" in p and f"it gives {F.MAX_SAMPLES + 1}" in p


def test_infinite_step_count():
    p = bad({"time": {"duration_s": 1e308, "sample_time_s": 1e-300}}, "time.sample_time_s")
    assert "a finite number of steps" in p


def test_per_joint_lengths_of_the_closed_form():
    for sec, key in F.PER_JOINT_FIELDS:
        v = [1.0, 1.0] if key != "encoder_counts_per_rev" else [0, 0]
        extra = {"random_bandwidth_hz": 1.0} if key == "random_std_nm" else {}
        p = bad({sec: {key: v, **extra}}, f"{sec}.{key}")
        assert "a list of 3 numbers (one per joint of fara_at2)" in p


def test_every_problem_at_once_including_cross_field_ones_of_invalid_data():
    ps = problems({"time": {"substeps": 0}, "metrics": {"chattering_cutoff_hz": 600.0},
                   "limits": {"tau_max": [1.0, 1.0]}, "seed": -1})  # fmt: skip
    fields = sorted(p.split(":")[0] for p in ps)
    assert fields == ["limits.tau_max", "metrics.chattering_cutoff_hz", "seed", "time.substeps"]
    # a failed field's cross-field rule is skipped, the others still run
    ps = problems({"time": {"sample_time_s": -1.0}, "metrics": {"rmse_window_s": [0.0, 30.0]}})
    assert sorted(p.split(":")[0] for p in ps) == ["metrics.rmse_window_s.1", "time.sample_time_s"]


def test_robot_section_exactly_one_source_and_names():
    r = S.RobotSection()
    assert (r.model, r.urdf, r.mjcf, r.elbow, r.locked_joints) == ("fara_at2", None, None, -1, ())
    assert r.source == "fara_at2" and r.display_name == "fara_at2"
    f = S.RobotSection(urdf="/x/arm.urdf")
    assert f.model is None and f.source == "/x/arm.urdf" and f.display_name == "arm"
    m = S.RobotSection(mjcf="dir/arm2.xml")
    assert m.source == "dir/arm2.xml" and m.display_name == "arm2"
    with pytest.raises(ScenarioError) as e:
        S.RobotSection(model="ur5", urdf="/x/arm.urdf")
    assert "exactly one of robot.model, robot.urdf, robot.mjcf" in str(e.value)
    with pytest.raises(ScenarioError):
        S.RobotSection(model=None)
    with pytest.raises(ScenarioError) as e:
        S.RobotSection(model="pandaa")
    assert "did you mean 'panda'" in str(e.value)
    with pytest.raises(ScenarioError):
        S.RobotSection(elbow=0)
    S.RobotSection(elbow=-1)


def test_active_flags():
    assert not S.SensorsSection().active and not S.ActuatorSection().active
    assert S.SensorsSection(encoder_counts_per_rev=2).active
    assert S.SensorsSection(encoder_counts_per_rev=[0, 2, 0]).active
    assert not S.SensorsSection(encoder_counts_per_rev=[0, 0, 0]).active
    assert S.SensorsSection(position_noise_std_rad=1e-9).active
    assert S.SensorsSection(velocity_noise_std_rad_s=[0.0, 1e-9]).active
    assert S.SensorsSection(delay_samples=1).active
    assert S.SensorsSection(velocity_source="finite_difference").active
    assert S.ActuatorSection(delay_samples=1).active
    assert S.ActuatorSection(lag_time_constant_s=5e-324).active
    assert S._any_on((0.0, 1.0)) and not S._any_on((0.0, 0.0)) and S._any_on(3) and not S._any_on(0)


def test_plant_is_nominal_flag_for_each_field():
    assert S.UncertaintySection().plant_is_nominal
    for kw in ({"payload_kg": 1e-9}, {"link_mass_scale": 0.9}, {"link_inertia_scale": 1.1},
               {"damping": (0.0, 0.1, 0.0)}, {"armature": (0.0, 0.0, 0.1)}):  # fmt: skip
        assert not S.UncertaintySection(**kw).plant_is_nominal, kw
    # the nominal model's scales are not the plant
    assert S.UncertaintySection(inertia_scale=0.5, gravity_scale=2.0).plant_is_nominal


def test_documented_defaults():
    sc = Scenario()
    assert sc.metrics.rmse_window_s == (2.0, 20.0)
    assert sc.metrics.convergence_tol_rad == 1e-3 and sc.metrics.chattering_cutoff_hz == 50.0
    assert sc.divergence.max_abs_q_rad == 100.0
    assert sc.disturbance.random_std_nm == 0.0 and sc.disturbance.random_bandwidth_hz == 5.0
    u = sc.uncertainty
    assert (u.inertia_scale, u.coriolis_scale, u.gravity_scale) == (0.85, 0.85, 0.85)
    assert (u.payload_kg, u.link_mass_scale, u.link_inertia_scale) == (0.0, 1.0, 1.0)
    assert u.payload_com_m == (0.0, 0.0, 0.0) and u.payload_inertia_kgm2 == (0.0, 0.0, 0.0)
    assert u.damping == (0.0, 0.0, 0.0) and u.armature == (0.0, 0.0, 0.0)
    assert sc.actuator.lag_time_constant_s == 0.0 and sc.actuator.delay_samples == 0
    assert sc.sensors.encoder_counts_per_rev == 0 and sc.sensors.position_noise_std_rad == 0.0
    assert sc.sensors.velocity_noise_std_rad_s == 0.0
    assert sc.time.substeps == 2 and sc.seed == 0 and sc.name == "paper"
    assert sc.sensors.velocity_source == "measured" and sc.sensors.delay_samples == 0
    assert sc.initial.qd_rad_s == (0.0, 0.0, 0.0)
    assert [(t.joint, t.amplitude, t.omega_rad_s, t.phase_rad) for t in sc.disturbance.terms] == [
        (0, -2.0, 0.5, 0.0), (0, -2.0, 1.0, 0.0), (1, 2.0, 0.5, 0.0), (1, 1.5, 0.75, 0.0),
        (2, -1.5, 0.5, 0.0), (2, -0.8, 0.25, 0.0)]  # fmt: skip


# ------------------------------------------------------------------------------ derived values


def test_n_steps_and_time_grid():
    sc = Scenario.from_dict(short(time={"sample_time_s": 0.25}, metrics={"chattering_cutoff_hz": 1.0}))
    assert sc.n_steps == 5 and sc.n_dof == 3
    np.testing.assert_array_equal(sc.time_grid(), [0.0, 0.25, 0.5, 0.75, 1.0])
    assert Scenario().n_steps == 20001


def test_arrays_for_the_plant_and_tau_d():
    sc = Scenario.from_dict({"friction": {"viscous": [1, 2, 3], "coulomb": [0.5, 0, 0]},
                             "limits": {"tau_max": [10, 20, 30]},
                             "disturbance": {"terms": [
                                 {"joint": 2, "amplitude": 2.0, "omega_rad_s": 3.0, "phase_rad": 0.5},
                                 {"joint": 2, "amplitude": -1.0, "omega_rad_s": 1.0},
                                 {"joint": 0, "amplitude": 4.0, "omega_rad_s": 0.0,
                                  "phase_rad": 1.0}]}})  # fmt: skip
    v, c = sc.friction_arrays()
    np.testing.assert_array_equal(v, [1, 2, 3])
    np.testing.assert_array_equal(c, [0.5, 0, 0])
    j, a, w, p = sc.disturbance_arrays()
    assert j.dtype == np.int64 and j.tolist() == [2, 2, 0]
    assert a.tolist() == [2.0, -1.0, 4.0] and w.tolist() == [3.0, 1.0, 0.0]
    assert p.tolist() == [0.5, 0.0, 1.0]
    t = 0.7
    want = [4.0 * math.sin(1.0), 0.0, 2.0 * math.sin(3.0 * t + 0.5) - math.sin(t)]
    np.testing.assert_allclose(sc.disturbance_at(t), want, rtol=1e-15)
    np.testing.assert_array_equal(sc.tau_max_array(), [10, 20, 30])
    np.testing.assert_array_equal(sc.tau_min_array(), [-10, -20, -30])
    assert sc.robot_model().elbow == -1
    assert Scenario.from_dict({"robot": {"elbow": 1}}).robot_model().elbow == 1


def test_robot_model_only_for_the_fara():
    sc = Scenario.for_robot("ur5")
    with pytest.raises(ValueError, match="closed-form model exists for fara_at2 only"):
        sc.robot_model()
    assert sc.n_dof == 6


# ------------------------------------------------------------------------------ names, changes


def test_names_and_descriptions_of_changed_scenarios():
    assert Scenario.from_dict({}) == Scenario()
    a = Scenario.from_dict({"seed": 3})
    assert a.name == "paper+overrides"
    assert a.description == _CHANGES_PREFIX + "seed = 3 (was 0)."
    assert Scenario.from_dict({"seed": 0}).name == "paper"
    assert Scenario.from_dict({"seed": 3, "name": "x"}).name == "x"
    b = Scenario().with_overrides(seed=3)
    assert b.name == "paper+overrides" and b.description == a.description
    back = b.with_overrides(seed=0)
    assert back.name == "paper" and back.description == _PAPER_DESCRIPTION
    c = b.with_overrides(time__substeps=4)
    assert c.name == "paper+overrides" and "time.substeps = 4 (was 2)" in c.description
    own = Scenario.from_dict({"name": "mine", "description": "Mine."}).with_overrides(seed=1)
    assert own.name == "mine+overrides"
    assert own.description == "Mine. Changed: seed = 1 (was 0)."
    assert describe_changes(Scenario()) == "The paper's section-4 scenario, unchanged."
    assert Scenario().replace("limits.tau_max.1", 40.0).limits.tau_max == (35.0, 40.0, 30.0)


# ------------------------------------------------------------------------------ TOML helpers


def test_set_path_indices_both_ends():
    data = {"a": [1, 2, 3]}
    assert T._set_path(data, ["a", "0"], 9, "a.0") == {"a": [9, 2, 3]}
    assert T._set_path(data, ["a", "2"], 9, "a.2") == {"a": [1, 2, 9]}
    assert T._set_path(data, ["a", "-3"], 9, "a.-3") == {"a": [9, 2, 3]}
    with pytest.raises(ScenarioError, match=r"a\.3: index 3 out of range \(length 3\)"):
        T._set_path(data, ["a", "3"], 9, "a.3")
    with pytest.raises(ScenarioError, match="index -4 out of range"):
        T._set_path(data, ["a", "-4"], 9, "a.-4")
    with pytest.raises(ScenarioError, match="'x' is not an index"):
        T._set_path(data, ["a", "x"], 9, "a.x")
    with pytest.raises(ScenarioError, match="cannot set a field inside"):
        T._set_path({"a": 1}, ["a", "b"], 9, "a.b")
    assert data == {"a": [1, 2, 3]}  # a copy
    assert T._set_path({}, ["s", "k"], 1, "s.k") == {"s": {"k": 1}}
    assert T._set_path({}, ["k"], 1, "k") == {"k": 1}


def test_limit_nesting_at_the_bound():
    def nest(depth):
        x: list = []
        for _ in range(depth - 1):
            x = [x]
        return x

    def depth_of(x):
        d = 0
        while isinstance(x, list):
            d += 1
            x = x[0] if x else None
        return d, x

    kept = T._limit_nesting(nest(F.MAX_NESTING))
    assert depth_of(kept) == (F.MAX_NESTING, None)
    cut = T._limit_nesting(nest(F.MAX_NESTING + 1))
    d, leaf = depth_of(cut)
    assert d == F.MAX_NESTING and isinstance(leaf, T._TooDeep)
    assert "nested more than 32 levels deep" in repr(leaf)
    # tables too, and the input is not changed
    t = {"a": {"b": {"c": 1}}}
    assert T._limit_nesting(t) == t and T._limit_nesting(t) is not t
    assert T._limit_nesting((1, (2,))) == [1, [2]]


def test_deep_data_is_reported_not_recursed():
    p = problems({"friction": {"viscous": nest_list(40)}})
    assert len(p) == 1 and "nested more than 32 levels deep" in p[0]


def nest_list(depth):
    x: list = [1.0]
    for _ in range(depth):
        x = [x]
    return x


def test_robot_paths_relative_to_the_file(tmp_path):
    d = {"robot": {"urdf": "arm.urdf", "mjcf": "/abs/arm.xml"}}
    T._resolve_robot_paths(d, tmp_path)
    assert d["robot"] == {"urdf": str(tmp_path / "arm.urdf"), "mjcf": "/abs/arm.xml"}
    d = {"robot": {"urdf": "arm.urdf"}}
    T._resolve_robot_paths(d, None)
    assert d["robot"]["urdf"] == "arm.urdf"
    d = {"robot": {"urdf": ""}}
    T._resolve_robot_paths(d, tmp_path)
    assert d["robot"]["urdf"] == ""
    T._resolve_robot_paths({"robot": "x"}, tmp_path)  # not a table: left to validation
    T._resolve_robot_paths([], tmp_path)


def test_toml_round_trip_and_parse_errors():
    sc = Scenario().with_overrides(seed=5, sensors__encoder_counts_per_rev=[0, 4096, 8])
    assert Scenario.from_toml(sc.to_toml()) == sc
    assert sc.to_toml().startswith("# tdsmc scenario (written by Scenario.to_toml)\n")
    assert "joint_reference" not in sc.to_toml()  # None left out
    with pytest.raises(ScenarioError, match="invalid TOML"):
        Scenario.from_toml("seed = ", source="f.toml")
    with pytest.raises(ScenarioError, match="nested too deeply to parse"):
        T._parse_toml("a = " + "[" * 100000 + "]" * 100000, None)


def test_cross_field_rules_on_invalid_data_use_defaults_and_skip_failed_fields():
    term = {"amplitude": 1.0, "omega_rad_s": 1.0}
    ps = problems({"disturbance": {"terms": [{"joint": 5, **term}, {"joint": "x", **term}]}})
    assert sorted(p.split(":")[0] for p in ps) == ["disturbance.terms.0.joint",
                                                    "disturbance.terms.1.joint"]  # fmt: skip
    assert any("a joint index in 0..2" in p for p in ps)
    # an absent field is its default: the default RMSE window (2, 20) against a 1 s run
    ps = problems({"seed": -1, "time": {"duration_s": 1.0}})
    assert sorted(p.split(":")[0] for p in ps) == ["metrics.rmse_window_s.1", "seed"]
    # a section given as a model object
    ps = problems({"seed": -1, "time": S.TimeSection(duration_s=1.0)})
    assert sorted(p.split(":")[0] for p in ps) == ["metrics.rmse_window_s.1", "seed"]
    # a failed section: its rules are skipped
    ps = problems({"seed": -1, "time": {"duration_s": -1.0}})
    assert sorted(p.split(":")[0] for p in ps) == ["seed", "time.duration_s"]
    ps = problems({"seed": -1, "time": 5})
    assert sorted(p.split(":")[0] for p in ps) == ["seed", "time"]
    # a per-joint list with a bad item: the length rule still applies to the list
    ps = problems({"friction": {"viscous": [1.0, -1.0]}})
    assert sorted(p.split(":")[0] for p in ps) == ["friction.viscous.1"]
    ps = problems({"seed": -1, "sensors": {"delay_samples": 20001}})
    assert sorted(p.split(":")[0] for p in ps) == ["seed", "sensors.delay_samples"]
    ps = problems({"seed": -1, "disturbance": {"random_std_nm": 1.0, "random_bandwidth_hz": 600.0}})
    assert sorted(p.split(":")[0] for p in ps) == ["disturbance.random_bandwidth_hz", "seed"]


def test_unknown_robot_name_lists_the_bundled_ones_and_what_else_is_installed():
    from tdsmc.robots.loader import BUNDLED, robot_names

    with pytest.raises(ScenarioError) as e:
        S.RobotSection(model="zzzq")
    (msg,) = e.value.problems
    more = len(robot_names()) - len(BUNDLED)
    head = "model: got 'zzzq'; expected one of 'fara_at2', 'panda', 'ur5'"
    if more:
        assert msg == f"{head} or one of the {more} URDFs of example-robot-data"
    else:
        assert msg == f"{head} (pip install 'tdsmc[robots]' adds example-robot-data's)"
    assert "did you mean" not in msg
