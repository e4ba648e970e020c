"""Pinned behaviour of tdsmc.tune (issue 19, item 9): tests that notice wrong code.

The tuning conditions against their documented variants (x 1.5, x 0.85, reversed, exactly),
the objective against a hand computation, the ``[tune]`` table's and the options' bounds on
both sides, the sampler seeds against recorded values, the configuration hash against every
input, the output folder's rules, and the folder lock (issue 19: ``tdsmc tune --out`` takes
the advisory lock ``study run`` takes). Fast: the simulations of a trial are replaced by a
closed-form stand-in (``fake_sims``) where only the bookkeeping around them is under test.
"""

from __future__ import annotations

import csv
import io
import math
import os
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import tdsmc
from _study_texts import tree
from tdsmc import tune as T
from tdsmc.controllers import PAPER_CONTROLLERS, REGISTRY, ControllerError
from tdsmc.scenario.errors import _show
from tdsmc.studies import parse_study
from tdsmc.tune import command as C
from tdsmc.tune import objective as O
from tdsmc.tune import runner as R

SRC = str(Path(tdsmc.__file__).resolve().parents[1])


def tiny_scenario(**ov):
    return tdsmc.Scenario().with_overrides({"time.duration_s": 0.2, "time.substeps": 2,
                                            "metrics.rmse_window_s": [0.1, 0.2], **ov})  # fmt: skip


def fake_result(scenario, ctrl, status="ok", scale=1.0):
    """A result-like object: a tracking error and a torque that depend on the gains (so that
    trials differ), on the scenario's time grid."""
    t = np.arange(0.0, scenario.time.duration_s + 1e-12, scenario.time.sample_time_s)
    k = sum(float(np.sum(v)) for v in ctrl.model_dump().values()
            if isinstance(v, (int, float, tuple)) and not isinstance(v, bool))  # fmt: skip
    amp = 1e-3 * scale * (1.0 + (k % 7.0))
    e = amp * np.stack([np.sin(5 * t + j) for j in range(scenario.n_dof)], axis=1)
    tau = 10.0 * np.stack([np.cos(3 * t + j) + 0.1 * np.sin(400 * t) for j in
                           range(scenario.n_dof)], axis=1)  # fmt: skip
    return SimpleNamespace(t=t, e=e, tau_applied=tau, status=status, message=f"{status} here")


def install_fake_sims(monkeypatch) -> list[int]:
    """simulate_many replaced by :func:`fake_result` (a condition named 'bad' diverges);
    returns the list of batch sizes it is called with."""
    calls: list[int] = []

    def sim_many(jobs, n_workers=None):
        calls.append(len(jobs))
        return [fake_result(sc, c, "diverged" if sc.name == "bad" else "ok") for sc, c in jobs]

    monkeypatch.setattr(tdsmc.sim, "simulate_many", sim_many)
    return calls


@pytest.fixture
def fake_sims(monkeypatch):
    return install_fake_sims(monkeypatch)


# ------------------------------------------------------------------------------ conditions


def test_default_conditions_are_the_documented_variants_exactly():
    sc = tdsmc.Scenario().with_overrides({"seed": 77})
    conds = T.default_conditions(sc)
    assert [c.label for c in conds] == ["as given", "disturbance x 1.5", "nominal model x 0.85",
                                        "initial offset reversed"]  # fmt: skip
    assert conds[0].scenario is sc and conds[0].values == {}
    terms = sc.disturbance.terms
    assert conds[1].values == {f"disturbance.terms.{i}.amplitude": 1.5 * t.amplitude
                               for i, t in enumerate(terms)}  # fmt: skip
    assert [t.amplitude for t in conds[1].scenario.disturbance.terms] == [
        1.5 * t.amplitude for t in terms]  # fmt: skip
    u = sc.uncertainty
    assert conds[2].values == {"uncertainty.inertia_scale": 0.85 * u.inertia_scale,
                               "uncertainty.coriolis_scale": 0.85 * u.coriolis_scale,
                               "uncertainty.gravity_scale": 0.85 * u.gravity_scale}  # fmt: skip
    v = conds[2].scenario.uncertainty
    assert (v.inertia_scale, v.coriolis_scale, v.gravity_scale) == (
        0.85 * u.inertia_scale, 0.85 * u.coriolis_scale, 0.85 * u.gravity_scale)  # fmt: skip
    assert conds[3].values == {"initial.q_offset_rad": [-x for x in sc.initial.q_offset_rad]}
    assert list(conds[3].scenario.initial.q_offset_rad) == [-x for x in sc.initial.q_offset_rad]
    assert all(c.scenario.seed == 77 for c in conds)
    assert conds[1].describe() == {"label": "disturbance x 1.5", "values": conds[1].values,
                                   "seed": 77}  # fmt: skip


