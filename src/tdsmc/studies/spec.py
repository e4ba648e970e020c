"""The study file: a base scenario, a list of controllers and the factors to vary (TOML).

::

    [study]
    scenario = "paper"            # a bundled name, or a path relative to this file
    controllers = ["proposed", "ntsmc", "nftsmc", "gntsmc"]
    samples = 250                 # random mode: conditions; grid mode: repetitions per point
    seed = 1
    mode = "random"               # or "grid"

    [overrides]                   # optional: fixed changes to the base scenario
    "time.duration_s" = 2.5

    [[factor]]
    path = "time.sample_time_s"   # a dotted scenario field path
    distribution = "loguniform"   # uniform (low, high), normal (mean, std),
    low = 5e-4                    # loguniform (low, high), choice (values)
    high = 5e-3

    [[factor]]
    path = "controllers.proposed.m7"   # a controller field: controllers.<name>.<field>[.<i>]
    distribution = "uniform"           # applies to that controller's runs only
    low = 1.0
    high = 6.0

Every problem is reported at once, one line each, as ``<field>: got <value>; expected <what>``
(:class:`StudyError`, a :class:`~tdsmc.scenario.ScenarioError`), prefixed by the file name.
"""

from __future__ import annotations

import hashlib
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..scenario import MAX_NESTING, Scenario, ScenarioError, load_scenario
from ..scenario.errors import _did_you_mean, _Expect, _show

__all__ = [
    "Factor",
    "Study",
    "StudyError",
    "apply_controller_fields",
    "controller_path",
    "load_study",
    "parse_study",
    "split_values",
]

DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice")
#: the parameters each distribution takes (grid mode: ``values`` only)
_PARAMS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "loguniform": ("low", "high"),
    "choice": ("values",),
}
_PATH_RE = re.compile(r"^[a-z_][a-z0-9_]*(\.([a-z_][a-z0-9_]*|[0-9]+))*$")
#: controllers.<name>.<field>[.<index>]: a controller's fields may have capitals (J_bar, dW_bar)
_CONTROLLER_PATH_RE = re.compile(r"^controllers\.[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*(\.[0-9]+)?$")
MAX_RUNS = 1_000_000


class StudyError(ScenarioError):
    """An invalid study file; ``problems`` holds one line per problem."""


