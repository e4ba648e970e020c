"""Fuzz the scenario files: mutate ``scenarios/paper.toml`` and check every outcome is clean.

A mutated file is a list of edits of the paper's data (set a field or a vector entry to a value of
any type or size, scale it, delete or add keys, resize vectors; or, for half the examples, small
in-range changes of its numbers, which mostly pass and get simulated) followed, sometimes, by an edit of
its bytes (another encoding, stray bytes, a duplicated or deleted line, a value nested hundreds
of levels deep, a truncated or oversized file). The base is the paper's scenario shortened to
0.2 s, so that the scenarios that pass run quickly.

Whatever the file, :func:`tdsmc.preflight` either raises a :class:`ScenarioError` whose every line
names a field (or the file) -- and names the edited field when the edit gave it a value of the
wrong type -- or passes, and then the run returns a Result with status ok, diverged or
nonfinite and strict-JSON metrics. Never another exception, never a signal.

Bounded in CI (the ``ci`` hypothesis profile, tests/conftest.py); ``scripts/fuzz.py --examples N``
for the long run.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import tomllib

import tomli_w
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tdsmc import Scenario, ScenarioError, preflight, simulate
from tdsmc.controllers import REGISTRY
from tdsmc.scenario import scenario_dir

PAPER_DATA = tomllib.loads((scenario_dir() / "paper.toml").read_text())
BASE = json.loads(json.dumps(PAPER_DATA))
BASE["time"]["duration_s"] = 0.2
BASE["metrics"]["rmse_window_s"] = [0.0, 0.2]
BASE["name"] = "fuzz"

SECTIONS = list(Scenario.model_fields)
FIELDS = {f"{sec}.{k}" for sec, v in BASE.items() if isinstance(v, dict) for k in v} | {
    k for k, v in BASE.items() if not isinstance(v, dict)
}


def _paths(node, prefix=()):
    """Every path into the base data: tables, keys, list entries."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


PATHS = _paths(BASE)


def _get(node, path):
    for p in path:
        node = node[p]
    return node


LIST_PATHS = [p for p in PATHS if isinstance(_get(BASE, p), list)]
NUMBER_PATHS = [
    p
    for p in PATHS
    if isinstance(_get(BASE, p), (int, float)) and not isinstance(_get(BASE, p), bool)
]

leaf_values = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 2, 3, 1000, 1001, 0.0, -0.0, 1e-300, 1e-9, 0.5, 1e300, 2**63 - 1]),
    st.text(max_size=12),
    st.booleans(),
    st.datetimes(min_value=dt.datetime(1, 1, 1), max_value=dt.datetime(9999, 1, 1)),
    st.lists(st.floats(-1e3, 1e3), max_size=6),
    st.lists(st.integers(-5, 5), max_size=6),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=2, max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(-3, 3), max_size=3),
)

op = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(PATHS), leaf_values),
    st.tuples(
        st.just("scale"),
        st.sampled_from(PATHS),
        st.sampled_from([0.0, -1.0, 0.5, 0.9, 1.1, 2.0, 10.0, 1e3, 1e6, 1e-6, 1e300]),
    ),  # fmt: skip
    st.tuples(st.just("delete"), st.sampled_from(PATHS), st.none()),
    st.tuples(
        st.just("add"),
        st.sampled_from([(), *[(s,) for s in BASE if isinstance(BASE[s], dict)]]),
        st.tuples(st.text(min_size=1, max_size=8), leaf_values),
    ),  # fmt: skip
    st.tuples(st.just("resize"), st.sampled_from(LIST_PATHS), st.integers(0, 1200)),
)

# small in-range changes: most such scenarios pass and are simulated
jitter = st.tuples(st.just("scale"), st.sampled_from(NUMBER_PATHS), st.floats(0.8, 1.25))

text_op = st.one_of(
    st.just(("none", None)),
    st.tuples(st.sampled_from(["utf-16", "utf-32", "latin-1-e9", "bom"]), st.none()),
    st.tuples(st.just("bytes"), st.binary(min_size=1, max_size=8)),
    st.tuples(st.just("dup_line"), st.integers(0, 200)),
    st.tuples(st.just("del_line"), st.integers(0, 200)),
    st.tuples(st.just("truncate"), st.integers(0, 5000)),
    st.tuples(st.just("nest"), st.integers(1, 700)),
    st.tuples(st.just("huge"), st.none()),
)