def test_default_conditions_without_disturbance_terms_are_three():
    sc = tdsmc.Scenario().with_overrides({"disturbance.terms": []})
    assert [c.label for c in T.default_conditions(sc)] == [
        "as given", "nominal model x 0.85", "initial offset reversed"]  # fmt: skip


STUDY = """\
[study]
controllers = ["ntsmc", "proposed"]
samples = 2
seed = 1

[overrides]
"time.duration_s" = 0.2
"metrics.rmse_window_s" = [0.1, 0.2]
"time.substeps" = 2
{tune}
[[factor]]
path = "uncertainty.inertia_scale"
distribution = "uniform"
low = 0.7
high = 1.0
"""


def test_study_conditions_with_another_seed_are_that_studys_plan():
    from tdsmc.studies import make_plan

    st = parse_study(STUDY.format(tune=""))
    got = T.study_conditions(st)
    plan = make_plan(st)
    assert [c.label for c in got] == ["condition 0", "condition 1"]
    assert [c.scenario.to_toml() for c in got] == [s.to_toml() for s in plan.scenarios]
    assert [c.values for c in got] == [c.values for c in plan.conditions]
    held = T.study_conditions(st, 9, 3)
    other = make_plan(parse_study(STUDY.format(tune="").replace("samples = 2", "samples = 3")
                                  .replace("seed = 1", "seed = 9")))  # fmt: skip
    assert [c.scenario.to_toml() for c in held] == [s.to_toml() for s in other.scenarios]
    only_seed = T.study_conditions(st, seed=9)
    assert len(only_seed) == 2 and only_seed[0].scenario.seed == other.scenarios[0].seed
    only_n = T.study_conditions(st, samples=3)
    assert len(only_n) == 3 and only_n[1].scenario.seed == plan.scenarios[1].seed
    w = T._with_seed(st, 4, 5)
    assert (w.seed, w.samples, w.text, w.base) == (4, 5, st.text, st.base)


# ------------------------------------------------------------------------------- objective


def test_objective_terms_against_a_hand_computation():
    from tdsmc import metrics

    sc = tiny_scenario()
    res = fake_result(sc, tdsmc.NTSMCParams())
    obj = T.Objective(effort_weight_rad=2e-3, chattering_weight_rad=3e-2)
    t = obj.terms(res, sc)
    w = (res.t >= 0.1 - 1e-12) & (res.t <= 0.2 + 1e-12)
    tm = sc.tau_max_array()
    rmse = np.mean(np.sqrt(np.mean(res.e[w] ** 2, axis=0)))
    effort = np.mean(np.sqrt(np.mean(res.tau_applied[w] ** 2, axis=0)) / tm)
    chat = np.mean(metrics.chattering(res.t, res.tau_applied, 0.1, 0.2, 50.0) / tm)
    assert t["rmse_rad"] == pytest.approx(rmse, rel=1e-12)
    assert t["effort"] == pytest.approx(effort, rel=1e-12)
    assert t["chattering"] == pytest.approx(chat, rel=1e-12) and chat > 0
    assert t["value"] == pytest.approx(rmse + 2e-3 * effort + 3e-2 * chat, rel=1e-12)
    d = T.Objective()
    assert (d.effort_weight_rad, d.chattering_weight_rad) == (1e-6, 1e-5)
    assert d.describe() == {"formula": T.FORMULA, "effort_weight_rad": 1e-6,
                            "chattering_weight_rad": 1e-5}  # fmt: skip


