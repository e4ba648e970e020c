"""The C export of the laws beyond the proposed one, proven equal to the compiled step as
tests/test_export_c.py proves the proposed law: the model-based baselines (NTSMC, NFTSMC,
GNTSMC, computed torque) on the FARA AT2's closed form, whose nominal model J0, V0, G0 the C
step evaluates itself from (q, qd); the adaptive laws (adaptive_tde, adaptive_s, adaptive_gain,
ppc: J_bar, the gain factor and the adaptation's memory in the C state) for any arm.

* the paper's 20 s closed loop, the C step driving tdsmc's own closed-form plant: q and
  tau_applied equal to `tdsmc.simulate`'s to 1e-12 relative on every sample (in fact bit for
  bit, checked too), the RMSE too;
* hypothesis inputs (NaN, inf, huge, wrong signs, random states): the same status, torque and
  state as `make_step` given the nominal model at (q, qd) (a non-finite model is a bad input
  there and here);
* the adaptive laws: the paper's 20 s and a Panda run (1.5 s, 7 joints) closed loop, and
  hypothesis inputs and states, the same way;
* a model-based law on an arm whose dynamics are not exported: one error naming the law and
  the robot, exit code 2, nothing written.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tdsmc
from tdsmc.cexport import export_c
from tdsmc.cexport.build import CStep, build_shared, find_compiler
from tdsmc.controllers import StepInputError, StepOutputError
from test_export_c import _SPECIAL, _assert_rel, _tdsmc_plant_loop, _values, needs_cc

MODEL_BASED = ("ntsmc", "nftsmc", "gntsmc", "ctc")
ADAPTIVE = ("adaptive_tde", "adaptive_s", "adaptive_gain", "ppc")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Each model-based law of the paper scenario, exported and compiled (strict flags)."""
    if find_compiler() is None:
        pytest.skip("no C compiler (cc/gcc/clang) and no ziglang")
    out = {}
    for name in MODEL_BASED + ADAPTIVE:
        d = tmp_path_factory.mktemp(name)
        res = export_c("paper", name, out=d)
        inp = res.inputs
        cs = CStep(build_shared(res.files, d), "tdsmc_ctrl", inp.n_dof, inp.state_size,
                   inp.c_state_size)  # fmt: skip
        out[name] = (inp, cs)
    return out


def _closed_loop_equals_simulate(inp, cs):
    res = tdsmc.simulate(inp.scenario, inp.controller)
    assert res.status == "ok"
    ref = tdsmc.preflight(inp.scenario).reference
    state = cs.init()

    def step(k, t, q, qd, tau):
        return cs.step_into(state, t, q, qd, ref.q[k], ref.qd[k], ref.qdd[k], tau)

    Q, T = _tdsmc_plant_loop(inp.scenario, step, ref, len(res.t))
    _assert_rel(Q, res.q, "q")
    _assert_rel(T, res.tau_applied, "tau_applied")
    from tdsmc.metrics import rmse

    w0, w1 = inp.scenario.metrics.rmse_window_s
    _assert_rel(rmse(res.t, Q - res.q_ref, w0, w1), res.rmse, "RMSE")
    assert np.array_equal(T, res.tau_applied)  # what we actually get: the same bits


@needs_cc
@pytest.mark.parametrize("name", MODEL_BASED + ADAPTIVE)
def test_paper_closed_loop_equals_simulate(built, name):
    """The paper's 20 s, the C step in place of the compiled one (tdsmc's closed-form plant)."""
    inp, cs = built[name]
    assert np.array_equal(cs.init()[: inp.state_size], inp.controller.init(3))
    _closed_loop_equals_simulate(inp, cs)


@needs_cc
@pytest.mark.slow  # a Panda run per law on the compiled tree plant
@pytest.mark.parametrize("name", ADAPTIVE)
def test_panda_closed_loop_adaptive_equals_simulate(tmp_path, name):
    """The Panda's default task, 1.5 s, 7 joints, the robot's adaptation box and gains."""
    sc = tdsmc.Scenario.for_robot("panda").replace("metrics.rmse_window_s", (0.5, 1.5)).replace(
        "time.duration_s", 1.5)  # fmt: skip
    res = export_c(sc, name, out=tmp_path)
    inp = res.inputs
    assert inp.n_dof == 7
    cs = CStep(build_shared(res.files, tmp_path), "tdsmc_ctrl", 7, inp.state_size,
               inp.c_state_size)  # fmt: skip
    _closed_loop_equals_simulate(inp, cs)


