"""Pinned behaviour of the studies package (issue 19, item 9): tests that notice wrong code.

Each test checks one documented behaviour against an independent construction: sampled
factor values against their distribution (Kolmogorov-Smirnov in the right space), the study
hash against every input, the run-count bound against hand counts, the seed streams against
recorded values and numpy's ``SeedSequence`` directly, validator boundaries on both sides
(the bound itself, and one step past it). Fast: tiny scenarios (0.2 s), no slow marks.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
from scipy import stats

from _study_texts import BAD_DT, FACTORS4, factor, problems_of, tiny
from tdsmc.scenario import MAX_NESTING
from tdsmc.studies import StudyError, load_study, make_plan, parse_study
from tdsmc.studies import plan as plan_mod
from tdsmc.studies import spec as spec_mod
from tdsmc.studies.plan import condition_scenario, condition_seed, conditions, run_id, run_values
from tdsmc.studies.spec import MAX_RUNS, apply_controller_fields, controller_path, split_values

# ------------------------------------------------------------------------- sampled factors


def _draws(distribution_lines: str, n: int, seed: int = 3) -> np.ndarray:
    text = tiny(samples=n, seed=seed, extra=distribution_lines)
    st = parse_study(text)
    return np.array([c.values[st.factor_paths[0]] for c in conditions(st)])


def test_loguniform_factor_is_uniform_in_log_space_not_in_value():
    v = _draws(factor("disturbance.terms.0.amplitude", distribution="loguniform", low=0.01,
                      high=100.0), 600)  # fmt: skip
    assert v.min() >= 0.01 and v.max() <= 100.0
    lo, hi = math.log(0.01), math.log(100.0)
    ks_log = stats.kstest(np.log(v), stats.uniform(lo, hi - lo).cdf)
    ks_lin = stats.kstest(v, stats.uniform(0.01, 100.0 - 0.01).cdf)
    assert ks_log.pvalue > 1e-3, ks_log
    assert ks_lin.pvalue < 1e-12, ks_lin  # drawn uniformly in value, it would pass this
    # a quarter of the log range below 0.1, half below 1 (the geometric mean)
    assert abs(np.mean(v < 0.1) - 0.25) < 0.07 and abs(np.mean(v < 1.0) - 0.5) < 0.07


def test_uniform_factor_is_uniform_in_value():
    v = _draws(factor("disturbance.terms.0.amplitude", distribution="uniform", low=0.5,
                      high=4.5), 600)  # fmt: skip
    assert v.min() >= 0.5 and v.max() <= 4.5
    assert stats.kstest(v, stats.uniform(0.5, 4.0).cdf).pvalue > 1e-3
    assert abs(np.mean(v) - 2.5) < 0.2


def test_normal_factor_has_its_mean_and_std():
    v = _draws(factor("uncertainty.inertia_scale", distribution="normal", mean=1.0, std=0.02),
               600)  # fmt: skip
    assert stats.kstest(v, stats.norm(1.0, 0.02).cdf).pvalue > 1e-3
    assert abs(np.mean(v) - 1.0) < 0.005 and abs(np.std(v) / 0.02 - 1.0) < 0.15


def test_choice_factor_draws_every_value_equally_often():
    v = _draws(factor("uncertainty.inertia_scale", distribution="choice",
                      values=[0.7, 0.85, 1.0]), 600)  # fmt: skip
    counts = [int(np.sum(v == x)) for x in (0.7, 0.85, 1.0)]
    assert sum(counts) == 600
    assert stats.chisquare(counts).pvalue > 1e-3, counts


# ------------------------------------------------------------------------------ seed streams


def test_condition_seeds_are_the_recorded_seed_sequence_values():
    assert [condition_seed(1, i) for i in range(3)] == [
        3717377837946358015, 38901565946305238, 7764949442709860949]  # fmt: skip
    assert condition_seed(0, 0) == 7896617691693857887
    assert condition_seed(7, 5) == 4346648539189822640
    for s, i in ((1, 0), (7, 5), (2**63 - 1, 12)):  # an independent construction
        state = np.random.SeedSequence([s, i]).generate_state(1, dtype=np.uint64)[0]
        assert condition_seed(s, i) == int(state) >> 1 < 2**63


def test_factor_values_are_the_recorded_stream_in_file_order():
    st = parse_study(tiny(samples=3, seed=1, extra=FACTORS4))
    got = conditions(st)
    assert [c.index for c in got] == [0, 1, 2]
    assert [c.seed for c in got] == [condition_seed(1, i) for i in range(3)]
    recorded = [
        (1.540418508339583, 0.7523006564119287, 0.9803423808146559, 0.9),
        (0.17199767525659174, 0.8975849988318634, 0.9422957710107791, 1.0),
        (1.032425659353978, 0.7694184154016408, 1.0258199573935125, 0.9),
    ]
    for c, rec in zip(got, recorded, strict=True):
        assert list(c.values) == st.factor_paths
        assert tuple(c.values.values()) == rec
    # independently: the first spawned child of SeedSequence([seed, i]), factor by factor
    for c in got:
        rng = np.random.default_rng(np.random.SeedSequence([1, c.index]).spawn(1)[0])
        want = (math.exp(rng.uniform(math.log(0.1), math.log(5.0))), rng.uniform(0.7, 1.0),
                rng.normal(1.0, 0.05), [0.8, 0.9, 1.0][int(rng.integers(3))])  # fmt: skip
        assert tuple(c.values.values()) == want


def test_runs_are_paired_condition_major_with_the_condition_seed():
    st = parse_study(tiny(samples=3, seed=4, extra=factor(
        "uncertainty.inertia_scale", distribution="uniform", low=0.7, high=1.0)))  # fmt: skip
    p = make_plan(st)
    assert [(r.condition, r.controller) for r in p.runs] == [
        (i, c) for i in range(3) for c in ("proposed", "ntsmc")]  # fmt: skip
    for r in p.runs:
        assert r.run_id == f"c{r.condition:05d}-{r.controller}"
        assert r.seed == condition_seed(4, r.condition) == p.scenarios[r.condition].seed
        assert r.values == p.conditions[r.condition].values
        assert p.scenario_of(r) is p.scenarios[r.condition]
        assert p.controller_of(r) == r.controller  # default gains: the name
    assert run_id(17, "ntsmc") == "c00017-ntsmc" and run_id(123456, "x") == "c123456-x"
    assert len(p.scenarios) == len(p.conditions) == 3


def test_grid_conditions_enumerate_the_product_with_repetitions():
    extra = (factor("uncertainty.inertia_scale", values=[0.7, 0.8])
             + factor("uncertainty.gravity_scale", values=[0.9, 1.0, 1.1]))  # fmt: skip
    st = parse_study(tiny(samples=2, seed=5, extra=extra).replace("seed = 5", 'seed = 5\nmode = "grid"'))
    got = conditions(st)
    assert len(got) == 2 * 3 * 2
    pts = [(a, b) for a in (0.7, 0.8) for b in (0.9, 1.0, 1.1)]
    for c in got:
        p, rep = divmod(c.index, 2)
        assert tuple(c.values.values()) == pts[p]
        assert c.seed == condition_seed(5, c.index)
        assert rep in (0, 1)
    assert [c.index for c in got] == list(range(12))


def test_condition_scenario_sets_the_factors_and_the_seed_only():
    st = parse_study(tiny(extra=factor("controllers.proposed.m7", distribution="uniform",
                                       low=2.0, high=3.0)))  # fmt: skip
    c = plan_mod.Condition(0, 12345, {"uncertainty.inertia_scale": 0.8,
                                      "controllers.proposed.m7": 2.5})  # fmt: skip
    sc = condition_scenario(st.base, c)
    assert sc.seed == 12345 and sc.uncertainty.inertia_scale == 0.8
    assert sc.to_toml() == st.base.with_overrides({"uncertainty.inertia_scale": 0.8,
                                                   "seed": 12345}).to_toml()  # fmt: skip


def test_run_values_keep_the_scenario_factors_and_the_controllers_own():
    v = {"a.b": 1, "controllers.proposed.m7": 2, "controllers.ntsmc.k": 3,
         "controllers.proposedx.m": 4}  # fmt: skip
    assert run_values(v, "proposed") == {"a.b": 1, "controllers.proposed.m7": 2}
    assert run_values(v, "ntsmc") == {"a.b": 1, "controllers.ntsmc.k": 3}
    assert run_values(v, "ctc") == {"a.b": 1}


def test_controller_factor_sets_that_controllers_params_only():
    st = parse_study(tiny(samples=2, extra=factor("controllers.proposed.m7",
                                                  distribution="uniform", low=2.0, high=3.0)))  # fmt: skip
    p = make_plan(st)
    for c in p.conditions:
        prm = p.controller_params[run_id(c.index, "proposed")]
        assert prm.m7 == c.values["controllers.proposed.m7"]
        assert run_id(c.index, "ntsmc") not in p.controller_params
    assert plan_mod.controller_params(st, p.scenarios[0], "ntsmc", {}) is None


# ------------------------------------------------------------------------------ the study hash


def test_hash_is_sha256_of_the_text_and_the_base_scenario(tmp_path):
    text = tiny()
    st = parse_study(text)
    want = hashlib.sha256(text.encode() + b"\0" + st.base.to_toml().encode()).hexdigest()
    assert st.hash == want and st.base_toml == st.base.to_toml()
    assert parse_study(text).hash == st.hash  # unchanged inputs: the same hash


def test_hash_changes_with_the_base_scenario_file_not_only_the_study_text(tmp_path):
    from tdsmc.scenario import load_scenario

    scen = tmp_path / "base.toml"
    scen.write_text(load_scenario("paper").to_toml())
    s = tmp_path / "s.toml"
    s.write_text(tiny().replace("[study]\n", '[study]\nscenario = "base.toml"\n'))
    h0 = load_study(s).hash
    assert load_study(s).hash == h0
    scen.write_text(load_scenario("paper").with_overrides({"uncertainty.inertia_scale": 0.9})
                    .to_toml())  # fmt: skip
    h1 = load_study(s).hash
    assert h1 != h0  # the study file's text is unchanged
    s.write_text(s.read_text() + "# a comment\n")
    assert load_study(s).hash not in (h0, h1)  # the text counts too


def test_hash_covers_the_seed_samples_overrides_and_factors():
    base = parse_study(tiny()).hash
    others = [tiny(seed=2), tiny(samples=3), tiny(controllers=("proposed",)),
              tiny(extra='"uncertainty.inertia_scale" = 0.9\n'),
              tiny(extra=factor("uncertainty.inertia_scale", distribution="uniform", low=0.7,
                                high=1.0))]  # fmt: skip
    hashes = {parse_study(t).hash for t in others}
    assert base not in hashes and len(hashes) == len(others)


# ------------------------------------------------------------------------- the run-count bound


@pytest.mark.parametrize("n_ctrl", [2, 3, 4])
def test_run_count_bound_counts_conditions_times_controllers(n_ctrl):
    ctrls = ("proposed", "ntsmc", "nftsmc", "gntsmc")[:n_ctrl]
    at = MAX_RUNS // n_ctrl  # at x n_ctrl <= MAX_RUNS (equal for 2 and 4): accepted
    parse_study(tiny(samples=at, controllers=ctrls))
    probs = problems_of(tiny(samples=at + 1, controllers=ctrls))
    assert probs == [f"study: {at + 1} conditions x {n_ctrl} controllers; expected at most "
                     f"{MAX_RUNS} runs"]  # fmt: skip


def test_run_count_bound_in_grid_mode_multiplies_the_values():
    vals = [round(0.7 + 0.03 * i, 2) for i in range(10)]
    grid = factor("uncertainty.inertia_scale", values=vals)
    text = tiny(samples=50_000, controllers=("proposed", "ntsmc"), extra=grid).replace(
        "seed = 1", 'seed = 1\nmode = "grid"')  # 50000 x 10 x 2 = MAX_RUNS
    parse_study(text)
    probs = problems_of(text.replace("samples = 50000", "samples = 50001"))
    assert probs == [f"study: 500010 conditions x 2 controllers; expected at most {MAX_RUNS} runs"]


# --------------------------------------------------------------------- validator boundaries


def test_documented_bounds_and_defaults():
    assert MAX_RUNS == 1_000_000
    parse_study(tiny(samples=500_000))  # 2 controllers: 1,000,000 runs
    assert problems_of(tiny(samples=500_001)) == [
        "study: 500001 conditions x 2 controllers; expected at most 1000000 runs"]  # fmt: skip
    st = parse_study('[study]\ncontrollers = ["proposed"]\n')
    assert (st.samples, st.seed, st.mode, st.spec.study.scenario) == (1, 0, "random", "paper")
    assert st.factors == [] and st.controller_overrides == {}


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
@pytest.mark.parametrize("key, other", [("low", "high = 2.0"), ("high", "low = 0.5"),
                                        ("mean", "std = 1.0"), ("std", "mean = 1.0")])  # fmt: skip
def test_factor_numbers_must_be_finite(key, other, value):
    dist = "normal" if key in ("mean", "std") else "uniform"
    text = tiny(extra=f'[[factor]]\npath = "uncertainty.inertia_scale"\ndistribution = "{dist}"\n'
                f"{key} = {value}\n{other}\n")
    probs = problems_of(text)
    assert len(probs) == 1 and probs[0].startswith(f"factor.0.{key}: got ")
    assert "expected a finite number" in probs[0]


@pytest.mark.parametrize("samples, ok", [(0, False), (1, True), (MAX_RUNS, True),
                                         (MAX_RUNS + 1, False)])  # fmt: skip
def test_samples_bounds(samples, ok):
    text = tiny(samples=samples, controllers=("proposed",))
    if ok:
        assert parse_study(text).samples == samples
    else:
        assert any(p.startswith("study.samples:") for p in problems_of(text))


@pytest.mark.parametrize("seed, ok", [(-1, False), (0, True), (2**63 - 1, True), (2**63, False)])
def test_seed_bounds(seed, ok):
    text = tiny(seed=seed)
    if ok:
        assert parse_study(text).seed == seed
    else:
        assert any(p.startswith("study.seed:") for p in problems_of(text))


@pytest.mark.parametrize("dist", ["uniform", "loguniform"])
def test_low_must_be_below_high(dist):
    f = "disturbance.terms.0.amplitude"
    parse_study(tiny(extra=factor(f, distribution=dist, low=1.0, high=math.nextafter(1.0, 2))))
    probs = problems_of(tiny(extra=factor(f, distribution=dist, low=1.0, high=1.0)))
    assert probs == ["factor[0].high: got 1.0; expected more than low = 1.0"]
    probs = problems_of(tiny(extra=factor(f, distribution=dist, low=2.0, high=1.0)))
    assert probs == ["factor[0].high: got 1.0; expected more than low = 2.0"]


def test_loguniform_low_must_be_positive():
    f = "disturbance.terms.0.amplitude"
    st = parse_study(tiny(extra=factor(f, distribution="loguniform", low=5e-324, high=1.0)))
    assert st.factors[0].low == 5e-324
    assert problems_of(tiny(extra=factor(f, distribution="loguniform", low=0.0, high=1.0))) == [
        "factor[0].low: got 0.0; expected > 0 for loguniform"]  # fmt: skip
    # uniform takes 0 and below
    parse_study(tiny(extra=factor(f, distribution="uniform", low=0.0, high=1.0)))


def test_normal_std_must_be_positive():
    f = "uncertainty.inertia_scale"
    parse_study(tiny(extra=factor(f, distribution="normal", mean=1.0, std=5e-324)))
    assert problems_of(tiny(extra=factor(f, distribution="normal", mean=1.0, std=0.0))) == [
        "factor[0].std: got 0.0; expected > 0"]  # fmt: skip


def test_factor_parameters_per_distribution_and_mode():
    f = "uncertainty.inertia_scale"
    assert problems_of(tiny(extra=factor(f, distribution="uniform", low=0.5))) == [
        "factor[0].high: missing required key; expected it for uniform"]  # fmt: skip
    assert problems_of(tiny(extra=factor(f, distribution="normal", mean=1.0, std=0.1,
                                         low=0.5))) == [
        "factor[0].low: got 0.5; expected no low for normal (it takes mean, std)"]  # fmt: skip
    assert problems_of(tiny(extra=factor(f, distribution="choice", values=[]))) == [
        "factor[0].values: got []; expected a non-empty list of values"]  # fmt: skip
    probs = problems_of(tiny(extra=factor(f, low=0.5, high=1.0)))
    assert len(probs) == 1 and probs[0].startswith("factor[0].distribution: missing")
    grid = tiny(extra=factor(f, distribution="uniform", values=[0.8])).replace(
        "seed = 1", 'seed = 1\nmode = "grid"')
    assert problems_of(grid) == ["factor[0].distribution: got 'uniform'; expected none in grid "
                                 "mode (give values = [...])"]  # fmt: skip
    grid_low = tiny(extra=factor(f, values=[0.8], low=0.1)).replace("seed = 1",
                                                                    'seed = 1\nmode = "grid"')
    assert problems_of(grid_low) == ["factor[0].low: got 0.1; expected no low for grid mode "
                                     "(it takes values)"]  # fmt: skip
    assert problems_of(tiny().replace("seed = 1", 'seed = 1\nmode = "grid"')) == [
        "factor: no [[factor]] given; expected at least one in grid mode"]  # fmt: skip


@pytest.mark.parametrize("path, ok", [
    ("seed", False), ("name", False), ("description", False), ("Time.duration_s", False),
    ("time..x", False), ("uncertainty.inertia_scale", True), ("limits.tau_max.1", True),
    ("controllers.proposed.m7", True), ("controllers.proposed.J_bar.1", True),
    ("controllers.proposed", False), ("controllers.proposed.m7.x", False),
])  # fmt: skip
def test_factor_paths(path, ok):
    vals = {"limits.tau_max.1": [100.0], "controllers.proposed.J_bar.1": [0.3]}.get(path, [1.0])
    text = tiny(extra=factor(path, distribution="choice", values=vals))
    if ok:
        parse_study(text)
    else:
        assert any(p.startswith("factor[0].path:") for p in problems_of(text)), path


def test_repeated_names_paths_and_override_factors_are_each_one_problem():
    f = "uncertainty.inertia_scale"
    probs = problems_of(tiny(controllers=("proposed", "ntsmc", "proposed")))
    assert probs == ["study.controllers: got ['proposed', 'ntsmc', 'proposed']; expected each "
                     "name once (proposed repeated)"]  # fmt: skip
    probs = problems_of(tiny(extra=factor(f, distribution="uniform", low=0.7, high=1.0) * 2))
    assert probs == [f"factor: path {f!r} given more than once; expected one factor per path"]
    probs = problems_of(tiny(extra=f'"{f}" = 0.9\n' + factor(f, distribution="uniform", low=0.7,
                                                              high=1.0)))  # fmt: skip
    assert probs == [f"overrides.{f}: also a factor; expected either a fixed override or a factor"]
    probs = problems_of(tiny(controllers=("proposed", "nosuch")))
    assert len(probs) == 1 and probs[0].startswith("study.controllers[1]: got 'nosuch'")


def test_nesting_depth_bound_both_sides():
    def nested(depth):  # a list nested `depth` levels below overrides.x
        return "x = " + "[" * depth + "1" + "]" * depth + "\n"

    # overrides (1) . x (2): lists of depth d put the innermost list at depth d + 1
    ok = MAX_NESTING - 1
    parse_study_text = tiny(extra=nested(ok))
    with pytest.raises(StudyError) as ei:  # accepted by the depth check; refused as an override
        parse_study(parse_study_text)
    assert not any("nested more than" in p for p in ei.value.problems), ei.value.problems
    with pytest.raises(StudyError) as ei:
        parse_study(tiny(extra=nested(ok + 1)))
    assert ei.value.problems == [f"overrides.x[0]: lists or tables nested more than {MAX_NESTING} "
                                 "levels deep; expected a value, a list of values or a table of "
                                 "them"]  # fmt: skip
    assert spec_mod._too_deep({"a": {"b": [1]}}) is None
    assert spec_mod._too_deep([[1]] if MAX_NESTING >= 2 else 1) is None
    deep: list = [1]
    for _ in range(MAX_NESTING + 1):  # the innermost list at depth MAX_NESTING + 1
        deep = [deep]
    assert spec_mod._too_deep(deep) == "[0][0][0]"  # paths name three levels, no more
    assert spec_mod._too_deep(deep[0]) is None  # at depth MAX_NESTING: accepted
    # below a.b.c (depth 3): the innermost list at depth MAX_NESTING + 1, then MAX_NESTING
    assert spec_mod._too_deep({"a": {"b": {"c": deep[0][0][0]}}}) == "a.b.c"
    assert spec_mod._too_deep({"a": {"b": {"c": deep[0][0][0][0]}}}) is None


def test_flatten_and_split_values():
    assert spec_mod._flatten({"time": {"duration_s": 2.5, "x": {"y": 1}}, "seed": 3}) == {
        "time.duration_s": 2.5, "time.x.y": 1, "seed": 3}  # fmt: skip
    scen, ctrl = split_values({"a.b": 1, "controllers.proposed.m7": 2,
                               "controllers.proposed.J_bar.1": 3, "controllers.ntsmc.k": 4})  # fmt: skip
    assert scen == {"a.b": 1}
    assert ctrl == {"proposed": {"m7": 2, "J_bar.1": 3}, "ntsmc": {"k": 4}}


def test_controller_path_splits_name_and_field():
    assert controller_path("controllers.proposed.m7") == ("proposed", "m7")
    assert controller_path("controllers.proposed.J_bar.1") == ("proposed", "J_bar.1")
    assert controller_path("controllers.proposed") == ("proposed", "")
    assert controller_path("controllers.") == ("", "")
    assert controller_path("controllers") is None and controller_path("time.x") is None


def test_apply_controller_fields_index_bounds_and_broadcast():
    from tdsmc.controllers import ControllerError, controller_class

    p = controller_class("proposed")()
    n = 3
    assert apply_controller_fields(p, {}, n) is p
    scalar = next(k for k, v in p.model_dump().items() if isinstance(v, float)
                  and not isinstance(v, bool))  # fmt: skip
    last = apply_controller_fields(p, {f"{scalar}.{n - 1}": 0.5 * getattr(p, scalar) + 1.0}, n)
    vec = getattr(last, scalar)
    assert len(vec) == n and vec[n - 1] == 0.5 * getattr(p, scalar) + 1.0
    assert list(vec[: n - 1]) == [getattr(p, scalar)] * (n - 1)  # broadcast first
    with pytest.raises(ControllerError, match=rf"index {n} out of range; expected 0\.\.{n - 1}"):
        apply_controller_fields(p, {f"{scalar}.{n}": 1.0}, n)
    with pytest.raises(ControllerError, match="unknown parameter"):
        apply_controller_fields(p, {"nosuch": 1.0}, n)


def test_load_study_size_bound_both_sides(tmp_path):
    text = tiny()
    p = tmp_path / "s.toml"
    pad = (1 << 20) - len(text.encode()) - 1
    p.write_text(text + "#" + "x" * (pad - 1) + "\n")
    assert p.stat().st_size == 1 << 20
    load_study(p)  # exactly 1 MiB: read
    p.write_text(text + "#" + "x" * pad + "\n")
    with pytest.raises(StudyError, match="larger than 1 MiB"):
        load_study(p)
    with pytest.raises(StudyError, match="is a directory"):
        load_study(tmp_path)
    with pytest.raises(StudyError, match="no such file"):
        load_study(tmp_path / "none.toml")


# --------------------------------------------------------------------------------- the plan


def test_make_plan_reports_the_first_20_failing_conditions_then_a_count():
    # a random sample time does not divide the duration: every condition fails the pre-flight
    text = tiny(samples=23, controllers=("proposed",), extra=BAD_DT)
    with pytest.raises(StudyError) as ei:
        make_plan(parse_study(text))
    probs = ei.value.problems
    heads = [p for p in probs if p.startswith("condition ")]
    assert len({p.split(" (")[0] for p in heads}) == 20
    assert probs[-2] == "... and 3 more conditions that fail"
    assert probs[-1].startswith("23 of 23 sampled conditions fail the pre-flight check")


def test_apply_controller_fields_reports_every_problem_at_once():
    from tdsmc.controllers import ControllerError, controller_class

    p = controller_class("proposed")()
    with pytest.raises(ControllerError) as ei:
        apply_controller_fields(p, {"m77": 1.0, "nosuch.1": 2.0, "tde_torque.0": "x",
                                    "m7.3": 1.0, "m8": 2.0}, 3)  # fmt: skip
    lines = str(ei.value).splitlines()
    assert len(lines) == 4, lines
    assert lines[0].startswith("ProposedParams.m77: unknown parameter; expected one of J_bar, ")
    assert "did you mean 'm7'" in lines[0]
    assert lines[1].startswith("ProposedParams.nosuch: unknown parameter")
    assert lines[2] == ("ProposedParams.tde_torque.0: tde_torque is not a per-joint parameter; "
                        "expected the path without an index")  # fmt: skip
    assert lines[3] == ("ProposedParams.m7.3: index 3 out of range; expected 0..2 (one entry "
                        "per joint)")  # fmt: skip
    q = apply_controller_fields(p, {"m8": 2.0, "J_bar.0": 0.25}, 3)
    assert q.m8 == 2.0 and q.J_bar == (0.25, *p.J_bar[1:])


@pytest.mark.parametrize("n_bad", [20, 21])
def test_make_plan_the_count_line_only_past_20(n_bad):
    with pytest.raises(StudyError) as ei:
        make_plan(parse_study(tiny(samples=n_bad, controllers=("proposed",), extra=BAD_DT)))
    probs = ei.value.problems
    assert probs[-1].startswith(f"{n_bad} of {n_bad} sampled conditions fail the pre-flight")
    more = [p for p in probs if p.startswith("... and")]
    assert more == ([] if n_bad == 20 else ["... and 1 more conditions that fail"])
    assert probs[0].startswith("condition 0 (time.sample_time_s = ")



def test_controller_factor_and_override_problems():
    one = ("proposed",)
    probs = problems_of(tiny(controllers=one, extra=factor("controllers.ntsmc.H", distribution="uniform",
                                                           low=0.1, high=0.2)))  # fmt: skip
    assert probs == ["factor[0].path: got 'controllers.ntsmc.H'; controller 'ntsmc' is not in "
                     "study.controllers; expected one of proposed (add 'ntsmc' to "
                     "study.controllers)"]  # fmt: skip
    probs = problems_of(tiny(controllers=one, extra=factor("controllers.proposex.m7",
                                                           distribution="uniform", low=1.0,
                                                           high=2.0)))  # fmt: skip
    assert len(probs) == 1 and "controller 'proposex' is not in study.controllers" in probs[0]
    assert "(add" not in probs[0] and "did you mean 'proposed'" in probs[0]
    probs = problems_of(tiny(controllers=one, extra=factor("controllers.proposed.m7",
                                                           distribution="uniform", low=-2.0,
                                                           high=-1.0)))  # fmt: skip
    assert probs and all(p.startswith("factor[0] (controllers.proposed.m7 = -2.0): ")
                         for p in probs)  # fmt: skip  (the first refused value only)
    probs = problems_of(tiny(controllers=one, extra='"controllers.proposed.m7" = -1.0\n'))
    assert probs and all(p.startswith("overrides (controllers.proposed.m7 = -1.0): ")
                         for p in probs)  # fmt: skip
    probs = problems_of(tiny(controllers=one, extra='"controllers.proposed.m7.x" = 1.0\n'))
    assert probs == ["overrides.controllers.proposed.m7.x: expected a controller field as "
                     "controllers.<name>.<field>[.<joint index>]"]  # fmt: skip
    # a fixed override and a factor of the same controller are checked together
    st = parse_study(tiny(controllers=one, extra='"controllers.proposed.m8" = 2.0\n' + factor(
        "controllers.proposed.m7", distribution="uniform", low=1.0, high=2.0)))  # fmt: skip
    assert st.controller_overrides == {"proposed": {"m8": 2.0}}
    p = make_plan(st)
    prm = p.controller_params[run_id(0, "proposed")]
    assert prm.m8 == 2.0 and prm.m7 == p.conditions[0].values["controllers.proposed.m7"]


def test_scenario_factor_and_override_problems():
    probs = problems_of(tiny(extra=factor("uncertainty.inertia_scale", distribution="uniform",
                                          low=-1.0, high=-0.5)))  # fmt: skip
    assert len(probs) == 1 and probs[0].startswith(
        "factor[0] (uncertainty.inertia_scale = -1.0): uncertainty.inertia_scale: got -1.0")
    probs = problems_of(tiny(extra='"uncertainty.inertia_scale" = -1.0\n'))
    assert len(probs) == 1 and probs[0].startswith("overrides: uncertainty.inertia_scale: got -1.0")
    probs = problems_of(tiny().replace("[study]\n", '[study]\nscenario = "nosuch"\n')
                        + factor("uncertainty.inertia_scale", distribution="uniform", low=-1.0,
                                 high=-0.5))  # fmt: skip
    assert probs and all(p.startswith("study.scenario: ") for p in probs)  # no factor check
    text = tiny().replace("[study]\n", '[study]\nscenario = "sub/base.toml"\n')
    probs = problems_of(text)
    assert probs and all(p.startswith("study.scenario: ") for p in probs)


def test_plan_records_are_frozen():
    import dataclasses

    st = parse_study(tiny(samples=1, controllers=("proposed",)))
    p = make_plan(st)
    for obj, field in ((p.conditions[0], "seed"), (p.runs[0], "seed"), (p, "runs")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, field, None)


@pytest.mark.parametrize("mode", ["random", "grid"])
def test_factor_values_are_plain_python_numbers(mode):
    """A study built in Python may carry numpy values; the plan's values are plain numbers
    (what the store writes and a rerun reads back)."""
    text = tiny(samples=4, extra=factor("uncertainty.inertia_scale", **(
        {"values": [0.7, 0.8]} if mode == "grid" else {"distribution": "choice",
                                                       "values": [0.7, 0.8]})))  # fmt: skip
    if mode == "grid":
        text = text.replace("seed = 1", 'seed = 1\nmode = "grid"')
    st = parse_study(text)
    f = st.spec.factor[0].model_copy(update={"values": [np.float64(0.7), np.int64(1)]})
    st.spec = st.spec.model_copy(update={"factor": [f]})
    vals = [c.values["uncertainty.inertia_scale"] for c in conditions(st)]
    assert set(vals) <= {0.7, 1} and len(set(vals)) == 2
    assert {type(v) for v in vals} == {float, int}