def test_evaluate_means_and_the_first_failure(fake_sims):
    sc = tiny_scenario()
    ctrl = tdsmc.NTSMCParams()
    conds = [T.TuneCondition("a", {}, sc), T.TuneCondition("b", {}, sc.with_overrides(
        {"uncertainty.inertia_scale": 0.9}))]  # fmt: skip
    ev = T.evaluate(ctrl, conds)
    assert ev["ok"] and ev["failure"] is None and fake_sims == [2]
    for k in ("value", "rmse_rad", "effort", "chattering"):
        assert ev[k] == pytest.approx(np.mean([p[k] for p in ev["per_condition"]]), rel=1e-15)
    assert [p["label"] for p in ev["per_condition"]] == ["a", "b"]
    bad = sc.with_overrides({"name": "bad"})
    ev = T.evaluate(ctrl, [conds[0], T.TuneCondition("x", {}, bad), T.TuneCondition("y", {}, bad)])
    assert not ev["ok"] and ev["value"] is None and ev["rmse_rad"] is None
    assert ev["failure"] == {"condition": "x", "status": "diverged", "message": "diverged here"}
    assert [p["status"] for p in ev["per_condition"]] == ["ok", "diverged", "diverged"]


def test_evaluate_a_non_finite_metric_is_a_failure(monkeypatch):
    sc = tiny_scenario()

    def sim_many(jobs, n_workers=None):
        out = [fake_result(s, c) for s, c in jobs]
        out[1].e = out[1].e * np.nan
        out[2].e = out[2].e * np.nan
        return out

    monkeypatch.setattr(tdsmc.sim, "simulate_many", sim_many)
    conds = [T.TuneCondition(x, {}, sc) for x in "abc"]
    ev = T.evaluate(tdsmc.NTSMCParams(), conds)
    assert not ev["ok"] and ev["failure"]["condition"] == "b"
    assert ev["failure"]["status"] == "no value"
    assert [p["status"] for p in ev["per_condition"]] == ["ok", "no value", "no value"]


# -------------------------------------------------------------------- parameters of a point


def test_paper_robot_and_torque_scale():
    sc = tdsmc.Scenario()
    assert T._is_paper_robot(sc)
    assert not T._is_paper_robot(tdsmc.Scenario.for_robot("ur5"))
    assert T.torque_scale("proposed", sc) is None  # the spaces are written for this robot
    assert T.tunable_controllers() == [n for n, c in REGISTRY.items()
                                       if c.search_space is not None]  # fmt: skip


def test_torque_scale_on_another_robot_is_the_gain_scale(monkeypatch):
    from tdsmc import gains

    sc = tdsmc.Scenario.for_robot("ur5")
    assert not T._is_paper_robot(sc)
    assert T.torque_scale("ntsmc", sc) is None  # no torque-unit gains
    Ms = np.array([[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]])
    J = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    seen = []
    monkeypatch.setattr(gains, "mass_along_reference",
                        lambda s, true_plant: seen.append((s, true_plant)) or (None, Ms))  # fmt: skip
    monkeypatch.setattr(gains, "choose_j_bar", lambda m: (J, 0.5) if m is Ms else None)
    want = gains.gain_scale(J, sc.tau_max_array())
    np.testing.assert_array_equal(T.torque_scale("proposed", sc), want)
    assert seen == [(sc, False)]  # the nominal model, as the default gains
    monkeypatch.setattr(gains, "choose_j_bar", lambda m: (J, 1.0))
    with pytest.raises(ControllerError, match="no J_bar meets the TDE condition"):
        T.torque_scale("proposed", sc)
    monkeypatch.setattr(gains, "choose_j_bar", lambda m: (J, math.nextafter(1.0, 0.0)))
    np.testing.assert_array_equal(T.torque_scale("proposed", sc), want)


