"""Scenario schema: defaults = the paper (section 4 / docs/model.md), TOML I/O, error messages."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tdsmc.scenario import (
    DEFAULT_SUBSTEPS,
    Scenario,
    ScenarioError,
    TimeSection,
    available_scenarios,
    load_scenario,
    scenario_dir,
)

PAPER = Scenario()


# ---------------------------------------------------------------------------- paper defaults


def test_time_defaults_match_paper():
    # section 4: "The sampling time for the simulations was set to 10^{-3} s"; 20 s runs
    assert PAPER.time.duration_s == 20.0
    assert PAPER.time.sample_time_s == 1e-3
    assert PAPER.time.substeps == DEFAULT_SUBSTEPS
    assert PAPER.n_steps == 20001
    t = PAPER.time_grid()
    assert t.shape == (20001,) and t.dtype == np.float64
    assert t[0] == 0.0 and t[-1] == pytest.approx(20.0, abs=1e-12)
    assert np.allclose(np.diff(t), 1e-3, rtol=0, atol=1e-14)


def test_top_level_and_robot_defaults():
    assert PAPER.name == "paper"
    assert PAPER.seed == 0
    assert "section 4" in PAPER.description.lower()
    assert PAPER.robot.model == "fara_at2"
    assert PAPER.robot.elbow == -1  # docs/model.md: branch continuous with q_d(0)
    assert PAPER.n_dof == 3
    robot = PAPER.robot_model()
    assert type(robot).__name__ == "FaraAT2" and robot.elbow == -1


def test_reference_defaults_match_paper():
    # X_d = 0.43 + 0.02 sin t, Y_d = 0.1 sin t, Z_d = 0.260 + 0.1 cos 0.5t
    r = PAPER.reference
    assert r.offset_m == (0.43, 0.0, 0.26)
    assert r.amplitude_m == (0.02, 0.1, 0.1)
    assert r.omega_rad_s == (1.0, 1.0, 0.5)
    assert r.phase_rad == (0.0, 0.0, math.pi / 2)
    for t in (0.0, 0.7, 3.1, 19.9):
        x = [o + a * math.sin(w * t + p) for o, a, w, p in zip(*r.model_dump().values())]
        assert x == pytest.approx(
            [0.43 + 0.02 * math.sin(t), 0.1 * math.sin(t), 0.26 + 0.1 * math.cos(0.5 * t)],
            abs=1e-15,
        )


def test_friction_defaults_match_paper():
    # tau_F = 2 qd + 0.01 sign(qd) per joint
    viscous, coulomb = PAPER.friction_arrays()
    assert viscous.dtype == coulomb.dtype == np.float64
    assert viscous.tolist() == [2.0, 2.0, 2.0]
    assert coulomb.tolist() == [0.01, 0.01, 0.01]


def _paper_tau_d(t):
    s = math.sin
    return [
        -2 * s(0.5 * t) - 2 * s(t),
        2 * s(0.5 * t) + 1.5 * s(0.75 * t),
        -1.5 * s(0.5 * t) - 0.8 * s(0.25 * t),
    ]


def test_disturbance_defaults_match_paper():
    joint, amp, omega, phase = PAPER.disturbance_arrays()
    assert joint.dtype == np.int64
    assert amp.dtype == omega.dtype == phase.dtype == np.float64
    assert joint.shape == amp.shape == omega.shape == phase.shape == (6,)
    for t in np.linspace(0.0, 20.0, 41):
        tau_d = np.zeros(3)
        np.add.at(tau_d, joint, amp * np.sin(omega * t + phase))
        assert tau_d == pytest.approx(_paper_tau_d(t), abs=1e-14)
        assert PAPER.disturbance_at(t) == pytest.approx(_paper_tau_d(t), abs=1e-14)


def test_disturbance_arrays_feed_the_compiled_plant():
    from tdsmc.plant import disturbance, friction

    joint, amp, omega, phase = PAPER.disturbance_arrays()
    for t in (0.0, 1.3, 17.2):
        assert disturbance(t, 3, joint, amp, omega, phase) == pytest.approx(
            _paper_tau_d(t), abs=1e-14
        )
    viscous, coulomb = PAPER.friction_arrays()
    qd = np.array([0.5, -0.25, 0.0])
    assert friction(qd, viscous, coulomb).tolist() == [1.01, -0.51, 0.0]
    # an empty disturbance still gives well-typed arrays
    empty = PAPER.replace("disturbance.terms", []).disturbance_arrays()
    assert [a.dtype for a in empty] == [np.int64, np.float64, np.float64, np.float64]
    assert disturbance(1.0, 3, *empty).tolist() == [0.0, 0.0, 0.0]


def test_uncertainty_limits_initial_metrics_divergence_defaults():
    # J0 = 0.85 J, V0 = 0.85 V, tau_G0 = 0.85 tau_G
    u = PAPER.uncertainty
    assert (u.inertia_scale, u.coriolis_scale, u.gravity_scale) == (0.85, 0.85, 0.85)
    # tau_min = [-35, -55, -30], tau_max = [35, 55, 30] N.m
    assert PAPER.tau_max_array().tolist() == [35.0, 55.0, 30.0]
    assert PAPER.tau_min_array().tolist() == [-35.0, -55.0, -30.0]
    assert PAPER.tau_max_array().dtype == np.float64
    # docs/model.md: q(0) = q_d(0) + [0.15, -0.08, 0.10], qd(0) = 0
    assert PAPER.initial.q_offset_rad == (0.15, -0.08, 0.10)
    assert PAPER.initial.qd_rad_s == (0.0, 0.0, 0.0)
    # RMSE "from 2 to 20 s"
    assert PAPER.metrics.rmse_window_s == (2.0, 20.0)
    assert PAPER.metrics.convergence_tol_rad == 1e-3
    assert PAPER.metrics.chattering_cutoff_hz == 50.0
    assert PAPER.divergence.max_abs_q_rad == 100.0
    assert PAPER.divergence.max_abs_qd_rad_s == 1e4


# ------------------------------------------------------------------------ files and TOML I/O


def test_paper_toml_equals_defaults():
    assert "paper" in available_scenarios()
    assert (scenario_dir() / "paper.toml").is_file()
    assert load_scenario("paper") == Scenario()
    assert load_scenario(scenario_dir() / "paper.toml") == Scenario()
    assert load_scenario(str(scenario_dir() / "paper.toml")) == Scenario()


def test_paper_toml_writes_every_field():
    import tomllib

    data = tomllib.loads((scenario_dir() / "paper.toml").read_text())

    def keys(d, prefix=""):
        out = set()
        for k, v in d.items():
            out.add(prefix + k)
            if isinstance(v, dict):
                out |= keys(v, prefix + k + ".")
        return out

    assert keys(data) == keys(PAPER.to_dict())
    assert len(data["disturbance"]["terms"]) == 6
    assert all(
        set(t) == {"joint", "amplitude", "omega_rad_s", "phase_rad"}
        for t in data["disturbance"]["terms"]
    )


def test_toml_round_trip_defaults(tmp_path):
    text = PAPER.to_toml()
    assert Scenario.from_toml(text) == PAPER
    p = tmp_path / "copy.toml"
    p.write_text(text)
    assert load_scenario(p) == PAPER


def test_toml_round_trip_modified():
    s = PAPER.with_overrides(
        {
            "name": 'odd "name" \\ with\ttabs\nand lines \u00e9\x7f',
            "seed": 2**63 - 1,
            "time.substeps": 7,
            "robot.elbow": 1,
            "reference.phase_rad": [0.1, -0.0, 1e-300],
            "disturbance.terms": [],
            "limits.tau_max": [1e-5, 1e9, 3],  # 1e9 N·m: the largest drawable limit
        }
    )
    assert Scenario.from_toml(s.to_toml()) == s
    assert "terms = []" in s.to_toml()


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
nonneg = st.floats(min_value=0.0, max_value=1e300, allow_nan=False)
pos = st.floats(min_value=1e-300, max_value=1e300, allow_nan=False)
text = st.text(st.characters(exclude_categories=("Cs",)), max_size=30)


@settings(max_examples=60, deadline=None)
@given(
    name=text.filter(bool),
    desc=text,
    seed=st.integers(0, 2**63 - 1),
    offset=st.lists(finite, min_size=3, max_size=3),
    viscous=st.lists(nonneg, min_size=3, max_size=3),
    tau_max=st.lists(pos.filter(lambda x: x <= 1e9), min_size=3, max_size=3),
    terms=st.lists(
        st.fixed_dictionaries(
            {
                "joint": st.integers(0, 2),
                "amplitude": finite,
                "omega_rad_s": nonneg,
                "phase_rad": finite,
            }
        ),
        max_size=4,
    ),
    scale=st.floats(min_value=1e-6, max_value=10.0),
)
def test_toml_round_trip_random(name, desc, seed, offset, viscous, tau_max, terms, scale):
    s = PAPER.with_overrides(
        {
            "name": name,
            "description": desc,
            "seed": seed,
            "reference.offset_m": offset,
            "friction.viscous": viscous,
            "limits.tau_max": tau_max,
            "disturbance.terms": terms,
            "uncertainty.gravity_scale": scale,
        }
    )
    assert Scenario.from_toml(s.to_toml()) == s


# ------------------------------------------------------------------------- overrides, typing


def test_replace_and_overrides():
    s = PAPER.replace("time.substeps", 4)
    assert s.time.substeps == 4 and PAPER.time.substeps == DEFAULT_SUBSTEPS
    assert s.replace("time.substeps", DEFAULT_SUBSTEPS) == PAPER
    s = PAPER.with_overrides(time__duration_s=10, metrics__rmse_window_s=[1, 10], seed=3)
    assert s.time.duration_s == 10.0 and isinstance(s.time.duration_s, float)
    assert s.n_steps == 10001 and s.seed == 3
    assert PAPER.replace("limits.tau_max.1", 60).limits.tau_max == (35.0, 60.0, 30.0)
    assert PAPER.replace("disturbance.terms.0.amplitude", 5).disturbance.terms[0].amplitude == 5.0
    with pytest.raises(ScenarioError, match=r"limits\.tau_max\.7: index 7 out of range"):
        PAPER.replace("limits.tau_max.7", 1.0)
    with pytest.raises(ScenarioError, match=r"time\.substepz: unknown key 'substepz'"):
        PAPER.replace("time.substepz", 1)


def test_frozen_and_hashable():
    with pytest.raises(Exception):
        PAPER.time.substeps = 3  # type: ignore[misc]
    assert hash(PAPER) == hash(Scenario())
    assert PAPER == Scenario.from_dict(PAPER.to_dict())


def test_ints_accepted_where_floats_go():
    s = Scenario.from_dict(
        {
            "time": {"duration_s": 10, "sample_time_s": 1},
            "metrics": {"rmse_window_s": [0, 10], "chattering_cutoff_hz": 0.25},
        }
    )
    assert isinstance(s.time.duration_s, float) and s.time.duration_s == 10.0
    assert s.n_steps == 11


def test_direct_construction_raises_scenario_error():
    with pytest.raises(ScenarioError, match=r"^duration_s: got -1; expected a number > 0$"):
        TimeSection(duration_s=-1)
    with pytest.raises(ScenarioError, match=r"^seed: got -1; expected an integer >= 0"):
        Scenario(seed=-1)
    assert isinstance(ScenarioError(["x"]), ValueError)


# --------------------------------------------------------------------------------- bad input


BAD = [
    # unknown keys, top level and nested (message lists the allowed keys)
    (
        {"substeps": 3},
        "substeps: unknown key 'substeps' (allowed: name, description, seed, time, robot,",
    ),
    (
        {"time": {"substepz": 3}},
        "time.substepz: unknown key 'substepz' (allowed: duration_s, sample_time_s, substeps)",
    ),
    (
        {"disturbance": {"terms": [{"joint": 0, "amplitude": 1, "omega_rad_s": 1, "freq": 2}]}},
        "disturbance.terms.0.freq: unknown key 'freq' (allowed: joint, amplitude, omega_rad_s, phase_rad)",
    ),
    # wrong types
    ({"time": {"duration_s": "20"}}, "time.duration_s: got '20'; expected a number > 0"),
    ({"time": {"substeps": 2.0}}, "time.substeps: got 2.0; expected an integer in 1..1000"),
    ({"seed": True}, "seed: got True; expected an integer >= 0"),
    (
        {"friction": {"viscous": [2, True, 2]}},
        "friction.viscous.1: got True; expected a number >= 0",
    ),
    (
        {"friction": {"coulomb": "0.01"}},
        "friction.coulomb: got '0.01'; expected a list of numbers >= 0",
    ),
    ({"name": 3}, "name: got 3; expected a non-empty string"),
    ({"time": 5}, "time: got 5; expected a table with keys duration_s, sample_time_s, substeps"),
    (
        {"robot": {"model": "ur6"}},
        "robot.model: got 'ur6'; expected one of 'fara_at2', 'panda', 'ur5'",
    ),
    ({"robot": {"elbow": 0}}, "robot.elbow: got 0; expected -1 or 1"),
    (
        {"disturbance": {"terms": [3]}},
        "disturbance.terms.0: got 3; expected a table with keys joint, amplitude, omega_rad_s, phase_rad",
    ),
    (
        {"disturbance": {"terms": [{"joint": 0, "amplitude": 1}]}},
        "disturbance.terms.0.omega_rad_s: missing required key; expected a number >= 0",
    ),
    # out of range
    (
        {"limits": {"tau_max": [35.0, -55.0, 30.0]}},
        "limits.tau_max.1: got -55.0; expected a number > 0",
    ),
    ({"time": {"substeps": 0}}, "time.substeps: got 0; expected an integer in 1..1000"),
    ({"time": {"sample_time_s": 0}}, "time.sample_time_s: got 0; expected a number > 0"),
    (
        {"time": {"sample_time_s": 30}},
        "time.sample_time_s: got 30.0; expected a number <= time.duration_s (20.0)",
    ),
    (
        {"uncertainty": {"inertia_scale": 11}},
        "uncertainty.inertia_scale: got 11; expected a number > 0 and <= 10",
    ),
    (
        {"reference": {"omega_rad_s": [1, -1, 0.5]}},
        "reference.omega_rad_s.1: got -1; expected a number >= 0",
    ),
    (
        {"metrics": {"rmse_window_s": [5.0, 2.0]}},
        "metrics.rmse_window_s: got [5.0, 2.0]; expected [start, end] with 0 <= start < end",
    ),
    (
        {"metrics": {"chattering_cutoff_hz": 500}},
        "metrics.chattering_cutoff_hz: got 500.0; expected a number < the Nyquist frequency 0.5 / time.sample_time_s = 500 Hz",
    ),
    (
        {"disturbance": {"terms": [{"joint": -1, "amplitude": 1, "omega_rad_s": 1}]}},
        "disturbance.terms.0.joint: got -1; expected an integer >= 0",
    ),
    # non-finite
    (
        {"friction": {"viscous": [math.nan, 2, 2]}},
        "friction.viscous.0: got nan; expected a finite number",
    ),
    (
        {"limits": {"tau_max": [math.inf, 55, 30]}},
        "limits.tau_max.0: got inf; expected a finite number",
    ),
    (
        {"reference": {"offset_m": [0.43, -math.inf, 0.26]}},
        "reference.offset_m.1: got -inf; expected a finite number",
    ),
    ({"time": {"duration_s": math.nan}}, "time.duration_s: got nan; expected a finite number"),
    # wrong vector length (fixed-length Cartesian vectors and per-joint vectors)
    (
        {"reference": {"offset_m": [0.43, 0.0]}},
        "reference.offset_m: got [0.43, 0.0]; expected a list of 3 finite numbers (X, Y, Z)",
    ),
    (
        {"limits": {"tau_max": [35.0, 55.0]}},
        "limits.tau_max: got [35.0, 55.0]; expected a list of 3 numbers (one per joint of fara_at2)",
    ),
    (
        {"initial": {"qd_rad_s": [0.0, 0.0, 0.0, 0.0]}},
        "initial.qd_rad_s: got [0.0, 0.0, 0.0, 0.0]; expected a list of 3 numbers (one per joint of fara_at2)",
    ),
    (
        {"metrics": {"rmse_window_s": [2.0]}},
        "metrics.rmse_window_s: got [2.0]; expected a list of 2 numbers >= 0 (start, end)",
    ),
    # window outside duration, sample time not dividing the duration
    (
        {"metrics": {"rmse_window_s": [2.0, 25.0]}},
        "metrics.rmse_window_s.1: got 25.0; expected a number <= time.duration_s (20.0)",
    ),
    (
        {"time": {"duration_s": 10.0}},
        "metrics.rmse_window_s.1: got 20.0; expected a number <= time.duration_s (10.0)",
    ),
    (
        {"time": {"sample_time_s": 0.0015}},
        "time.sample_time_s: got 0.0015; expected a sample time dividing time.duration_s (20.0) into a whole number of steps",
    ),
    # disturbance joint out of range for the robot
    (
        {"disturbance": {"terms": [{"joint": 3, "amplitude": 1.0, "omega_rad_s": 1.0}]}},
        "disturbance.terms.0.joint: got 3; expected a joint index in 0..2 (fara_at2 has 3 joints)",
    ),
    # not a table at all
    (5, "<scenario>: got 5; expected a table with keys name, description"),
]


@pytest.mark.parametrize(("data", "expected"), BAD, ids=[b[1].split(":")[0] for b in BAD])
def test_bad_input_rejected_with_clear_message(data, expected):
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(data)
    assert isinstance(info.value, ValueError)
    assert any(line.startswith(expected) for line in str(info.value).splitlines()), str(info.value)


def test_every_problem_is_listed():
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(
            {
                "time": {"substeps": 0, "foo": 1},
                "limits": {"tau_max": [1, -2, math.nan]},
                "seed": "x",
            }
        )
    lines = str(info.value).splitlines()
    assert len(lines) == len(info.value.problems) == 5
    assert {ln.split(":")[0] for ln in lines} == {
        "time.substeps", "time.foo", "limits.tau_max.1", "limits.tau_max.2", "seed",
    }  # fmt: skip


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def test_file_errors_are_prefixed_with_the_source(tmp_path):
    p = _write(tmp_path, "[limits]\ntau_max = [35.0, -55.0, 30.0]\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert str(info.value) == (f"{p}: limits.tau_max.1: got -55.0; expected a number > 0 and "
                               "<= 1000000000")
    assert info.value.source == str(p)


def test_bad_toml_syntax_names_file_and_line(tmp_path):
    p = _write(tmp_path, "[time]\nduration_s = 20.0\nsample_time_s = = 0.001\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: invalid TOML:") and "line 3" in msg


def test_non_utf8_file(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(p)


def test_missing_file_and_unknown_name(tmp_path):
    p = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError, match=r"nope\.toml: no such file"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match=r"unknown scenario 'papr' \(shipped: .*paper"):
        load_scenario("papr")


def test_partial_file_fills_paper_defaults(tmp_path):
    p = _write(
        tmp_path, 'name = "short"\n[time]\nduration_s = 5\n[metrics]\nrmse_window_s = [1, 5]\n'
    )
    s = load_scenario(p)
    assert s.name == "short" and s.n_steps == 5001
    assert (
        s.replace("name", "paper").with_overrides(
            {"time.duration_s": 20.0, "metrics.rmse_window_s": [2.0, 20.0]}
        )
        == PAPER
    )
