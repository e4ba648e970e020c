"""Study factors over controller fields (``controllers.<name>.<field>[.<joint>]``): validated
before any run like scenario factors, applied to that controller only (the others run their
own parameters on the same conditions), exported and rerun bit for bit."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc.cli import app
from tdsmc.controllers import ProposedParams
from tdsmc.studies import StudyError, make_plan, parse_study, run_study
from tdsmc.studies.runner import run_one
from tdsmc.studies.store import Store

runner = CliRunner()

HEAD = """\
[study]
scenario = "paper"
controllers = ["proposed", "ntsmc"]
samples = {samples}
seed = 3

[overrides]
"time.duration_s" = 2.5
"metrics.rmse_window_s" = [2.0, 2.5]
{overrides}
"""

M7 = """
[[factor]]
path = "controllers.proposed.m7"
distribution = "uniform"
low = 1.0
high = 6.0

[[factor]]
path = "controllers.proposed.J_bar.1"
distribution = "choice"
values = [0.3, 0.4]

[[factor]]
path = "disturbance.terms.0.amplitude"
distribution = "uniform"
low = -3.0
high = -1.0
"""


def _text(samples=3, overrides="", factors=M7) -> str:
    return HEAD.format(samples=samples, overrides=overrides) + factors


def _rows(d) -> dict[str, dict]:
    with Store(d, create=False) as st:
        cols, rows = st.rows()
    return {r[0]: {c: v for c, v in zip(cols, r, strict=True) if c != "wall_time_s"}
            for r in rows}  # fmt: skip


def test_controller_factor_problems_all_at_once():
    factors = """
[[factor]]
path = "controllers.proposed.m7"
distribution = "uniform"
low = -1.0
high = 6.0

[[factor]]
path = "controllers.gntsmc.H"
distribution = "uniform"
low = 1.0
high = 6.0

[[factor]]
path = "controllers.proposed.J_bar.5"
distribution = "choice"
values = [0.3]

[[factor]]
path = "controllers.proposed.h1"
distribution = "choice"
values = [3]

[[factor]]
path = "controllers.proposed.zeta"
distribution = "choice"
values = [3.0]

[[factor]]
path = "controllers.proposed.J_bar.0"
distribution = "choice"
values = [100.0]

[[factor]]
path = "controllers.proposed"
distribution = "choice"
values = [1.0]
"""
    with pytest.raises(StudyError) as ei:
        parse_study(_text(overrides='"controllers.ntsmc.bogus" = 1.0', factors=factors))
    text = str(ei.value)
    for expected in (
        "factor[0] (controllers.proposed.m7 = -1.0): ProposedParams.m7: got -1.0; expected a "
        "number > 0",
        "factor[1].path: got 'controllers.gntsmc.H'; controller 'gntsmc' is not in "
        "study.controllers",
        "factor[2] (controllers.proposed.J_bar.5 = 0.3): ProposedParams.J_bar.5: index 5 out "
        "of range; expected 0..2",
        "factor[3] (controllers.proposed.h1 = 3): ProposedParams.h1: got 3; expected an even "
        "positive integer",
        "ProposedParams.zeta: unknown parameter; expected one of J_bar, zeta_bar",
        "(did you mean 'zeta_bar'?)",
        "factor[5] (controllers.proposed.J_bar.0 = 100.0): ProposedParams.J_bar: got "
        "[100.0, 0.4, 0.2]; expected ||I - M(q)^-1 J_bar|| < 1",
        "factor[6].path: got 'controllers.proposed'; expected a controller field",
        "overrides (controllers.ntsmc.bogus = 1.0): NTSMCParams.bogus: unknown parameter",
    ):
        assert expected in text, (expected, text)
    assert len(ei.value.problems) == 8, ei.value.problems


def test_controller_factor_checked_on_each_condition_before_any_run(tmp_path):
    # m7 = 3 is valid on the base scenario, but the proposed controller whose parameters a
    # study sets is checked against the TDE condition on each condition's true plant: a plant
    # with 30 % of the link masses and inertias breaks it for the paper's J_bar
    text = _text(samples=1, overrides='"uncertainty.link_inertia_scale" = 0.3', factors="""
[[factor]]
path = "uncertainty.link_mass_scale"
values = [1.0, 0.3]