def test_params_builder_scales_the_torque_gains(monkeypatch):
    sc = tdsmc.Scenario()
    start, scale, build = T.params_builder("proposed", sc)
    from tdsmc.sim import controller_for

    assert start == controller_for(sc, "proposed") and scale is None
    space = REGISTRY["proposed"].search_space
    centre = space.centre()
    p = build(centre)
    for k, v in space.fields(centre).items():
        assert getattr(p, k) == v
    fake = np.array([2.0, 3.0, 0.5])
    monkeypatch.setattr(O, "torque_scale", lambda name, scenario: fake)
    _, scale2, build2 = T.params_builder("proposed", sc)
    q = build2(centre)
    for f in ("zeta_bar", "xi_bar", "m7", "m8", "dW_bar"):
        if f in space.fields(centre):
            assert getattr(q, f) == tuple(float(space.fields(centre)[f] * s) for s in fake), f
    assert q.J_bar == start.J_bar  # not tuned


# --------------------------------------------------------------------------- the [tune] table


def _section(body: str, seed=1):
    st = parse_study(STUDY.format(tune="[tune]\n" + body + "\n").replace("seed = 1",
                                                                        f"seed = {seed}"))
    return T.tune_section(st)


@pytest.mark.parametrize("key", ["trials", "holdout_samples"])
@pytest.mark.parametrize("value, ok", [(0, False), (1, True), (True, False), (1.0, False)])
def test_tune_counts_bounds(key, value, ok):
    other = {"holdout_samples": "holdout_seed = 5", "trials": ""}[key]
    sec, probs = _section(f"{key} = {str(value).lower()}\n{other}")
    if ok:
        assert probs == [] and getattr(sec, key) == value
    else:
        assert sec is None and probs == [f"tune.{key}: got {_show(value)}; expected an integer >= 1"]


@pytest.mark.parametrize("key", ["seed", "holdout_seed"])
@pytest.mark.parametrize("value, ok", [(-1, False), (0, True), (2**63 - 1, True)])
def test_tune_seed_bounds(key, value, ok):
    other = {"holdout_seed": "holdout_samples = 2", "seed": ""}[key]
    sec, probs = _section(f"{key} = {value}\n{other}", seed=3)
    if ok:
        assert probs == [] and getattr(sec, key) == value
    else:
        assert probs == [f"tune.{key}: got {value}; expected an integer >= 0 and < 2**63"]


def test_tune_seed_2_63_is_refused():
    st = parse_study(STUDY.format(tune=""))
    st.spec = st.spec.model_copy(update={"tune": {"seed": 2**63}})
    assert T.tune_section(st) == (None, ["tune.seed: got 9223372036854775808; expected an integer "
                                         ">= 0 and < 2**63"])  # fmt: skip


@pytest.mark.parametrize("key", ["effort_weight_rad", "chattering_weight_rad"])
@pytest.mark.parametrize("value, ok", [("0.0", True), ("0", True), ("-5e-324", False),
                                       ("inf", False), ("nan", False), ("true", False),
                                       ("2.5e-6", True)])  # fmt: skip
def test_tune_weight_bounds(key, value, ok):
    sec, probs = _section(f"{key} = {value}")
    if ok:
        assert probs == [] and getattr(sec, key) == float(value)
        assert isinstance(getattr(sec, key), float)
    else:
        assert len(probs) == 1 and probs[0].startswith(f"tune.{key}: got ")
        assert probs[0].endswith("expected a finite number >= 0 (rad)")


def test_tune_table_cross_rules():
    assert _section("holdout_seed = 1\nholdout_samples = 2", seed=1)[1] == [
        "tune.holdout_seed: got 1; expected a seed other than the study's (1), so that the "
        "held-out conditions differ from the tuning conditions"]  # fmt: skip
    assert _section("holdout_seed = 2\nholdout_samples = 2", seed=1)[1] == []
    for body in ("holdout_seed = 2", "holdout_samples = 2"):
        assert _section(body)[1] == ["tune.holdout_seed, tune.holdout_samples: expected both (a "
                                     "held-out evaluation) or neither"]  # fmt: skip
    probs = _section("trails = 3")[1]
    assert len(probs) == 1 and probs[0].startswith("tune.trails: unknown key; expected one of")
    assert "did you mean 'trials'" in probs[0]
    sec, probs = _section("trials = 3\nseed = 4\neffort_weight_rad = 1")
    assert probs == [] and sec == T.TuneSection(trials=3, seed=4, effort_weight_rad=1.0)
    assert T.tune_section(parse_study(STUDY.format(tune=""))) == (None, [])


