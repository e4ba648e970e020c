"""Every input is checked before any work (issue "Validation before work").

Each test here is a probe that, before the pre-flight (:func:`tdsmc.preflight`), either
passed ``tdsmc check`` and then crashed inside the run, or crashed outright, or was silently
accepted. docs/reliability.md lists them with what happened before and after.
"""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc import Scenario, ScenarioError, load_scenario, simulate, simulate_many
from tdsmc.cli import app

runner = CliRunner()
PAPER = Scenario()


def _file(tmp_path, text, name="probe.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _check(path):
    """``tdsmc check`` on ``path``: (exit code, output)."""
    r = runner.invoke(app, ["check", str(path)])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    return r.exit_code, r.output


# ------------------------------------------------------------------ check rejects what a run would

# (TOML of the probe, the field the message must name, words it must contain)
RUN_PROBES = {
    "offset_outside_workspace": (
        "[reference]\noffset_m = [5, 0, 0.26]\n",
        "reference.offset_m",
        ["leaves the FARA AT2 workspace at t = 0 s", "x = [5, 0, 0.36] m", "reaches"],
    ),
    "amplitude_outside_workspace": (
        "[reference]\namplitude_m = [1e6, 0.1, 0.1]\n",
        "reference.amplitude_m",
        ["leaves the FARA AT2 workspace at t = 0.001 s"],
    ),
    "omega_1e300": (
        "[reference]\nomega_rad_s = [1e300, 1.0, 0.5]\n",
        "reference.omega_rad_s",
        ["too fast", "t = 0.001 s"],
    ),
    "sample_time_too_coarse": (
        "[time]\nsample_time_s = 0.5\n[metrics]\nchattering_cutoff_hz = 0.5\n",
        "time.sample_time_s",
        ["too coarse", "between t = 5.5 s and t = 6 s"],
    ),
    "initial_q_offset_1e300": (
        "[initial]\nq_offset_rad = [1e300, 0, 0]\n",
        "initial.q_offset_rad",
        ["divergence.max_abs_q_rad = 100", "stop at t = 0"],
    ),
    "initial_qd_2e4": (
        "[initial]\nqd_rad_s = [2e4, 0, 0]\n",
        "initial.qd_rad_s",
        ["divergence.max_abs_qd_rad_s = 10000", "stop at t = 0"],
    ),
    "max_abs_q_1e-9": (
        "[divergence]\nmax_abs_q_rad = 1e-9\n",
        "divergence.max_abs_q_rad",
        ["q(0) = q_d(0) + initial.q_offset_rad", "stop at t = 0"],
    ),
    "duration_99999": (
        "[time]\nduration_s = 99999\n",
        "time.duration_s",
        ["GiB", "MAX_RUN_BYTES", "99999001 samples"],
    ),
}


@pytest.mark.parametrize("probe", sorted(RUN_PROBES))
def test_check_rejects_first_what_simulate_rejects(tmp_path, probe):
    text, field, words = RUN_PROBES[probe]
    path = _file(tmp_path, text)
    code, out = _check(path)
    assert code == 2, out
    assert "Traceback" not in out
    line = next(ln for ln in out.splitlines() if field in ln)
    assert line.startswith(f"error: {path}: {field}: got "), line
    for w in words:
        assert w in out, (w, out)
    # simulate raises the same message, before any work
    with pytest.raises(ScenarioError) as info:
        simulate(str(path), "proposed")
    assert str(info.value) in out
    with pytest.raises(ScenarioError) as info2:
        simulate_many([(str(path), "ntsmc")])
    assert str(info.value).replace(f"{path}: ", "") in str(info2.value).replace(f"{path}: ", "")


def test_memory_cap_is_checked_before_allocating():
    # 99999 s at 1 ms: ~45 GiB; refused at once (on main it ran 37 s, then MemoryError)
    sc = PAPER.with_overrides({"time.duration_s": 99999.0})
    with pytest.raises(ScenarioError, match=r"time\.duration_s: got 99999\.0; .* GiB"):
        tdsmc.preflight(sc)
    # the RK4 disturbance table dominates with many substeps: the message names substeps
    with pytest.raises(ScenarioError, match=r"^substeps: got 1000; .*lower substeps"):
        tdsmc.preflight(PAPER, "proposed", "closed-form", 1000, max_bytes=100 << 20)
    with pytest.raises(ScenarioError, match=r"^time\.substeps: got 1000; "):
        tdsmc.preflight(PAPER.replace("time.substeps", 1000), max_bytes=100 << 20)
    # the MuJoCo plant has no table
    pf = tdsmc.preflight(PAPER, "proposed", "mujoco", 1000, max_bytes=100 << 20)
    assert pf.run_bytes < 100 << 20 and pf.substeps == 1000


def test_preflight_reports_what_it_checked():
    pf = tdsmc.preflight("paper", "ctc")
    assert pf.scenario == PAPER and pf.controller.name == "ctc" and pf.substeps == 2
    assert pf.reference.q.shape == (20001, 3)
    assert 1 << 20 < pf.run_bytes < 100 << 20  # a few MiB for the paper's run
    code, out = _check("paper")
    assert code == 0 and "valid (paper, 20001 samples" in out


# ------------------------------------------------------------------------ substeps, plant, names

SHORT = PAPER.with_overrides({"time.duration_s": 0.2, "metrics.rmse_window_s": [0.0, 0.2]})


@pytest.mark.parametrize("bad", [0, -1, 2.5, "3", True, False, 1001, 100000, [3]])
@pytest.mark.parametrize("plant", ["closed-form", "mujoco"])
def test_substeps_override_checked_like_the_field(bad, plant):
    # on main: 0 -> "ok" with a robot that never moves, -1 -> numpy error, MuJoCo 0 ->
    # ZeroDivisionError, 2.5 -> silently 2, '3' -> accepted, 100000 -> MemoryError at 20 s
    with pytest.raises(ScenarioError, match=r"^substeps: got .*; expected an integer in 1\.\.1000"):
        simulate(SHORT, "proposed", plant=plant, substeps=bad)


def test_substeps_override_accepts_integers():
    r = simulate(SHORT, "ctc", substeps=np.int64(3))
    assert r.ok and r.meta["substeps"] == 3
    assert simulate(SHORT, "ctc", substeps=1000).meta["substeps"] == 1000


def test_names_get_did_you_mean():
    with pytest.raises(ScenarioError, match=r"plant: got 'mujoko'.*did you mean 'mujoco'"):
        simulate(SHORT, "ctc", plant="mujoko")
    with pytest.raises(ScenarioError, match=r"controller: got 'propsed'.*did you mean 'proposed'"):
        simulate(SHORT, "propsed")
    with pytest.raises(tdsmc.controllers.ControllerError):  # still a ControllerError too
        simulate(SHORT, "propsed")
    with pytest.raises(ScenarioError, match=r"controller: got 3; expected one of"):
        simulate(SHORT, 3)
    with pytest.raises(ScenarioError, match=r"plant: got \['closed-form'\]"):
        simulate(SHORT, "ctc", plant=["closed-form"])
    with pytest.raises(ScenarioError, match=r"scenario: got 3\.5; expected a shipped name"):
        simulate(3.5, "ctc")
    with pytest.raises(ScenarioError, match=r"unknown scenario 'papr'"):
        simulate("papr", "ctc")


def test_simulate_many_reports_every_job_at_once():
    jobs = [
        (SHORT, "ntmsc"),
        (SHORT, "ctc", "closed-form", 2, 9),
        {"scenario": SHORT, "controler": "ctc"},
        (SHORT, "ctc", "gazebo", 0),
        (SHORT, "ctc"),
    ]
    with pytest.raises(ScenarioError) as info:
        simulate_many(jobs)
    lines = str(info.value).splitlines()
    assert any(
        ln.startswith("jobs[0]: controller: got 'ntmsc'") and "'ntsmc'" in ln for ln in lines
    )
    assert any(ln.startswith("jobs[1]: got ") for ln in lines)
    assert any(ln.startswith("jobs[2]: unknown key") and "'controller'" in ln for ln in lines)
    assert any(ln.startswith("jobs[3]: plant: got 'gazebo'") for ln in lines)
    assert any(ln.startswith("jobs[3]: substeps: got 0") for ln in lines)
    assert not any(ln.startswith("jobs[4]") for ln in lines)
    with pytest.raises(ScenarioError, match="jobs: got str"):
        simulate_many("paper")


# ---------------------------------------------------------------------------------- TOML files


@pytest.mark.parametrize(
    "text",
    [
        "x = " + "[" * 500 + "]" * 500 + "\n",
        "x = " + "{a = " * 500 + "1" + "}" * 500 + "\n",
    ],
    ids=["arrays", "inline_tables"],
)
def test_deeply_nested_toml_is_a_clean_error(tmp_path, text):
    code, out = _check(_file(tmp_path, text))
    assert code == 2 and "nested too deeply" in out and "Traceback" not in out


def test_deep_table_headers_are_cut_not_recursed(tmp_path):
    # table headers parse at any depth; validation must not recurse into them
    text = "[limits." + ".".join(["a"] * 2000) + "]\nb = 1\n[time]\nduration_s = -1\n"
    with pytest.raises(ScenarioError) as info:
        load_scenario(_file(tmp_path, text))
    msg = str(info.value)
    assert "limits.a: unknown key 'a'" in msg and "time.duration_s: got -1" in msg
    assert len(msg) < 2000  # values are shortened in messages
    nest = 1
    for _ in range(40):
        nest = [nest]
    deep = {"time": {"duration_s": nest}}
    with pytest.raises(ScenarioError, match=r"time\.duration_s: got .*nested more than 32"):
        Scenario.from_dict(deep)


def test_every_problem_reported_in_one_pass(tmp_path):
    # on main the wrong-length tau_max was hidden by the field errors
    text = (
        "[time]\nduration_s = -1\n[limits]\ntau_max = [1.0, 2.0]\n"
        "[uncertainty]\ninertia_scale = 0\n[initial]\nqd_rad_s = [0.0]\n"
        "[disturbance]\nterms = [{joint = 7, amplitude = 1.0, omega_rad_s = 1.0}, "
        "{joint = 0, amplitude = 'x', omega_rad_s = 1.0}]\n"
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(_file(tmp_path, text))
    fields = [p.split(":")[0] for p in info.value.problems]
    assert fields == [
        "time.duration_s",
        "disturbance.terms.1.amplitude",
        "uncertainty.inertia_scale",
        "limits.tau_max",
        "initial.qd_rad_s",
        "disturbance.terms.0.joint",
    ], info.value.problems
    # the constructor too
    with pytest.raises(ScenarioError) as info:
        Scenario(seed=-1, limits={"tau_max": [1.0]})
    assert [p.split(":")[0] for p in info.value.problems] == ["seed", "limits.tau_max"]


def test_bad_files_are_clean_errors(tmp_path):
    (tmp_path / "bin.toml").write_bytes(bytes(range(256)))
    (tmp_path / "latin1.toml").write_bytes("name = 'caf\xe9'\n".encode("latin-1"))
    with open(tmp_path / "huge.toml", "wb") as f:
        f.truncate(200 << 20)  # sparse
    (tmp_path / "dir.toml").mkdir()
    cases = {
        "bin.toml": "not UTF-8",
        "latin1.toml": "not UTF-8 (byte offset 11)",
        "huge.toml": "at most 1048576 bytes",
        "dir.toml": "is a directory",
        "missing.toml": "no such file",
    }
    for name, words in cases.items():
        code, out = _check(tmp_path / name)
        assert code == 2 and words in out and "Traceback" not in out, (name, out)
    if os.path.exists("/dev/zero"):
        with pytest.raises(ScenarioError, match="not a regular file"):
            load_scenario("/dev/zero")


# ---------------------------------------------------------------------- a partial file's identity


def test_partial_file_has_its_own_identity(tmp_path):
    path = _file(
        tmp_path, "[time]\nsample_time_s = 0.002\n[uncertainty]\ninertia_scale = 0.7\n", "ts.toml"
    )
    sc = load_scenario(path)
    assert sc.name == "ts"
    assert sc.description.startswith("The paper's section-4 scenario with these changes")
    assert "time.sample_time_s = 0.002 (was 0.001)" in sc.description
    assert "uncertainty.inertia_scale = 0.7 (was 0.85)" in sc.description
    assert "0.85-scaled" not in sc.description
    code, out = _check(path)
    assert code == 0 and "valid (ts, 10001 samples" in out
    # given name and description are kept
    named = load_scenario(_file(tmp_path, 'name = "mine"\ndescription = "d"\nseed = 3\n', "x.toml"))
    assert (named.name, named.description) == ("mine", "d")
    # the shipped paper stays the paper
    assert load_scenario("paper") == PAPER and PAPER.name == "paper"


@pytest.mark.parametrize("text", ["", "# only a comment\n\n"])
def test_empty_file_is_rejected(tmp_path, text):
    code, out = _check(_file(tmp_path, text))
    assert code == 2 and "sets no field" in out and "'paper'" in out


def test_overrides_change_the_identity():
    s = PAPER.replace("time.sample_time_s", 0.002)
    assert s.name == "paper+overrides"
    assert "time.sample_time_s = 0.002 (was 0.001)" in s.description
    s2 = s.replace("uncertainty.inertia_scale", 0.7)
    assert s2.name == "paper+overrides" and "inertia_scale = 0.7" in s2.description
    assert "sample_time_s = 0.002" in s2.description
    # back to the paper's values: the paper again; explicit name/description are kept
    assert (
        s2.with_overrides({"time.sample_time_s": 0.001, "uncertainty.inertia_scale": 0.85}) == PAPER
    )
    t = PAPER.with_overrides(seed=4, name="seed4")
    assert t.name == "seed4" and "seed = 4" in t.description
    # partial data is not the paper either; empty or paper-valued data is the paper
    d = Scenario.from_dict({"time": {"sample_time_s": 0.002}})
    assert d.name == "paper+overrides" and "sample_time_s = 0.002" in d.description
    assert Scenario.from_dict({}) == PAPER and Scenario.from_dict({"seed": 0}) == PAPER
    # a custom scenario keeps its description and appends the changes
    c = PAPER.with_overrides(name="c", description="Mine.").replace("seed", 5)
    assert c.name == "c+overrides" and c.description == "Mine. Changed: seed = 5 (was 0)."


# --------------------------------------------------------------- metrics of a run that stopped


def _strict_json(m):
    return json.loads(json.dumps(m, allow_nan=False))


def test_metrics_of_a_run_stopped_at_sample_0():
    r = simulate(SHORT, "ctc")
    empty = dataclasses.replace(
        r,
        **{
            k: getattr(r, k)[:0]
            for k in ("t", "q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau_cmd", "tau_applied")
        },  # fmt: skip
        internals={},
        status="diverged",
        t_stop=0.0,
        message="diverged at t = 0 s",
    )
    m = _strict_json(empty.metrics())  # on main: IndexError in convergence_time
    for k in ("rmse", "max_abs_error", "convergence_time_s", "chattering",
              "total_variation_rate", "saturation_share"):  # fmt: skip
        assert m[k] == [None, None, None], k
        assert "stopped (diverged) at t = 0 s" in m["notes"][k]
    assert m["energy"] == [0.0, 0.0, 0.0]


def test_metrics_of_a_run_stopped_before_the_window():
    sc = PAPER.with_overrides(
        {
            "time.duration_s": 3.0,
            "metrics.rmse_window_s": [2.0, 3.0],
            "divergence.max_abs_qd_rad_s": 0.3,
        }  # fmt: skip
    )
    r = simulate(sc, "proposed")
    assert r.status == "diverged" and r.t_stop < 2.0
    m = _strict_json(r.metrics())
    assert m["rmse"] == [None, None, None]
    assert (
        m["notes"]["rmse"]
        == f"the run stopped (diverged) at t = {r.t_stop:g} s, before the RMSE window 2-3 s"
    )
    assert all(v is not None for v in m["energy"])


def test_metrics_of_a_complete_run_are_strict_json_with_notes():
    m = _strict_json(simulate(SHORT, "proposed").metrics())
    assert all(isinstance(v, float) for v in m["rmse"])
    assert m["convergence_time_s"] == [None, None, None]  # 0.2 s is too short to converge
    assert "does not stay below 0.001 rad" in m["notes"]["convergence_time_s"]
    assert set(m["notes"]) == {"convergence_time_s"}


def test_reproduce_checks_before_any_work(tmp_path):
    from tdsmc.report import reproduce

    out = tmp_path / "rep"
    with pytest.raises(ScenarioError, match=r"initial\.q_offset_rad: got \[1e\+300"):
        reproduce(PAPER.replace("initial.q_offset_rad", [1e300, 0, 0]), out, plants=("closed-form",),
                  progress=False, workers=1)  # fmt: skip
    assert not out.exists()


def test_problems_are_one_line_whatever_the_key(tmp_path):
    # found by tests/test_fuzz_scenario.py: a key holding a newline split a problem in two
    path = _file(tmp_path, '"\\n" = 0\n[time]\n"a b" = 1\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert len(info.value.problems) == 2
    assert len(str(info.value).splitlines()) == 2
    assert all("\n" not in p for p in info.value.problems)
    assert "time.'a b': unknown key 'a b'" in str(info.value)