[[factor]]
path = "controllers.proposed.m7"
values = [3.0]
""").replace('seed = 3', 'seed = 3\nmode = "grid"')
    study = parse_study(text)
    with pytest.raises(StudyError) as ei:
        run_study(study, tmp_path / "o", progress=False)
    text = str(ei.value)
    assert "condition 1 (uncertainty.link_mass_scale = 0.3, controllers.proposed.m7 = 3.0): " \
           "ProposedParams.J_bar" in text and "TDE condition" in text, text
    assert "condition 0 " not in text and "the study was not started" in text
    assert not (tmp_path / "o" / "study.db").exists()


def test_controller_factor_applies_to_that_controller_only(tmp_path):
    study = parse_study(_text())
    plan = make_plan(study)
    out = tmp_path / "o"
    s = run_study(study, out, workers=2, progress=False)
    assert s.n_ok == 6
    rows = _rows(out)
    for c in plan.conditions:
        m7 = c.values["controllers.proposed.m7"]
        jb1 = c.values["controllers.proposed.J_bar.1"]
        prop, ntsmc = rows[f"c{c.index:05d}-proposed"], rows[f"c{c.index:05d}-ntsmc"]
        assert prop["controllers.proposed.m7"] == m7 and ntsmc["controllers.proposed.m7"] is None
        # paired: both controllers meet the same disturbance and seed
        d = c.values["disturbance.terms.0.amplitude"]
        assert prop["disturbance.terms.0.amplitude"] == ntsmc["disturbance.terms.0.amplitude"] == d
        sc = plan.scenarios[c.index]
        fresh = tdsmc.simulate(sc, ProposedParams(m7=m7, J_bar=(0.4, jb1, 0.2)))
        assert prop["rmse_1"] == fresh.metrics()["rmse"][0]
        fresh_ntsmc = tdsmc.simulate(sc, "ntsmc")  # the other controller: its own defaults
        assert ntsmc["rmse_2"] == fresh_ntsmc.metrics()["rmse"][1]
    # the proposed rows really differ with m7 (the factor reached the controller)
    assert len({rows[f"c{i:05d}-proposed"]["rmse_1"] for i in range(3)}) == 3
    # a Dask worker gets the parameters as a plain dict
    r = next(r for r in plan.runs if r.controller == "proposed")
    spec = {"run_id": r.run_id, "scenario_toml": plan.scenario_of(r).to_toml(),
            "controller": "proposed", "n_dof": 3,
            "controller_params": plan.controller_params[r.run_id].model_dump(mode="python")}  # fmt: skip
    got = run_one(spec)["row"]
    assert got["rmse_1"] == rows[r.run_id]["rmse_1"]


def test_controller_factor_export_and_rerun_bit_for_bit(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(_text(samples=2, overrides='"controllers.ntsmc.kappa1" = 2.0'))
    out = tmp_path / "o"
    assert runner.invoke(app, ["study", "run", str(p), "--out", str(out), "-q"]).exit_code == 0
    assert runner.invoke(app, ["study", "export", str(out), "--csv", str(tmp_path / "x.csv")]
                         ).exit_code == 0  # fmt: skip
    with open(tmp_path / "x.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert "controllers.proposed.m7" in rows[0] and "controllers.proposed.J_bar.1" in rows[0]
    by_id = {r["run_id"]: r for r in rows}
    assert by_id["c00001-ntsmc"]["controllers.proposed.m7"] == ""
    m7 = float(by_id["c00001-proposed"]["controllers.proposed.m7"])
    for rid in ("c00001-proposed", "c00001-ntsmc"):
        d2 = tmp_path / rid
        r = runner.invoke(app, ["study", "rerun", str(out), rid, "--out", str(d2), "-q"])
        assert r.exit_code == 0, r.output
        assert "metrics equal the stored row exactly" in r.output
        run = tdsmc.io.loads_strict((d2 / "run.json").read_text())
        if rid.endswith("proposed"):
            assert run["controller_params"]["m7"] == m7
        else:  # the fixed override of [overrides]
            assert run["controller_params"]["kappa1"] == 2.0
    study = parse_study(p.read_text())
    plan = make_plan(study)
    res = tdsmc.Result.load(tmp_path / "c00001-proposed" / "result.npz")
    fresh = tdsmc.simulate(plan.scenarios[1], plan.controller_params["c00001-proposed"])
    for k in ("q", "qd", "tau_cmd", "tau_applied"):
        assert np.array_equal(getattr(res, k), getattr(fresh, k)), k