# ------------------------------------------------------------------------------ the folder


def test_foreign_files_of_a_tuning_folder(tmp_path):
    d = tmp_path / "t"
    d.mkdir()
    for f in (*T.TUNE_FILES, O.TUNE_LOCK, ".best.toml.123.tmp"):
        (d / f).write_text("")
    assert R._foreign(d) == [] and R.tune_dir_problems(d) == []
    (d / "ntsmc").mkdir()
    (d / "ntsmc" / "best.toml").write_text("")
    (d / "ntsmc" / "tune.lock").write_text("")
    assert R._foreign(d) == []
    (d / "ntsmc" / "proposed").mkdir()  # two levels down: not a tuning's
    (d / "ntsmc" / "x.tmp").write_text("")  # a .tmp not starting with a dot
    (d / "notes").mkdir()
    assert R._foreign(d) == ["notes/", "ntsmc/proposed/", "ntsmc/x.tmp"]
    for i in range(3):
        (d / f"f{i}").write_text("")
    msg = R.tune_dir_problems(d)
    assert len(msg) == 1 and "(f0, f1, f2, notes/, ntsmc/proposed/ and 1 more)" in msg[0]
    (d / "f2").unlink()
    msg = R.tune_dir_problems(d)
    assert "(f0, f1, notes/, ntsmc/proposed/, ntsmc/x.tmp)" in msg[0] and "more" not in msg[0]
    assert R.tune_dir_problems(tmp_path / "new" / "x") == []
    (tmp_path / "file").write_text("")
    assert R.tune_dir_problems(tmp_path / "file") != []
    assert R.tune_dir_problems("") != [] and R.tune_dir_problems(None) != []
    os.symlink(tmp_path / "nowhere", tmp_path / "dang")
    assert "does not exist" in R.tune_dir_problems(tmp_path / "dang")[0]


def test_remove_tuning_deletes_only_a_tunings_files(tmp_path):
    d = tmp_path / "t"
    (d / "ntsmc").mkdir(parents=True)
    (d / "gntsmc").mkdir()
    for f in ("optuna.db", "best.toml", "x.tmp", "tune.lock"):
        (d / f).write_text("")
    (d / "ntsmc" / "trials.csv").write_text("")
    (d / "gntsmc" / "tune.json").write_text("")
    (d / "gntsmc" / "notes.txt").write_text("mine")
    (d / "keep.txt").write_text("mine")
    (d / "other").mkdir()
    (d / "other" / "best.toml").write_text("")
    R._remove_tuning(d)
    assert sorted(tree(d)) == ["gntsmc", "gntsmc/notes.txt", "keep.txt", "other",
                               "other/best.toml", "tune.lock"]  # fmt: skip
    R._remove_tuning(tmp_path / "none")  # nothing there: nothing done


# --------------------------------------------------------------------- seeds, trials, hashes


def test_trial_seeds_are_the_recorded_seed_sequence_values():
    assert [R._trial_seed(0, k) for k in range(3)] == [2968811710, 3964924996, 3141116543]
    assert R._trial_seed(5, 7) == 2524741263
    for s, k in ((0, 0), (5, 7), (2**63 - 1, 3)):
        assert R._trial_seed(s, k) == int(np.random.SeedSequence([s, k]).generate_state(1)[0])


def _job(tmp_path, controller="ntsmc", seed=0, trials=2, objective=None, conds=None, source=None):
    sc = tiny_scenario()
    conds = conds or [T.TuneCondition("as given", {}, sc)]
    return R.make_job(controller, conds, trials=trials, out=tmp_path / "t", seed=seed,
                      workers=1, objective=objective or T.Objective(),
                      source=source or {"scenario": "x", "n_conditions": 1})  # fmt: skip