@needs_cc
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_adaptive_any_input_same_as_make_step(built, data):
    """Random inputs and random adaptive states (J_bar, kappa, the filters) included."""
    name = data.draw(st.sampled_from(ADAPTIVE), label="controller")
    inp, cs = built[name]
    n = 3
    vec = st.lists(_values(), min_size=n, max_size=n).map(np.array)
    state = inp.controller.init(n)
    if data.draw(st.booleans(), label="random state"):
        vals = st.one_of(st.floats(-50, 50), st.floats(0.05, 2.0), st.sampled_from(_SPECIAL))
        state = np.array(data.draw(st.lists(vals, min_size=state.size, max_size=state.size),
                                   label="state"))  # fmt: skip
    state[6 * n] = float(data.draw(st.integers(0, 6), label="k"))
    t = data.draw(st.one_of(st.floats(0.0, 2.0), _values()), label="t")
    q, qd, qr, qdr, qddr = (data.draw(vec, label=x) for x in ("q", "qd", "q_ref", "qd_ref",
                                                                "qdd_ref"))  # fmt: skip
    step = inp.controller.make_step(n, sample_time=inp.sample_time, tau_max=inp.tau_max)
    c_state = state.copy()
    code, tau_c = cs.step(c_state, t, q, qd, qr, qdr, qddr)
    try:
        tau_n, new_state = step(state, t, q, qd, (qr, qdr, qddr))
        expected = 0
    except StepInputError:
        expected = 1
    except StepOutputError:
        expected = 2
    assert code == expected, (name, code, expected)
    if expected == 0:
        _assert_rel(tau_c, tau_n, "tau")
        _assert_rel(c_state, new_state, "new state")
    else:
        assert np.array_equal(tau_c, np.zeros(n))
        assert np.array_equal(c_state, state, equal_nan=True)


def _nominal(inp, q, qd):
    """M0, h0 as tdsmc's simulator passes them to a model-based law (sim.loop.nominal_model)."""
    from tdsmc.sim.loop import nominal_model

    u = inp.scenario.uncertainty
    scales = (np.ones(3) if inp.controller.name == "ctc" else
              np.array([u.inertia_scale, u.coriolis_scale, u.gravity_scale], dtype=np.float64))
    M0, h0 = np.empty((3, 3)), np.empty(3)
    nominal_model(scales, np.asarray(inp.scenario.robot_model().rp, dtype=np.float64),
                  np.asarray(q, dtype=np.float64), np.asarray(qd, dtype=np.float64), M0, h0)
    return M0, h0


@needs_cc
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_any_input_same_torque_and_status_as_make_step(built, data):
    name = data.draw(st.sampled_from(MODEL_BASED), label="controller")
    inp, cs = built[name]
    n = 3
    vec = st.lists(_values(), min_size=n, max_size=n).map(np.array)
    state = inp.controller.init(n)
    if state.size > 1:  # gntsmc: the integral, g(0), g'(0)
        state[:-1] = data.draw(st.lists(st.one_of(st.floats(-50, 50), st.sampled_from(_SPECIAL)),
                                        min_size=state.size - 1, max_size=state.size - 1),
                               label="state")  # fmt: skip
    state[-1] = float(data.draw(st.integers(0, 5), label="k"))
    t = data.draw(st.one_of(st.floats(0.0, 2.0), _values()), label="t")
    q, qd, qr, qdr, qddr = (data.draw(vec, label=x) for x in ("q", "qd", "q_ref", "qd_ref",
                                                                "qdd_ref"))  # fmt: skip
    step = inp.controller.make_step(n, sample_time=inp.sample_time, tau_max=inp.tau_max)
    c_state = state.copy()
    code, tau_c = cs.step(c_state, t, q, qd, qr, qdr, qddr)
    with np.errstate(all="ignore"):
        M0, h0 = _nominal(inp, q, qd)
    try:
        tau_n, new_state = step(state, t, q, qd, (qr, qdr, qddr), M0=M0, h0=h0)
        expected = 0
    except StepInputError:
        expected = 1
    except StepOutputError:
        expected = 2
    assert code == expected, (name, code, expected)
    if expected == 0:
        _assert_rel(tau_c, tau_n, "tau")
        _assert_rel(c_state, new_state, "new state")
    else:
        assert np.array_equal(tau_c, np.zeros(n))
        assert np.array_equal(c_state, state, equal_nan=True)


@pytest.mark.parametrize("name", ["ntsmc", "gntsmc", "ctc"])
def test_model_based_on_another_arm_is_refused(tmp_path, name):
    from typer.testing import CliRunner

    from tdsmc.cli import app

    out = tmp_path / "gen"
    r = CliRunner().invoke(app, ["export-c", "--robot", "panda", "--controller", name, "--out",
                                 str(out)])  # fmt: skip
    assert r.exit_code == 2, r.output
    assert f"controller: {name!r} is model-based" in r.output and "'panda'" in r.output
    assert "Traceback" not in r.output
    assert not out.exists()
    with pytest.raises(tdsmc.ScenarioError, match="FARA AT2's closed form only"):
        export_c(robot="ur5", controller=name, out=out)


def test_model_based_header_names_the_law_and_its_model(tmp_path):
    res = export_c("paper", "ntsmc", out=tmp_path)
    c = res.source.read_text()
    assert "Controller: ntsmc (NTSMCParams)" in c
    assert "static void fara_dynamics(const double *q, const double *qd, double *d)" in c
    assert "malloc" not in c and "printf" not in c