def _apply(data, kind, path, arg):
    """Apply one edit in place; paths that no longer exist are skipped."""
    try:
        parent = _get(data, path[:-1]) if path else None
        if kind == "add":
            target = _get(data, path)
            if isinstance(target, dict):
                target[arg[0]] = arg[1]
            return
        if not path:
            return
        key = path[-1]
        if isinstance(parent, list) and not (isinstance(key, int) and key < len(parent)):
            return
        if isinstance(parent, dict) and key not in parent:
            return
        if kind == "set":
            parent[key] = arg
        elif kind == "scale":
            v = parent[key]
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                parent[key] = v * arg
        elif kind == "delete":
            del parent[key]
        elif kind == "resize":
            v = parent[key]
            if isinstance(v, list) and v:
                parent[key] = (v * (arg // len(v) + 1))[:arg]
    except (KeyError, IndexError, TypeError):
        return


def _text_edit(text: str, kind, arg) -> bytes:
    if kind == "utf-16":
        return text.encode("utf-16")
    if kind == "utf-32":
        return text.encode("utf-32")
    if kind == "latin-1-e9":
        return (text + "\n# caf\xe9\n").encode("latin-1", errors="replace")
    if kind == "bom":
        return b"\xef\xbb\xbf" + text.encode()
    raw = text.encode()
    if kind == "bytes":
        i = len(raw) // 2
        return raw[:i] + arg + raw[i:]
    lines = text.splitlines(keepends=True)
    if kind == "dup_line" and lines:
        i = arg % len(lines)
        return "".join(lines[: i + 1] + [lines[i]] + lines[i + 1 :]).encode()
    if kind == "del_line" and lines:
        i = arg % len(lines)
        return "".join(lines[:i] + lines[i + 1 :]).encode()
    if kind == "truncate":
        return raw[:arg]
    if kind == "nest":
        return text.replace("seed = 0", f"seed = {'[' * arg}0{']' * arg}").encode()
    if kind == "huge":
        return raw + b"# " + b"x" * (1 << 20) + b"\n"
    return raw


FILE_LEVEL = ("invalid TOML", "not UTF-8", "sets no field", "a scenario file is at most")


def _names_a_field(problem: str) -> bool:
    if any(w in problem for w in FILE_LEVEL):
        return True
    head = problem.split(":", 1)[0]
    if "unknown key" in problem:
        return True
    return (
        head in FIELDS
        or any(head.startswith(f + ".") for f in FIELDS)
        or head in SECTIONS
        or (head in ("substeps", "<scenario>"))
    )


def _wrong_type(path, value) -> bool:
    """An edit that gives a numeric field a value no number field accepts."""
    if not path or path[0] in ("name", "description", "robot"):
        return False
    base = _get(BASE, path)
    if isinstance(base, bool) or not isinstance(base, (int, float)):
        return False
    return isinstance(value, (str, bool, dt.datetime, dict, list))


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(
    ops=st.one_of(st.lists(op, min_size=1, max_size=3), st.lists(jitter, min_size=1, max_size=4)),
    edit=text_op,
    controller=st.sampled_from(sorted(REGISTRY)),
    plant=st.sampled_from(["closed-form", "closed-form", "closed-form", "mujoco"]),
)
def test_fuzz_scenario_file(tmp_path_factory, ops, edit, controller, plant):
    data = json.loads(json.dumps(BASE))
    for kind, path, arg in ops:
        _apply(data, kind, path, arg)
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):  # not representable in TOML: nothing to test
        event("not representable in TOML")
        return
    raw = _text_edit(text, *edit)
    path = tmp_path_factory.mktemp("fuzz") / "mutant.toml"
    path.write_bytes(raw)
    try:
        pf = preflight(str(path), controller, plant)
    except ScenarioError as exc:
        event("rejected by preflight")
        assert exc.problems, "an error without problems"
        for p in exc.problems:
            assert p and "\n" not in p
            assert _names_a_field(p), p
        kinds = [k for k, _, _ in ops]
        if edit[0] == "none" and kinds == ["set"] and _wrong_type(ops[0][1], ops[0][2]):
            dotted = ".".join(map(str, ops[0][1]))
            assert any(
                p.startswith(dotted.rsplit(".", 1)[0]) or dotted in p for p in exc.problems
            ), (
                dotted,
                exc.problems,
            )
        return
    sc = pf.scenario
    work = sc.n_steps * pf.substeps
    if work > (20_000 if plant == "mujoco" else 2_000_000):
        event("passed preflight; too long to simulate here")
        return  # valid, but too long a run for a fuzz example
    res = simulate(sc, controller, plant=plant)
    assert res.status in ("ok", "diverged", "nonfinite"), res.status
    event(f"simulated: {res.status}")
    m = res.metrics()
    json.dumps(m, allow_nan=False)  # strict JSON: raises on NaN/inf
    assert math.isfinite(res.wall_time_s)