def test_config_hash_covers_every_input_that_makes_the_trials(tmp_path):
    h = _job(tmp_path).config_hash
    assert _job(tmp_path).config_hash == h
    assert _job(tmp_path, trials=9).config_hash == h  # the budget: resume with more trials
    assert _job(tmp_path, source={"scenario": "y", "n_conditions": 1}).config_hash == h
    sc = tiny_scenario()
    others = [
        _job(tmp_path, controller="nftsmc"), _job(tmp_path, seed=1),
        _job(tmp_path, objective=T.Objective(2e-6)),
        _job(tmp_path, objective=T.Objective(chattering_weight_rad=2e-5)),
        _job(tmp_path, conds=[T.TuneCondition("other label", {}, sc)]),
        _job(tmp_path, conds=[T.TuneCondition("as given", {}, sc.with_overrides({"seed": 3}))]),
        _job(tmp_path, conds=[T.TuneCondition("as given", {}, sc.with_overrides(
            {"uncertainty.payload_kg": 0.5}))]),  # fmt: skip
    ]
    hashes = {j.config_hash for j in others}
    assert h not in hashes and len(hashes) == len(others)
    j = _job(tmp_path)
    assert j.config["sampler"]["n_startup_trials"] == T.N_STARTUP_TRIALS == 10
    assert j.config["torque_scale"] is None and j.trials == 2 and j.seed == 0


def test_command_line_shows_tdsmc(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["/x/tdsmc/__main__.py", "tune", "-c", "a b"])
    assert R._command_line() == "tdsmc tune -c 'a b'"
    monkeypatch.setattr(sys, "argv", ["/x/other/__main__.py", "tune"])
    assert R._command_line() == "/x/other/__main__.py tune"
    monkeypatch.setattr(sys, "argv", ["/x/tdsmc/main.py"])
    assert R._command_line() == "/x/tdsmc/main.py"


def test_progress_prints_only_when_enabled(capsys):
    R._progress(False, "hidden")
    R._progress(True, "shown")
    assert capsys.readouterr().err == "shown\n"


# --------------------------------------------------------------------------- the command


def test_plan_option_bounds(tmp_path):
    sc = tiny_scenario()

    def probs(**kw):
        args = {"scenario": sc, "trials": 1, "out": tmp_path / "o", **kw}
        try:
            C.plan("ntsmc", **args)
        except T.TuneError as e:
            return e.problems
        return []

    assert probs() == [] and probs(trials=1, seed=0, workers=1) == []
    assert probs(seed=2**63 - 1) == []
    assert probs(trials=0) == ["--trials: got 0; expected an integer >= 1"]
    assert probs(trials=True) == ["--trials: got True; expected an integer >= 1"]
    assert probs(trials=None) == ["--trials: missing; expected an integer >= 1 (or trials in "
                                  "the study file's [tune] table)"]  # fmt: skip
    assert probs(seed=-1) == ["--seed: got -1; expected an integer >= 0 and < 2**63"]
    assert probs(seed=2**63) == [f"--seed: got {2**63}; expected an integer >= 0 and < 2**63"]
    assert probs(seed=True) == ["--seed: got True; expected an integer >= 0 and < 2**63"]
    assert probs(workers=0) == ["--workers: got 0; expected an integer >= 1"]
    assert probs(workers=True) == ["--workers: got True; expected an integer >= 1"]
    assert not (tmp_path / "o").exists()


