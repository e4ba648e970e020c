"""Pinned behaviour of the scenario's error rendering (scenario/errors.py) and file reading
(scenario/files.py): the field paths, every problem at once, the exact text, and the file rules
(size bound on both sides, type, encoding, links, names) of ``load_scenario``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Optional, Union

import pytest
from pydantic import BaseModel, ConfigDict, ValidationError

from tdsmc.scenario import MAX_FILE_BYTES, Scenario, ScenarioError, load_scenario
from tdsmc.scenario import errors as E
from tdsmc.scenario import files as F


# ------------------------------------------------------------------------ errors.py helpers
def test_show_values_and_the_length_limit():
    assert E._show((1, 2)) == "[1, 2]"  # a tuple shown as the list TOML would write
    assert E._show("ab") == "'ab'"
    assert E._show(1.5) == "1.5"
    # exactly at the limit: shown whole; one character past it: cut, with the sizes
    s = "x" * 118  # repr adds the two quotes: 120 characters
    assert E._show(s) == repr(s)
    s = "x" * 119  # 121 characters
    out = E._show(s)
    assert out == repr(s)[:100] + "... (121 characters, 119 items)"
    long = list(range(100))
    out = E._show(long)
    assert out.startswith("[0, 1, 2") and out.endswith(f"... ({len(repr(long))} characters, 100 items)")
    assert len(out.split("...")[0]) == 100
    # a number's repr past the limit has no item count
    big = 10**130
    assert E._show(big) == repr(big)[:100] + f"... ({len(repr(big))} characters)"
    assert E._show("y" * 30, limit=20) == repr("y" * 30)[:0] + "... (32 characters, 30 items)"

    class M(BaseModel):
        a: int = 3

    assert E._show(M()) == "{'a': 3}"


def test_one_line_and_dotted_paths():
    assert E._one_line("a\nb\rc") == "a\\nb\\rc"
    assert E._one_line(5) == "5"
    assert E._dotted(("time", "duration_s")) == "time.duration_s"
    assert E._dotted(("limits", "tau_max", 2)) == "limits.tau_max.2"
    assert E._dotted(("limits", "a b")) == "limits.'a b'"
    assert E._dotted(()) == "<scenario>"


def test_did_you_mean_and_os_reason():
    assert E._did_you_mean("duration", ["duration_s", "sample_time_s"]) == " (did you mean 'duration_s'?)"
    assert E._did_you_mean("zzzz", ["duration_s"]) == ""
    assert E._did_you_mean(3, ["duration_s"]) == ""
    assert E._os_reason(OSError(13, "Permission denied")) == "Permission denied"
    assert E._os_reason(ValueError("embedded null byte")) == "embedded null byte"
    assert E._os_reason(ValueError()) == "ValueError"


def test_expect_and_problems_texts():
    assert repr(E._Expect("a number")) == "_Expect('a number')"
    p = E._Problems([(("a", 0), 1, "x"), (("b",), 2, "y")])
    assert str(p) == "a.0: x; b: y"
    assert p.problems[1] == (("b",), 2, "y")


def test_scenario_error_lines_and_source():
    e = ScenarioError(["a: bad\nline", "b: worse"], source="dir/f\n.toml")
    assert e.problems == ["a: bad\\nline", "b: worse"]
    assert e.source == "dir/f\\n.toml"
    # one line per problem, whatever the file name holds (the name with a newline was a
    # third line before the fix)
    assert str(e).splitlines() == ["dir/f\\n.toml: a: bad\\nline", "dir/f\\n.toml: b: worse"]
    e = ScenarioError(["only"])
    assert e.source is None and str(e) == "only"
    assert str(ScenarioError(["x"], source="")) == "x"


# ---------------------------------------------------------------- errors.py on a small schema
class _Inner(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    k: Annotated[float, E._Expect("a number > 0")] = 1.0
    v: list[Annotated[int, E._Expect("an integer joint index")]] = []


class _Root(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    inner: Optional[_Inner] = None  # noqa: UP045 (the Optional form is what is unwrapped)
    plain: int = 0
    pair: tuple[float, float] = (0.0, 1.0)
    need: int
    sub: Annotated[_Inner, E._Expect("an inner table")] = _Inner()
    window: tuple[Annotated[float, E._Expect("a start time")], float] = (0.0, 1.0)
    items: list[Annotated[_Inner, E._Expect("an item")]] = []
    either: Union[Annotated[int, E._Expect("an int")], str] = 0  # noqa: UP007


def _lines(data):
    with pytest.raises(ValidationError) as ei:
        _Root.model_validate(data)
    return ScenarioError.from_validation_error(ei.value, _Root, source="s.toml").problems


def test_rendering_follows_the_schema_through_optional_lists_and_tuples():
    lines = _lines({"inner": {"k": "x", "v": [1, "a"], "zz": 1}, "plain": "p", "pair": (1.0, "b")})
    assert lines == [
        "inner.k: got 'x'; expected a number > 0",
        "inner.v.1: got 'a'; expected an integer joint index",
        "inner.zz: unknown key 'zz' (allowed: k, v)",
        "plain: got 'p'; expected a valid integer",  # no _Expect: pydantic's words
        "pair.1: got 'b'; expected a valid number",  # a tuple's item: pydantic's words
        "need: missing required key; expected Field required",  # pydantic's msg
    ]


def test_rendering_of_a_table_given_a_value_and_unknown_top_keys():
    lines = _lines({"inner": 3, "need": 1, "other": 2})
    assert lines == [
        "inner: got 3; expected a table with keys k, v",
        "other: unknown key 'other' (allowed: inner, plain, pair, need, sub, window, items, either)",
    ]
    # a model without cross-field rules: the raw data changes nothing
    with pytest.raises(ValidationError) as ei:
        _Root.model_validate({"plain": "p"})
    lines = ScenarioError.from_validation_error(ei.value, _Root, data={"plain": "p"}).problems
    assert lines == ["plain: got 'p'; expected a valid integer",
                     "need: missing required key; expected Field required"]  # fmt: skip
    # a path the schema does not know (an extra key under a value): "?" for the allowed keys
    assert E._resolve(_Root, ("plain", "x")) == (None, None)
    assert E._resolve(_Root, ("nope",)) == (None, None)
    assert E._resolve(_Root, ("plain", 0)) == (None, None)
    assert E._resolve(_Root, ("inner",)) == (_Inner, "a table with keys k, v")
    assert E._resolve(_Root, ("inner", "v", 3)) == (None, "an integer joint index")
    assert E._resolve(_Root, ()) == (_Root, "a table with keys " + ", ".join(_Root.model_fields))
    # through an annotated model, an annotated tuple item; an index into a union is no path
    assert E._resolve(_Root, ("sub",)) == (_Inner, "an inner table")
    assert E._resolve(_Root, ("sub", "k")) == (None, "a number > 0")
    assert E._resolve(_Root, ("window", 1)) == (None, "a start time")
    assert E._resolve(_Root, ("pair", 1)) == (None, None)
    assert E._resolve(_Root, ("items", 2)) == (_Inner, "an item")
    assert E._resolve(_Root, ("items", 2, "k")) == (None, "a number > 0")
    assert E._resolve(_Root, ("either",)) == (None, None)
    assert E._resolve(_Root, ("either", 0)) == (None, None)
    err = {"loc": ("plain", "x"), "type": "extra_forbidden", "input": 1}
    assert E._describe_error(err, _Root) == ["plain.x: unknown key 'x' (allowed: ?)"]
    err = {"loc": ("inner", "k"), "type": "finite_number", "input": float("nan")}
    assert E._describe_error(err, _Root) == ["inner.k: got nan; expected a finite number"]
    err = {"loc": ("q",), "type": "value_error", "input": 1, "msg": "Value error, a thing"}
    assert E._describe_error(err, _Root) == ["q: got 1; expected a thing"]
    err = {"loc": ("q",), "type": "mystery", "input": 1}
    assert E._describe_error(err, _Root) == ["q: got 1; expected mystery"]
    prob = E._Problems([(("a", 1), 5, "at most 4"), ((), 0, "one")])
    err = {"loc": ("inner",), "type": "value_error", "input": {}, "ctx": {"error": prob}}
    assert E._describe_error(err, _Root) == ["inner.a.1: got 5; expected at most 4",
                                             "inner: got 0; expected one"]  # fmt: skip
    # a value_error whose ctx error is not _Problems: the usual line
    err = {"loc": ("q",), "type": "value_error", "input": 1, "ctx": {"error": ValueError("x")},
           "msg": "Value error, x"}  # fmt: skip
    assert E._describe_error(err, _Root) == ["q: got 1; expected x"]


#: a section's own rule between its fields, with another field of the same section invalid
#: (pydantic then skips the section's validator; the scenario's cross-field pass applies it):
#: (data, the invalid neighbour's key, the problems)
SECTION_RULES_WITH_A_BAD_NEIGHBOUR = [
    ({"time": {"sample_time_s": 30, "substeps": 0}}, "substeps",
     ["time.substeps: got 0; expected an integer in 1..1000",
      "time.sample_time_s: got 30; expected a number <= time.duration_s (20.0)"]),
    ({"metrics": {"rmse_window_s": [5, 1], "convergence_tol_rad": -1}}, "convergence_tol_rad",
     ["metrics.convergence_tol_rad: got -1; expected a number > 0",
      "metrics.rmse_window_s: got [5, 1]; expected [start, end] with 0 <= start < end"]),
    ({"uncertainty": {"payload_added_at_s": 5.0, "payload_inertia_kgm2": [-1, 0, 0]}},
     "payload_inertia_kgm2",
     ["uncertainty.payload_inertia_kgm2.0: got -1; expected a number >= 0",
      "uncertainty.payload_added_at_s: got 5.0; expected 0 when there is no payload "
      "(uncertainty.payload_kg = 0): nothing would be added"]),
    ({"robot": {"model": "pandaa", "end_effector": 5}}, "end_effector",
     ["robot.end_effector: got 5; expected a frame name",
      "robot.model: got 'pandaa'; expected one of 'fara_at2', 'panda', 'ur5'"]),
    ({"robot": {"model": "panda", "urdf": "x.urdf", "elbow": 3}}, "elbow",
     ["robot.elbow: got 3; expected -1 or 1",
      "robot: got {'model': 'panda', 'urdf': 'x.urdf'}; expected exactly one of robot.model, "
      "robot.urdf, robot.mjcf"]),
    ({"robot": {"urdf": "x.urdf", "mjcf": "y.xml", "elbow": 3}}, "elbow",  # no model: none by default
     ["robot.elbow: got 3; expected -1 or 1",
      "robot: got {'urdf': 'x.urdf', 'mjcf': 'y.xml'}; expected exactly one of robot.model, "
      "robot.urdf, robot.mjcf"]),
]  # fmt: skip


@pytest.mark.parametrize(("data", "neighbour", "expected"), SECTION_RULES_WITH_A_BAD_NEIGHBOUR)
def test_a_section_rule_is_reported_when_a_neighbour_is_bad(data, neighbour, expected):
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict(data)
    got = ei.value.problems
    assert len(got) == len(expected)
    for g, e in zip(got, expected, strict=True):
        assert g.startswith(e)  # the model's message goes on with example-robot-data's names


@pytest.mark.parametrize(("data", "neighbour", "expected"), SECTION_RULES_WITH_A_BAD_NEIGHBOUR)
def test_a_section_rule_alone_is_reported_once(data, neighbour, expected):
    # the same rule with the neighbour valid: the section's validator reports it, the
    # cross-field pass does not repeat it
    section = next(iter(data))
    alone = {section: {k: v for k, v in data[section].items() if k != neighbour}}
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict(alone)
    assert len(ei.value.problems) == 1
    assert ei.value.problems[0].split(": got ")[0] == expected[1].split(": got ")[0]


def test_a_section_counts_as_given_by_its_keys_or_its_set_fields():
    from tdsmc.scenario.cross import _given
    from tdsmc.scenario.sections import LimitsSection

    assert _given({"tau_max": [1.0]}, "tau_max") and not _given({"x": 1}, "tau_max")
    assert not _given({}, "tau_max") and not _given(None, "tau_max")
    assert not _given(["tau_max"], "tau_max")  # a list is not a table
    assert _given(LimitsSection(tau_max=(1.0,)), "tau_max")
    assert not _given(LimitsSection(), "tau_max")  # its default is not the user's


def test_locked_joints_are_not_judged_as_the_closed_form():
    # the closed form with joints locked is refused (load its URDF); its per-joint fields are
    # not judged against the 3 joints of the closed form meanwhile
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict({"robot": {"model": "fara_at2", "locked_joints": ["j1"]},
                            "friction": {"viscous": [1.0, 1.0]}, "time": {"substeps": 0}})  # fmt: skip
    assert ei.value.problems[0].startswith("time.substeps: got 0")
    assert not any("a list of 3 numbers" in p for p in ei.value.problems)


def test_scenario_all_problems_at_once_with_the_cross_field_rules():
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict(
            {"time": {"duration_s": -1, "bogus": 2}, "limits": {"tau_max": [1, 2]},
             "metrics": {"rmse_window_s": [5, 1]}},
            source="f.toml",
        )  # fmt: skip
    e = ei.value
    assert e.source == "f.toml"
    assert e.problems == [
        "time.duration_s: got -1; expected a number > 0",
        "time.bogus: unknown key 'bogus' (allowed: duration_s, sample_time_s, substeps)",
        "metrics.rmse_window_s: got [5.0, 1.0]; expected [start, end] with 0 <= start < end",
        "limits.tau_max: got [1, 2]; expected a list of 3 numbers (one per joint of fara_at2)",
    ]
    assert str(e) == "\n".join("f.toml: " + p for p in e.problems)
    # the cross-field rules alone (every field valid): from the raw data too
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict({"time": {"sample_time_s": 0.001, "duration_s": 1e9}})
    assert ei.value.problems == [
        "time.sample_time_s: got 0.001; expected at most 100000000 samples over "
        "time.duration_s (1000000000.0); it gives 1000000000001"
    ]


def test_from_validation_error_without_raw_data_has_only_pydantic_lines():
    with pytest.raises(ValidationError) as ei:
        Scenario.model_validate({"time": {"duration_s": -1}, "limits": {"tau_max": [1, 2]}})
    a = ScenarioError.from_validation_error(ei.value, Scenario).problems
    b = ScenarioError.from_validation_error(
        ei.value, Scenario, data={"time": {"duration_s": -1}, "limits": {"tau_max": [1, 2]}}
    ).problems
    assert a == ["time.duration_s: got -1; expected a number > 0"]
    assert b[: len(a)] == a and len(b) == len(a) + 1 and b[-1].startswith("limits.tau_max: got [1, 2]")
    c = ScenarioError.from_validation_error(ei.value, Scenario, data=[1]).problems
    assert c == a  # raw data that is not a table: no cross-field rules


# ------------------------------------------------------------------------------ files.py
def _err(arg, **kw):
    with pytest.raises(ScenarioError) as ei:
        load_scenario(arg, **kw)
    return ei.value


def test_names_and_paths():
    assert F._is_path(Path("paper"))
    assert F._is_path("a/b") and F._is_path("a\\b") and F._is_path("x.toml")
    assert not F._is_path("paper")
    assert F.scenario_dir() == Path(F.__file__).resolve().parent.parent / "scenarios"
    assert F.available_scenarios() == sorted(p.stem for p in F.scenario_dir().glob("*.toml"))
    assert "paper" in F.available_scenarios()
    assert load_scenario("paper") == Scenario()
    e = _err("papr")
    names = ", ".join(F.available_scenarios())
    assert e.problems == [f"unknown scenario 'papr' (shipped: {names}); pass a path to a .toml "
                          "file for your own"]  # fmt: skip
    assert e.source is None
    e = _err(3)
    assert e.problems == [f"scenario: got 3; expected a shipped name ({names}) or a path to a "
                          ".toml file"]  # fmt: skip


def test_missing_directory_and_not_regular(tmp_path):
    e = _err(tmp_path / "none.toml")
    assert e.problems == ["no such file"] and e.source == str(tmp_path / "none.toml")
    e = _err(tmp_path)
    assert e.problems == ["is a directory; expected a .toml file"]
    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    e = _err(fifo)
    assert e.problems == ["not a regular file; expected a .toml file"]
    e = _err(str(tmp_path) + "/a\0b.toml")
    assert e.problems == ["cannot read file: embedded null byte"]


def test_size_bound_both_sides(tmp_path):
    body = b"[time]\nsubsteps = 3\n"
    at = tmp_path / "at.toml"
    at.write_bytes(body + b"#" * (MAX_FILE_BYTES - len(body) - 1) + b"\n")
    assert at.stat().st_size == MAX_FILE_BYTES
    assert load_scenario(at).time.substeps == 3
    past = tmp_path / "past.toml"
    past.write_bytes(body + b"#" * (MAX_FILE_BYTES - len(body)) + b"\n")
    e = _err(past)
    assert e.problems == [
        f"file of {MAX_FILE_BYTES + 1} bytes; a scenario file is at most {MAX_FILE_BYTES} bytes "
        "(tdsmc.scenario.MAX_FILE_BYTES)"
    ]


def test_a_file_that_grows_between_stat_and_read(tmp_path, monkeypatch):
    """The bound holds on what is read, not only on what stat said (a file that grows)."""
    p = tmp_path / "g.toml"
    p.write_bytes(b"[time]\nsubsteps = 3\n")
    real_read = F.Path.open

    def grown(self, *a, **k):
        f = real_read(self, *a, **k)

        class _F:
            def __enter__(s):
                return s

            def __exit__(s, *x):
                f.close()

            def read(s, n):
                return b"#" * n

        return _F()

    monkeypatch.setattr(F.Path, "open", grown)
    e = _err(p)
    assert e.problems == [f"file larger than {MAX_FILE_BYTES} bytes (tdsmc.scenario.MAX_FILE_BYTES)"]


def test_unreadable_encoding_empty_and_robot_rules(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_bytes(b"[time]\nsubsteps = 3 # \xff\n")
    assert _err(p).problems == ["invalid TOML: not UTF-8 (byte offset 22)"]
    p = tmp_path / "empty.toml"
    p.write_text("# only a comment\n")
    e = _err(p)
    assert e.problems[0].startswith("the file sets no field; a scenario file changes at least")
    p = tmp_path / "r.toml"
    p.write_text('[robot]\nmodel = "fara_at2"\n')
    e = _err(p, robot="panda")
    assert e.problems == ["robot: got {'model': 'fara_at2'} in the file and 'panda' besides; "
                          "expected one of them"]  # fmt: skip
    p = tmp_path / "lim.toml"
    p.write_text("[time]\nsubsteps = 4\n")
    sc = load_scenario(p, robot="panda")
    assert sc.robot.model == "panda" and sc.time.substeps == 4
    if os.geteuid() != 0:
        q = tmp_path / "noperm.toml"
        q.write_text("[time]\nsubsteps = 3\n")
        q.chmod(0)
        assert _err(q).problems == ["cannot read file: Permission denied"]


def test_names_of_partial_files_and_links(tmp_path):
    p = tmp_path / "ts.toml"
    p.write_text("[time]\nsubsteps = 2\n")
    assert load_scenario(p).name == "ts"
    assert load_scenario(str(p)).name == "ts"
    p2 = tmp_path / "paper.toml"
    p2.write_text("[time]\nsubsteps = 2\n")
    assert load_scenario(p2).name == "paper+overrides"
    p3 = tmp_path / "named.toml"
    p3.write_text('name = "mine"\n[time]\nsubsteps = 2\n')
    assert load_scenario(p3).name == "mine"
    # a link to a file is read (its name is the link's); a dangling link is no such file
    ln = tmp_path / "link.toml"
    ln.symlink_to(p)
    assert load_scenario(ln).name == "link" and load_scenario(ln).time.substeps == 2
    dang = tmp_path / "dang.toml"
    dang.symlink_to(tmp_path / "nowhere.toml")
    assert _err(dang).problems == ["no such file"]
    # a problem in the file is prefixed by the file
    bad = tmp_path / "b.toml"
    bad.write_text("[time]\nduration_s = -1\n")
    e = _err(bad)
    assert e.source == str(bad) and str(e) == f"{bad}: time.duration_s: got -1; expected a number > 0"
