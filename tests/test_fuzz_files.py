"""Fuzz the two other files a user writes: a controller-parameter file (``tdsmc simulate
--params``, ``tdsmc.load_params``) and a study file (``tdsmc study run``). A mutated file is a
list of edits of a valid one (set a key or a list entry to a value of any type, delete a key, add
an unknown one). Whatever the file, parsing either succeeds or raises the file's own error
(:class:`tdsmc.params.ParamsFileError`, :class:`tdsmc.studies.StudyError`) with one non-empty
line per problem, free of pydantic's internals; never another exception.

Bounded in CI by the hypothesis profile of tests/conftest.py.
"""

from __future__ import annotations

import datetime as dt
import tomllib

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tdsmc.controllers import REGISTRY
from tdsmc.params import ParamsFileError, dump_params, parse_params
from tdsmc.studies import StudyError, parse_study

STUDY = {
    "study": {"scenario": "paper", "controllers": ["proposed", "ntsmc"], "samples": 2,
              "seed": 3, "mode": "random"},
    "overrides": {"time.duration_s": 0.2, "metrics.rmse_window_s": [0.0, 0.2],
                  "sensors.encoder_counts_per_rev": 65536},
    "factor": [
        {"path": "uncertainty.inertia_scale", "distribution": "uniform", "low": 0.7, "high": 1.0},
        {"path": "controllers.ntsmc.kappa1", "distribution": "loguniform", "low": 5.0,
         "high": 30.0},
        {"path": "sensors.delay_samples", "distribution": "choice", "values": [0, 1]},
    ],
}  # fmt: skip

PARAMS = {name: tomllib.loads(dump_params(cls())) for name, cls in REGISTRY.items()}

leaf = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 2, 1000, 0.0, 1e-300, 0.5, 1e300, "", "paper", "proposed"]),
    st.text(max_size=10),
    st.booleans(),
    st.datetimes(min_value=dt.datetime(1, 1, 1), max_value=dt.datetime(9999, 1, 1)),
    st.lists(st.floats(-1e3, 1e3), max_size=5),
    st.lists(st.text(max_size=5), max_size=3),
    st.dictionaries(st.text(max_size=6), st.integers(-3, 3), max_size=3),
)


def _paths(node, prefix=()):
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _edit(data, edits):
    for kind, path, value in edits:
        node = data
        try:
            for p in path[:-1]:
                node = node[p]
            if kind == "set":
                node[path[-1]] = value
            elif kind == "delete":
                del node[path[-1]]
            elif isinstance(node, dict):  # add an unknown key beside the path's last one
                node[f"x_{value!s:.8}"] = 1
        except (KeyError, IndexError, TypeError):
            pass  # the path no longer exists after an earlier edit
    return data


def _edits(base):
    return st.lists(st.tuples(st.sampled_from(["set", "delete", "add"]),
                              st.sampled_from(_paths(base)), leaf),
                    min_size=1, max_size=4)  # fmt: skip


def _clean(err: ValueError) -> None:
    lines = str(err).splitlines()
    assert lines and all(ln.strip() for ln in lines), str(err)
    for bad in ("pydantic", "Traceback", "constrained-", "input_value"):
        assert bad not in str(err), str(err)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=_edits(STUDY))
def test_study_files(edits):
    data = _edit(tomllib.loads(tomli_w.dumps(STUDY)), edits)
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):
        return  # not writable as TOML (e.g. None): not a file a user can have
    try:
        parse_study(text, source="fuzz.toml")
    except StudyError as e:
        _clean(e)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(PARAMS)), data=st.data())
def test_params_files(name, data):
    base = PARAMS[name]
    edited = _edit(tomllib.loads(tomli_w.dumps(base)), data.draw(_edits(base)))
    try:
        text = tomli_w.dumps(edited)
    except (TypeError, ValueError):
        return
    try:
        parse_params(text, source="fuzz.toml")
    except ParamsFileError as e:
        _clean(e)