def test_plan_names_folders_and_defaults(tmp_path):
    sc = tiny_scenario()
    jobs, st, sec = C.plan("ntsmc", scenario=sc, trials=2, out=tmp_path / "o")
    assert [j.out for j in jobs] == [tmp_path / "o"] and st is None and sec is None
    assert jobs[0].seed == 0 and jobs[0].trials == 2 and len(jobs[0].conditions) == 4
    assert jobs[0].source == {"study": None, "study_hash": None, "scenario": sc.name,
                              "n_conditions": 4}  # fmt: skip
    jobs, _, _ = C.plan("all", scenario=sc, trials=1, out=tmp_path / "o")
    assert [j.out for j in jobs] == [tmp_path / "o" / n for n in PAPER_CONTROLLERS]
    p = tmp_path / "s.toml"
    p.write_text(STUDY.format(tune="[tune]\ntrials = 3\nseed = 8\neffort_weight_rad = 0.5\n"))
    jobs, st, sec = C.plan("all", study=str(p), out=tmp_path / "o2")
    assert [j.controller for j in jobs] == ["ntsmc", "proposed"]
    assert all(j.trials == 3 and j.seed == 8 for j in jobs)
    assert jobs[0].objective == T.Objective(0.5, T.DEFAULT_CHATTERING_WEIGHT_RAD)
    assert jobs[0].source["study_hash"] == st.hash and jobs[0].source["n_conditions"] == 2
    jobs, _, _ = C.plan("ntsmc", study=str(p), trials=1, seed=2, out=tmp_path / "o3")
    assert (jobs[0].trials, jobs[0].seed, jobs[0].out) == (1, 2, tmp_path / "o3")
    with pytest.raises(T.TuneError, match="--scenario, --study: give one of them"):
        C.plan("ntsmc", scenario=sc, study=str(p), trials=1, out=tmp_path / "o4")
    with pytest.raises(T.TuneError, match="did you mean 'ntsmc'"):
        C.plan("ntsmx", scenario=sc, trials=1, out=tmp_path / "o4")


def test_cpu_model_is_text():
    m = C._cpu_model()
    assert isinstance(m, str) and m


# ------------------------------------------------------------------------------ the lock




def test_plan_a_bad_tune_table_is_not_also_a_missing_trials_option(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(STUDY.format(tune="[tune]\ntrials = 0\n"))
    with pytest.raises(T.TuneError) as ei:
        C.plan("ntsmc", study=str(p), out=tmp_path / "o")
    assert ei.value.problems == [f"{p}: tune.trials: got 0; expected an integer >= 1"]
    p.write_text(STUDY.format(tune="[tune]\nseed = 4\n"))
    with pytest.raises(T.TuneError) as ei:
        C.plan("ntsmc", study=str(p), out=tmp_path / "o")
    assert ei.value.problems == ["--trials: missing; expected an integer >= 1 (or trials in the "
                                 "study file's [tune] table)"]  # fmt: skip
    jobs, _, sec = C.plan("ntsmc", study=str(p), trials=2, out=tmp_path / "o")
    assert jobs[0].seed == 4 and sec.seed == 4 and jobs[0].objective == T.Objective()
    p.write_text(STUDY.format(tune="[tune]\ntrials = 2\n"))
    jobs, _, _ = C.plan("ntsmc", study=str(p), out=tmp_path / "o")
    assert jobs[0].seed == 0 and jobs[0].trials == 2
    jobs, _, _ = C.plan("ntsmc", study=str(p), out=tmp_path / "o", objective=T.Objective(1.0, 2.0))
    assert jobs[0].objective == T.Objective(1.0, 2.0)
    bad = tmp_path / "bad.toml"
    bad.write_text(STUDY.format(tune="").replace("seed = 1", "seed = -1"))
    with pytest.raises(T.TuneError) as ei:
        C.plan("ntsmc", study=str(bad), trials=1, out=tmp_path / "o")
    assert any("study.seed" in x for x in ei.value.problems)
    with pytest.raises(T.TuneError) as ei:
        C.plan("ntsmc", scenario="nosuch-scenario", trials=1, out=tmp_path / "o")
    assert ei.value.problems and not (tmp_path / "o").exists()


def test_tune_records_are_frozen():
    import dataclasses

    sc = tiny_scenario()
    for obj, field in ((T.Objective(), "effort_weight_rad"),
                       (T.TuneCondition("a", {}, sc), "label"), (T.TuneSection(), "trials")):  # fmt: skip
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, field, None)


# ------------------------------------------------------------- the runner's pure functions


def _trial(number, state, value=None, **attrs):
    from optuna.trial import TrialState

    return SimpleNamespace(number=number, state=getattr(TrialState, state), value=value,
                           values=None if value is None else [value], user_attrs=attrs,
                           params={"H": 0.1 * (number + 1), "kappa1": 2.0, "kappa2": None,
                                   "zeta1/zeta2": "7/5"})  # fmt: skip