class _M(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


_Num = Annotated[float, Field(allow_inf_nan=False), _Expect("a finite number")]


class StudySection(_M):
    scenario: Annotated[str, Field(min_length=1), _Expect("a scenario name or a path")] = "paper"
    controllers: Annotated[
        list[str], Field(min_length=1), _Expect("a non-empty list of controller names")
    ]
    samples: Annotated[int, Field(ge=1, le=MAX_RUNS), _Expect(f"an integer in 1..{MAX_RUNS}")] = 1
    seed: Annotated[int, Field(ge=0, lt=2**63), _Expect("an integer >= 0 and < 2**63")] = 0
    mode: Annotated[Literal["random", "grid"], _Expect("'random' or 'grid'")] = "random"


#: the prefix of a controller field's path: ``controllers.<name>.<field>[.<index>]``
CONTROLLER_PREFIX = "controllers."


def controller_path(path: str) -> tuple[str, str] | None:
    """``"controllers.proposed.m7"`` -> ``("proposed", "m7")``, ``"controllers.proposed.J_bar.1"``
    -> ``("proposed", "J_bar.1")``; None for a scenario path."""
    if not path.startswith(CONTROLLER_PREFIX):
        return None
    parts = path.split(".", 2)
    return (parts[1], parts[2]) if len(parts) == 3 else (parts[1] if len(parts) > 1 else "", "")


def split_values(values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """Factor values -> ``(scenario values, {controller: {field path: value}})``."""
    scen: dict[str, Any] = {}
    ctrl: dict[str, dict[str, Any]] = {}
    for k, v in values.items():
        cp = controller_path(k)
        if cp is None:
            scen[k] = v
        else:
            ctrl.setdefault(cp[0], {})[cp[1]] = v
    return scen, ctrl


def apply_controller_fields(params, fields: dict[str, Any], n_dof: int):
    """A validated copy of the controller parameters ``params`` with ``fields`` set
    (``{"m7": 4.0, "J_bar.1": 0.3}``; an index sets one joint's entry, a scalar gain being
    first broadcast to every joint). Raises :class:`~tdsmc.controllers.ControllerError` with
    every problem (unknown field, index out of range, a value the class refuses)."""
    from ..controllers import ControllerError

    if not fields:
        return params
    cls = type(params)
    data = params.model_dump(mode="python")
    problems = []
    for key, value in fields.items():
        name, _, index = key.partition(".")
        if name not in cls.model_fields:
            problems.append(f"{cls.__name__}.{name}: unknown parameter; expected one of "
                            f"{', '.join(cls.model_fields)}"
                            f"{_did_you_mean(name, list(cls.model_fields))}")  # fmt: skip
            continue
        if not index:
            data[name] = value
            continue
        cur = data[name]
        vec = list(cur) if isinstance(cur, (list, tuple)) else [cur] * n_dof
        if not isinstance(cur, (list, tuple, int, float)) or isinstance(cur, bool):
            problems.append(f"{cls.__name__}.{name}.{index}: {name} is not a per-joint "
                            "parameter; expected the path without an index")  # fmt: skip
            continue
        i = int(index)
        if not i < len(vec):
            problems.append(f"{cls.__name__}.{name}.{index}: index {i} out of range; expected "
                            f"0..{len(vec) - 1} (one entry per joint)")  # fmt: skip
            continue
        vec[i] = value
        data[name] = tuple(vec)
    if problems:
        raise ControllerError("\n".join(problems))
    return cls(**data)


class Factor(_M):
    path: Annotated[
        str,
        _Expect("a dotted scenario field path such as 'time.sample_time_s', or a controller "
                "field such as 'controllers.proposed.m7'"),  # fmt: skip
    ]
    distribution: Annotated[
        Literal["uniform", "normal", "loguniform", "choice"] | None,
        _Expect("one of uniform, normal, loguniform, choice"),
    ] = None
    low: _Num | None = None
    high: _Num | None = None
    mean: _Num | None = None
    std: _Num | None = None
    values: Annotated[list[Any] | None, _Expect("a non-empty list of values")] = None


class StudyFile(_M):
    study: StudySection
    overrides: Annotated[dict[str, Any], _Expect("a table of dotted path = value")] = Field(
        default_factory=dict
    )
    factor: Annotated[list[Factor], _Expect("an array of [[factor]] tables")] = Field(
        default_factory=list
    )
    # read by tdsmc tune (validated there, tdsmc.tune.TuneSection); ignored by study run
    tune: Annotated[dict[str, Any] | None, _Expect("a [tune] table")] = None


class Study:
    """A validated study: the parsed file, its text and hash, and the base scenario (with the
    ``[overrides]`` applied). ``hash`` covers the file's text and the base scenario's TOML, so
    that a changed scenario file also counts as a different study."""

    def __init__(self, spec: StudyFile, text: str, base: Scenario, source: str | None):
        self.spec = spec
        #: fixed controller fields of ``[overrides]``: ``{controller: {field path: value}}``
        self.controller_overrides = split_values(_flatten(spec.overrides))[1]
        self.text = text
        self.base = base
        self.base_toml = base.to_toml()
        self.source = source
        h = hashlib.sha256()
        h.update(text.encode("utf-8"))
        h.update(b"\0")
        h.update(self.base_toml.encode("utf-8"))
        self.hash = h.hexdigest()

    @property
    def controllers(self) -> list[str]:
        return list(self.spec.study.controllers)

    @property
    def factors(self) -> list[Factor]:
        return list(self.spec.factor)

    @property
    def factor_paths(self) -> list[str]:
        return [f.path for f in self.spec.factor]

    @property
    def seed(self) -> int:
        return self.spec.study.seed

    @property
    def mode(self) -> str:
        return self.spec.study.mode

    @property
    def samples(self) -> int:
        return self.spec.study.samples


def _factor_problems(i: int, f: Factor, mode: str) -> tuple[list[str], list[Any]]:
    """Problems of factor ``i``'s parameters, and the values to try on the scenario."""
    where = f"factor[{i}]"
    out: list[str] = []
    if controller_path(f.path) is not None:
        if not _CONTROLLER_PATH_RE.match(f.path):
            out.append(f"{where}.path: got {_show(f.path)}; expected a controller field as "
                       "controllers.<name>.<field> or controllers.<name>.<field>.<joint index>, "
                       "such as 'controllers.proposed.m7'")  # fmt: skip
    elif not _PATH_RE.match(f.path):
        out.append(f"{where}.path: got {_show(f.path)}; expected a dotted path of lower-case "
                   "field names and 0-based indices, such as 'limits.tau_max.1'")  # fmt: skip
    elif f.path == "seed":
        out.append(f"{where}.path: got 'seed'; expected another field (each run's seed is "
                   "derived from [study] seed and the condition index)")  # fmt: skip
    elif f.path.split(".")[0] in ("name", "description"):
        out.append(f"{where}.path: got {_show(f.path)}; expected a field that changes the run")
    given = [k for k in ("low", "high", "mean", "std", "values") if getattr(f, k) is not None]
    if mode == "grid":
        if f.distribution is not None:
            out.append(f"{where}.distribution: got {_show(f.distribution)}; expected none in "
                       "grid mode (give values = [...])")  # fmt: skip
        need = ("values",)
    elif f.distribution is None:
        out.append(f"{where}.distribution: missing required key; expected one of "
                   f"{', '.join(DISTRIBUTIONS)} (random mode)")  # fmt: skip
        return out, []
    else:
        need = _PARAMS[f.distribution]
    for k in need:
        if getattr(f, k) is None:
            out.append(f"{where}.{k}: missing required key; expected it for "
                       f"{'grid mode' if mode == 'grid' else f.distribution}")  # fmt: skip
    for k in given:
        if k not in need:
            out.append(f"{where}.{k}: got {_show(getattr(f, k))}; expected no {k} for "
                       f"{'grid mode' if mode == 'grid' else f.distribution} "
                       f"(it takes {', '.join(need)})")  # fmt: skip
    if any(getattr(f, k) is None for k in need):
        return out, []
    trial: list[Any] = []
    if "values" in need:
        if not f.values:
            out.append(f"{where}.values: got []; expected a non-empty list of values")
        trial = list(f.values or [])
    elif f.distribution in ("uniform", "loguniform"):
        if not f.low < f.high:
            out.append(f"{where}.high: got {_show(f.high)}; expected more than low = {f.low!r}")
        if f.distribution == "loguniform" and not f.low > 0:
            out.append(f"{where}.low: got {_show(f.low)}; expected > 0 for loguniform")
        trial = [f.low, f.high]
    else:
        if not f.std > 0:
            out.append(f"{where}.std: got {_show(f.std)}; expected > 0")
        trial = [f.mean]
    return out, trial


def _too_deep(data: Any) -> str | None:
    """The dotted path of the first value nested deeper than :data:`MAX_NESTING` lists or
    tables (iterative: no recursion, whatever the depth), or None."""
    stack = [(data, "", 0)]
    while stack:
        node, where, depth = stack.pop()
        if isinstance(node, (dict, list)):
            if depth > MAX_NESTING:
                return where or "(the file)"
            items = node.items() if isinstance(node, dict) else enumerate(node)
            for k, v in items:
                if depth >= 3:  # name the key, not a path of 30 indices
                    sub = where
                elif isinstance(node, list):
                    sub = f"{where}[{k}]"
                else:
                    sub = f"{where}.{k}" if where else str(k)
                stack.append((v, sub, depth + 1))
    return None


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    """``{"time": {"duration_s": 2.5}}`` (unquoted dotted keys in TOML) -> ``{"time.duration_s":
    2.5}``, so that an override sets one field, never a whole section."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def parse_study(text: str, *, source: str | None = None, base_dir: Path | None = None) -> Study:
    """Validate study TOML text; raise one :class:`StudyError` with every problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError([f"invalid TOML: {exc}"], source=source) from None
    except RecursionError:  # as the scenario and parameter files
        raise StudyError(["invalid TOML: arrays or inline tables nested too deeply to parse"],
                         source=source) from None  # fmt: skip
    deep = _too_deep(data)
    if deep:
        raise StudyError([f"{deep}: lists or tables nested more than {MAX_NESTING} levels deep; "
                          "expected a value, a list of values or a table of them"],
                         source=source)  # fmt: skip
    try:
        spec = StudyFile.model_validate(data)
    except ValidationError as exc:
        raise StudyError(
            ScenarioError.from_validation_error(exc, StudyFile).problems, source=source
        ) from None
    from ..controllers import REGISTRY

    problems: list[str] = []
    s = spec.study
    for j, c in enumerate(s.controllers):
        if c not in REGISTRY:
            problems.append(f"study.controllers[{j}]: got {_show(c)}; expected one of "
                            f"{', '.join(REGISTRY)}{_did_you_mean(c, list(REGISTRY))}")  # fmt: skip
    dup = sorted({c for c in s.controllers if s.controllers.count(c) > 1})
    if dup:
        problems.append(f"study.controllers: got {_show(s.controllers)}; expected each name "
                        f"once ({', '.join(dup)} repeated)")  # fmt: skip
    paths = [f.path for f in spec.factor]
    for p in sorted({p for p in paths if paths.count(p) > 1}):
        problems.append(f"factor: path {p!r} given more than once; expected one factor per path")
    for p in _flatten(spec.overrides):
        if p in paths:
            problems.append(f"overrides.{p}: also a factor; expected either a fixed override or a factor")  # fmt: skip
    scen_overrides, ctrl_overrides = split_values(_flatten(spec.overrides))
    base = None
    name = s.scenario
    is_path = name.endswith(".toml") or "/" in name or "\\" in name
    try:
        if is_path and base_dir is not None and not Path(name).is_absolute():
            name = str(base_dir / name)
        base = load_scenario(name)
    except ScenarioError as exc:
        problems.extend(f"study.scenario: {p}" for p in exc.problems)
    if base is not None and scen_overrides:
        try:
            base = base.with_overrides(scen_overrides)
        except ScenarioError as exc:
            problems.extend(f"overrides: {p}" for p in exc.problems)
            base = None
    n_conditions = s.samples
    for i, f in enumerate(spec.factor):
        fp, trial = _factor_problems(i, f, s.mode)
        problems.extend(fp)
        if s.mode == "grid" and f.values:
            n_conditions *= len(f.values)
        if base is None or fp:
            continue
        cp = controller_path(f.path)
        if cp is not None:
            fixed = ctrl_overrides.get(cp[0], {})
            problems.extend(_controller_problems(f"factor[{i}]", f.path, trial, base, s.controllers,
                                                 fixed))  # fmt: skip
            continue
        for v in trial:
            try:
                base.replace(f.path, v)
            except ScenarioError as exc:
                problems.extend(f"factor[{i}] ({f.path} = {_show(v)}): {p}" for p in exc.problems)
                break
    for name, fields in ctrl_overrides.items():
        if base is None:
            break
        for key, v in fields.items():
            path = f"{CONTROLLER_PREFIX}{name}.{key}"
            if not _CONTROLLER_PATH_RE.match(path):
                problems.append(f"overrides.{path}: expected a controller field as "
                                "controllers.<name>.<field>[.<joint index>]")  # fmt: skip
                continue
            problems.extend(_controller_problems("overrides", path, [v], base, s.controllers,
                                                 {k: x for k, x in fields.items() if k != key}))  # fmt: skip
    if s.mode == "grid" and not spec.factor:
        problems.append("factor: no [[factor]] given; expected at least one in grid mode")
    if n_conditions * len(s.controllers) > MAX_RUNS:
        problems.append(f"study: {n_conditions} conditions x {len(s.controllers)} controllers; "
                        f"expected at most {MAX_RUNS} runs")  # fmt: skip
    if problems:
        raise StudyError(problems, source=source)
    return Study(spec, text, base, source)


def _controller_problems(where: str, path: str, trial: list[Any], base: Scenario,
                         controllers: list[str], fixed: dict[str, Any]) -> list[str]:  # fmt: skip
    """Problems of setting controller field ``path`` to each value of ``trial`` (with the fixed
    controller overrides ``fixed``) on the base scenario's controller (its default gains)."""
    from ..controllers import REGISTRY, ControllerError
    from ..sim import controller_for

    name, key = controller_path(path)
    if name not in controllers:
        known = f" (add {name!r} to study.controllers)" if name in REGISTRY else ""
        hint = known or _did_you_mean(name, list(controllers))
        return [f"{where}.path: got {_show(path)}; controller {name!r} is not in "
                f"study.controllers; expected one of {', '.join(controllers)}{hint}"]  # fmt: skip
    try:
        params = controller_for(base, name)
    except (ControllerError, ScenarioError) as exc:
        return [f"{where} ({path}): the base scenario's {name} controller: {exc}"]
    out: list[str] = []
    for v in trial:
        try:
            new = apply_controller_fields(params, {**fixed, key: v}, base.n_dof)
            controller_for(base, new)  # a proposed controller's J_bar: the TDE condition
        except (ControllerError, ScenarioError) as exc:
            out.extend(f"{where} ({path} = {_show(v)}): {line}" for line in str(exc).splitlines())
            break
    return out


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (paths in it are relative to its folder)."""
    p = Path(path)
    src = str(path)
    try:
        if p.is_dir():
            raise StudyError(["is a directory; expected a study .toml file"], source=src)
        if p.stat().st_size > (1 << 20):
            raise StudyError(["larger than 1 MiB; expected a study .toml file"], source=src)
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise StudyError(["no such file"], source=src) from None
    except UnicodeDecodeError:
        raise StudyError(["not UTF-8 text; expected a study .toml file"], source=src) from None
    except OSError as exc:
        raise StudyError([f"cannot read file: {exc.strerror or exc}"], source=src) from None
    return parse_study(text, source=src, base_dir=p.resolve().parent)
