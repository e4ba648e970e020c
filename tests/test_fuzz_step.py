"""Fuzzing the real-time step (``make_step``'s function and ``params.step``) with hypothesis.

Every argument is drawn valid or mutated: wrong shapes, dtypes (int, float32, bool, complex,
object, str), non-arrays (None, strings, dicts, ragged lists), non-finite and huge values; the
step's own arguments (``sample_time``, ``tau_max``, ``returns``) too; for every controller of
``tdsmc.controllers.REGISTRY`` and 1 to 3 joints. Each call must either return finite arrays of
the right shapes (the applied torque within ``tau_max``) or raise one of our clean errors (a
``ControllerError``, i.e. a ``ValueError``) whose message starts by naming the argument; the
caller's state is never modified. A bounded batch also runs in a subprocess, so that a crash of
compiled code (a signal) is a test failure, not a dead pytest. The number of examples comes from
the hypothesis profile (``tests/conftest.py``; ``scripts/fuzz.py --examples N`` for long runs).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import tdsmc
from tdsmc.controllers import REGISTRY, ControllerError, ProposedParams

SRC = str(Path(tdsmc.__file__).resolve().parents[1])
ARGS = ("state", "t", "q", "qd", "ref", "ref[0]", "ref[1]", "ref[2]", "M0", "h0")

any_float = st.floats(allow_nan=True, allow_infinity=True)
good_float = st.floats(-3.0, 3.0)
#: mostly moderate, sometimes anything (NaN, inf, 1e308, subnormals)
some_float = st.one_of(good_float, good_float, good_float, any_float)


def params_for(name: str, n: int):
    if issubclass(REGISTRY[name], ProposedParams):  # proposed and the laws of docs/adaptive.md
        return REGISTRY[name](J_bar=tuple(np.linspace(0.2, 0.4, n)))
    return REGISTRY[name]()


def bad_value(shape):
    """Anything but a good float64 array of ``shape``."""
    wrong_shape = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5).filter(
        lambda s: s != shape
    )
    dtypes = st.sampled_from(["i8", "i1", "u1", "f4", "f2", "?", "c16", "O", "U3", "M8[s]"])
    return st.one_of(
        hnp.arrays(np.float64, shape, elements=any_float),  # non-finite, huge
        hnp.arrays(np.float64, wrong_shape, elements=good_float),
        dtypes.flatmap(lambda d: hnp.arrays(np.dtype(d), shape)),
        st.none(),
        st.text(max_size=4),
        st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
        st.lists(st.one_of(good_float, st.text(max_size=1), st.none()), max_size=5),
        st.lists(st.lists(good_float, max_size=3), max_size=3),  # nested, maybe ragged
        any_float,
        st.booleans(),
        st.complex_numbers(allow_nan=True),
    )


def _as_float32(a):
    with np.errstate(over="ignore"):
        return a.astype("f4")


def arg(shape, p_bad=0.15):
    """A good float64 array of ``shape`` (moderate or occasionally extreme values), a list or an
    int array of it, or (with probability about ``p_bad``) a bad value."""
    good = hnp.arrays(np.float64, shape, elements=some_float)
    as_other = st.one_of(good.map(lambda a: a.tolist()), good.map(_as_float32))
    ints = hnp.arrays(np.int64, shape, elements=st.integers(-3, 3))
    n_good = max(1, round((1 - p_bad) / p_bad))
    return st.one_of(*([good] * n_good), as_other, ints, bad_value(shape))


@st.composite
def step_case(draw):
    name = draw(st.sampled_from(list(REGISTRY)))
    n = draw(st.integers(1, 3))
    ctrl = params_for(name, n)
    n_state = ctrl.state_size(n)
    make_kw = {
        "sample_time": draw(st.one_of(*[st.just(1e-3)] * 6, st.floats(), st.integers(-1, 2),
                                      st.none(), st.text(max_size=2))),
        "tau_max": draw(st.one_of(
            st.none(), st.floats(1.0, 100.0), st.just(np.inf),
            hnp.arrays(np.float64, (n,), elements=st.floats(0.5, np.inf)),
            *[hnp.arrays(np.float64, (n,), elements=st.floats(0.5, 100.0))] * 4,
            bad_value((n,)),
        )),
        "returns": draw(st.one_of(*[st.sampled_from(["applied", "commanded"])] * 8,
                                  st.text(max_size=3))),
    }  # fmt: skip
    ref = draw(
        st.one_of(
            *[st.tuples(arg((n,)), arg((n,)), arg((n,)))] * 6,
            hnp.arrays(np.float64, (3, n), elements=some_float),
            st.lists(arg((n,)), min_size=0, max_size=4),
            bad_value((3, n)),
        )
    )
    call = {
        "state": draw(st.one_of(*[st.just(ctrl.init(n))] * 4, arg((n_state,)))),
        "t": draw(st.one_of(*[st.floats(0.0, 20.0)] * 6, st.integers(0, 5), bad_value(()))),
        "q": draw(arg((n,))),
        "qd": draw(arg((n,))),
        "ref": ref,
        "M0": draw(st.one_of(st.none(), arg((n, n)))),
        "h0": draw(st.one_of(st.none(), arg((n,)))),
    }
    warmup = draw(st.integers(0, 3))  # samples before the fuzzed one (TDE history, t = 0 branch)
    api = draw(st.sampled_from(["make_step", "step"]))
    return name, n, ctrl, make_kw, call, warmup, api


def _run(ctrl, n, make_kw, call, warmup, api):
    """The fuzzed call after ``warmup`` good samples; the state first called with is returned
    too, to check that it is not modified."""
    s0 = call["state"]
    if isinstance(s0, np.ndarray) and s0.dtype == np.float64:
        if s0.shape == (ctrl.state_size(n),) and not s0.any():
            good = ctrl.make_step(n)
            model = {"M0": np.eye(n), "h0": np.zeros(n)}
            s = call["state"]
            for k in range(warmup):
                z = np.full(n, 0.01 * (k + 1))
                _, s = good(s, k * 1e-3, z, z, (z, z, z), **model)
            call = {**call, "state": s}
    before = call["state"].copy() if isinstance(call["state"], np.ndarray) else None
    if api == "make_step":
        step = ctrl.make_step(n, **make_kw)
        out = step(**call)
    else:
        out = ctrl.step(**call, **make_kw)
    return out, call["state"], before


def check_case(case):
    name, n, ctrl, make_kw, call, warmup, api = case
    try:
        (tau, new_state), state, before = _run(ctrl, n, make_kw, call, warmup, api)
    except ControllerError as e:  # our clean error: names the argument first
        msg = str(e)
        assert isinstance(e, ValueError)
        first = msg.splitlines()[0]
        names = (*ARGS, "M0 and h0", "tau", "new_state")
        assert first.startswith(tuple(f"{a}: " for a in names)) or (
            f"{type(ctrl).__name__}.make_step." in first
        ), msg
        assert "got" in first or "not finite" in first, msg
        return
    assert isinstance(tau, np.ndarray) and tau.shape == (n,) and tau.dtype == np.float64
    assert new_state.shape == (ctrl.state_size(n),) and new_state.dtype == np.float64
    assert np.isfinite(tau).all() and np.isfinite(new_state).all()
    if make_kw["returns"] == "applied" and make_kw["tau_max"] is not None:
        lim = np.broadcast_to(np.asarray(make_kw["tau_max"], dtype=float), (n,))
        assert (np.abs(tau) <= lim).all()
    if before is not None:
        assert np.array_equal(state, before, equal_nan=True)  # the step is pure


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(step_case())
def test_step_fuzz(case):
    check_case(case)


def test_fuzz_batch_in_a_subprocess():
    """The same fuzz test, a bounded batch, in a fresh interpreter: a signal (a crash in
    compiled code) fails this test with the signal's number instead of killing pytest."""
    # always the bounded profile (the long run's examples are run in-process by test_step_fuzz)
    env = {**os.environ, "PYTHONPATH": SRC, "HYPOTHESIS_PROFILE": "ci"}
    env.pop("TDSMC_FUZZ_EXAMPLES", None)
    here = Path(__file__).resolve()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
         f"{here}::test_step_fuzz"],
        capture_output=True, text=True, env=env, cwd=here.parents[1], timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, (
        f"fuzz batch failed: return code {proc.returncode}"
        f"{f' (signal {-proc.returncode})' if proc.returncode < 0 else ''}\n"
        f"{proc.stdout[-3000:]}\n{proc.stderr[-2000:]}"
    )