def test_outcomes_of_stored_trials():
    assert R._outcome(_trial(0, "COMPLETE", 1.0)) == "ok"
    assert R._outcome(_trial(0, "RUNNING")) == "running"
    assert R._outcome(_trial(0, "FAIL", outcome="diverged")) == "diverged"
    assert R._outcome(_trial(0, "FAIL", outcome="error")) == "error"
    assert R._outcome(_trial(0, "FAIL")) == "interrupted"
    assert R._outcome(_trial(0, "WAITING", outcome="diverged")) == "interrupted"
    assert R._outcome(_trial(0, "PRUNED", outcome="error")) == "error"


class _FakeStudy:
    def __init__(self, trials):
        self.trials = trials

    def get_trials(self, deepcopy=False, states=None):
        return [t for t in self.trials if states is None or t.state in states]


def test_budget_and_best_by_index():
    ts = [_trial(0, "COMPLETE", 2.0, index=1), _trial(1, "FAIL", index=0, outcome="diverged"),
          _trial(2, "FAIL", index=2), _trial(3, "COMPLETE", 1.0, index=3),
          _trial(4, "COMPLETE", 1.0, index=2), _trial(5, "RUNNING", index=4),
          _trial(6, "COMPLETE", 3.0)]  # fmt: skip
    st = _FakeStudy(ts)
    assert [t.number for t in R._budget(st)] == [1, 0, 4, 3, 6]  # by index (else number)
    assert R._best(st).number == 4  # the lowest value, then the lowest index
    assert R._best(_FakeStudy([ts[1], ts[2]])) is None


def test_trials_csv_rows():
    ts = [_trial(1, "COMPLETE", 0.25, index=1, rmse_rad=0.1, effort=2.0, chattering=0.5,
                 duration_s=1.5),
          _trial(0, "FAIL", index=0, outcome="diverged", failed_condition="c", message="m")]  # fmt: skip
    text = R._trials_csv(ts, REGISTRY["ntsmc"])
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["index", "number", "outcome", "value", "rmse_rad", "effort", "chattering",
                       "H", "kappa1", "kappa2", "zeta1/zeta2", "failed_condition", "message",
                       "duration_s"]  # fmt: skip
    assert rows[1] == ["0", "0", "diverged", "", "", "", "", "0.1", "2.0", "", "7/5", "c", "m", ""]
    assert rows[2] == ["1", "1", "ok", "0.25", "0.1", "2.0", "0.5", repr(0.1 * 2), "2.0", "",
                       "7/5", "", "", "1.5"]  # fmt: skip


def test_source_text_and_distributions():
    assert R._source_text({"study": "s.toml", "n_conditions": 3}) == (
        "the 3 sampled conditions of s.toml")  # fmt: skip
    assert R._source_text({"study": None, "scenario": "paper", "n_conditions": 4}) == (
        "the 4 default conditions of scenario 'paper'")  # fmt: skip
    import optuna

    from tdsmc.controllers.search import Float

    space = REGISTRY["ntsmc"].search_space
    d = R._distributions(space)
    assert list(d) == list(space.names)
    for dim in space.dims:
        if isinstance(dim, Float):
            assert d[dim.name] == optuna.distributions.FloatDistribution(dim.low, dim.high,
                                                                         log=dim.log)  # fmt: skip
        else:
            assert d[dim.name] == optuna.distributions.CategoricalDistribution(list(dim.choices))
    assert any(isinstance(x, Float) and x.log for x in space.dims)
    assert any(not isinstance(x, Float) for x in space.dims)


def test_cpu_model_without_proc_cpuinfo(monkeypatch):
    import builtins
    import platform

    real = builtins.open

    def no_proc(path, *a, **k):
        if str(path) == "/proc/cpuinfo":
            raise OSError("no /proc")
        return real(path, *a, **k)

    monkeypatch.setattr(builtins, "open", no_proc)
    assert C._cpu_model() == (platform.processor() or platform.machine())
