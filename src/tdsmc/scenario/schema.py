"""The scenario: one experiment as a frozen, validated model (:class:`Scenario`), its
cross-field rules, and how two scenarios differ.

``Scenario()`` is the paper's section-4 scenario. Building one checks every field (types,
ranges, finiteness) and the rules that relate fields to each other; for a robot other than the
paper's closed-form FARA AT2 it also loads the robot (:mod:`tdsmc.scenario.robot`, cached) to
fill in the fields the file leaves to the robot (its limits, a task inside them, friction and
disturbance scaled to it) and to check every per-joint field against its joints. Everything
that needs more than the robot's description (the reference path and its IK, the initial
state, the memory of a run, the controller, the plant, J_bar) is checked later, by
:func:`tdsmc.resolve.resolve` (``tdsmc check``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, Field, ValidationError, model_validator

from ..robots.fara_at2 import FaraAT2
from ..robots.ik import chain
from .cross import (
    _BAD,
    _Bad,
    _cross_problems,
    _get_path,
    _given,
    _joint_count_problems,
    _load_problem,
)
from .errors import ScenarioError, _Expect, _Problems, _show
from .fields import (
    _INT64_MAX,
    ROBOT_N_DOF,
    _int,
    _Model,
)
from .robot import (
    check_joint_task,
    load_robot_cached,
    missing_limits,
    robot_defaults,
    robot_section_of,
)
from .sections import (
    _PAPER_DESCRIPTION,
    ActuatorSection,
    DisturbanceSection,
    DivergenceSection,
    FrictionSection,
    InitialSection,
    JointReferenceSection,
    LimitsSection,
    MetricsSection,
    ReferenceSection,
    RobotSection,
    SensorsSection,
    TimeSection,
    UncertaintySection,
)
from .toml import _limit_nesting, _parse_toml, _resolve_robot_paths, _set_path, _to_toml


class Scenario(_Model):
    """One experiment. ``Scenario()`` is the paper's section-4 scenario."""

    name: Annotated[str, Field(min_length=1), _Expect("a non-empty string")] = "paper"
    description: Annotated[str, _Expect("a string")] = _PAPER_DESCRIPTION
    seed: _int(ge=0, le=_INT64_MAX, text="an integer >= 0 and < 2**63") = 0
    time: TimeSection = Field(default_factory=TimeSection)
    robot: RobotSection = Field(default_factory=RobotSection)
    reference: ReferenceSection | None = Field(default_factory=ReferenceSection)
    joint_reference: JointReferenceSection | None = None
    friction: FrictionSection = Field(default_factory=FrictionSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    uncertainty: UncertaintySection = Field(default_factory=UncertaintySection)
    limits: LimitsSection = Field(default_factory=LimitsSection)
    sensors: SensorsSection = Field(default_factory=SensorsSection)
    actuator: ActuatorSection = Field(default_factory=ActuatorSection)
    initial: InitialSection = Field(default_factory=InitialSection)
    metrics: MetricsSection = Field(default_factory=MetricsSection)
    divergence: DivergenceSection = Field(default_factory=DivergenceSection)

    @model_validator(mode="before")
    @classmethod
    def _robot_defaults(cls, data: Any) -> Any:
        # The per-joint defaults of the fields below are the FARA AT2's (the paper's). For any
        # other robot, a field left out gets that robot's default (tdsmc.reference.robot_defaults):
        # its effort limits, a joint-space task inside its limits, friction and disturbance
        # scaled to its torque limits.
        if not isinstance(data, Mapping):
            return data
        robot = data.get("robot", {})
        if isinstance(robot, BaseModel):
            robot = robot.model_dump(mode="python")
        if not isinstance(robot, Mapping):
            return data
        model = robot.get("model", None if ("urdf" in robot or "mjcf" in robot) else "fara_at2")
        if model == "fara_at2":
            if "joint_reference" in data and "reference" not in data:
                data = {**data, "reference": None}
            return data
        try:
            defaults = robot_defaults(RobotSection.model_validate(robot))
        except Exception:  # noqa: BLE001 - reported by the field validators / _check below
            return data
        out = dict(data)
        cartesian = out.get("reference") is not None and "joint_reference" not in out
        if cartesian:  # a Cartesian [reference] of this robot (numerical IK)
            defaults["name"] = f"{defaults['name'].removesuffix('_task')}_cartesian"
            defaults["description"] = (
                f"{RobotSection.model_validate(robot).display_name} tracking a Cartesian path "
                "of its end-effector ([reference], numerical IK: tdsmc.robots.ik); the other "
                "fields the robot's defaults (tdsmc.reference.robot_defaults)."
            )
        for sec, fields in defaults.items():
            if sec in ("name", "description"):
                out.setdefault(sec, fields)
                continue
            if sec == "joint_reference":
                if "reference" not in out and "joint_reference" not in out:
                    out["joint_reference"] = fields
                    out["reference"] = None
                elif "joint_reference" in out and "reference" not in out:
                    out["reference"] = None
                continue
            given = out.get(sec, {})
            if isinstance(given, BaseModel):
                given = given.model_dump(mode="python")
            if not isinstance(given, Mapping):
                continue
            out[sec] = {**fields, **given}
        return out

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        problems = _cross_problems(lambda path, whole=True: _get_path(self, path))
        problems.extend(self._robot_problems())
        if problems:
            raise _Problems(problems)
        return self

    def _robot_problems(self) -> list[tuple[tuple[str | int, ...], Any, str]]:
        """The rules that need the robot: one entry per joint of a robot other than the paper's
        (loaded from its file), the task's kind and its limits."""
        problems: list[tuple[tuple[str | int, ...], Any, str]] = []
        model = self.robot.display_name
        closed_form = self.robot.model in ROBOT_N_DOF and not self.robot.locked_joints
        robot = None  # the paper's robot is not loaded to validate its scenario
        if closed_form and self.robot.end_effector not in (None, "tool"):
            problems.append((("robot", "end_effector"), self.robot.end_effector,
                             "'tool' for fara_at2 (its closed-form inverse kinematics)"))  # fmt: skip
        if not closed_form or self.joint_reference is not None:
            try:
                robot = self.robot_info()
            except ValueError as exc:
                return [_load_problem(self.robot, exc)]
        if not closed_form:  # the closed form's per-joint fields: _cross_problems
            n = robot.n_dof
            missing = missing_limits(self.robot.display_name, self.limits, robot)
            problems.extend(missing)
            problems.extend(_joint_count_problems(
                lambda path, whole=True: _get_path(self, path), n, model,
                lambda sec, key: not (missing and (sec, key) == ("limits", "tau_max"))))  # fmt: skip
        if (self.reference is None) == (self.joint_reference is None):
            problems.append(
                (
                    ("reference",),
                    None if self.reference is None else self.reference,
                    "exactly one of [reference] (a Cartesian path) and [joint_reference]",
                )
            )
        elif self.reference is not None and not closed_form:
            try:
                n_move = int(chain(robot).on_chain.sum())
            except ValueError as exc:  # a frame fixed to the base
                n_move = None
                problems.append((("robot", "end_effector"), robot.ee_frame, f"a frame moved by "
                                 f"the arm's joints ({exc})"))  # fmt: skip
            if n_move is not None and n_move < 3:
                problems.append((("reference",), self.reference, (
                    f"[joint_reference] for {model} (a Cartesian [reference] moves the end "
                    f"effector's point in 3-D: it needs at least 3 joints moving frame "
                    f"{robot.ee_frame!r}, which has {n_move})")))  # fmt: skip
        if self.joint_reference is not None:
            problems.extend(check_joint_task(self.joint_reference, robot))
        return problems

    # ------------------------------------------------------------------ construction helpers

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | None = None) -> Scenario:
        """Validate a (TOML-shaped) mapping; raise :class:`ScenarioError` listing all problems.

        Partial data is not the paper: without ``name`` it is ``"paper+overrides"``, without
        ``description`` the description lists what differs from the paper
        (:func:`describe_changes`). ``from_dict({})`` is the paper.
        """
        if isinstance(data, (Mapping, list, tuple)):
            data = _limit_nesting(data)
        try:
            sc = cls.model_validate(data)
            if isinstance(data, Mapping) and data and not {"name", "description"} <= set(data):  # equivalent (<): given only these two, nothing else changed  # pragma: no mutate
                changed = bool(_changes(sc, Scenario()))
                update = {}
                if "name" not in data and changed:
                    update["name"] = "paper+overrides"
                if "description" not in data and changed:
                    update["description"] = describe_changes(sc)
                sc = sc.model_copy(update=update)
            return sc
        except ValidationError as exc:
            raise ScenarioError.from_validation_error(exc, cls, source=source, data=data) from None
        except RecursionError:  # pragma: no cover - _limit_nesting prevents it
            raise ScenarioError(["data nested too deeply"], source=source) from None

    @classmethod
    def _problems_of_raw_data(cls, data: Mapping[str, Any], bad_locs):
        """The cross-field problems of raw (unvalidated) ``data`` among the fields that did
        validate (``bad_locs``: where validation failed), so that one error lists them all
        (:meth:`ScenarioError.from_validation_error`)."""
        return _cross_problems(_raw_getter(data, bad_locs)) + cls._robot_problems_of_raw_data(
            data, bad_locs
        )

    @classmethod
    def _robot_problems_of_raw_data(cls, data: Mapping[str, Any], bad_locs):
        """:meth:`_robot_problems`' rules that need the robot (its file loaded), on raw data
        whose other fields failed: the per-joint lengths and torque limits of a robot other than
        the paper's closed form (which :func:`_cross_problems` covers), the disturbance's
        joints, the joint task within the limits. Only a ``[robot]`` that validated is loaded;
        the robot's defaults are merged in first as validation did (``_robot_defaults``), and
        only the fields the data has (or the robot's defaults give) are judged."""
        get0 = _raw_getter(data, bad_locs)
        raw_robot = get0(("robot",))
        if isinstance(raw_robot, _Bad):
            return []
        try:
            section = (raw_robot if isinstance(raw_robot, RobotSection)
                       else RobotSection.model_validate(raw_robot))  # fmt: skip
        except (ValidationError, ValueError, TypeError):
            return []
        closed_form = section.model in ROBOT_N_DOF and not section.locked_joints
        merged = cls._robot_defaults(data)
        if not isinstance(merged, Mapping) or (closed_form and "joint_reference" not in merged):
            return []
        try:
            robot = load_robot_cached(section)
        except ValueError as exc:
            return [_load_problem(section, exc)]
        get = _raw_getter(merged, bad_locs)
        model, n = section.display_name, robot.n_dof
        problems: list[tuple[tuple[str | int, ...], Any, str]] = []
        if not closed_form:
            if not _given(merged.get("limits"), "tau_max") and not isinstance(
                get(("limits",), False), _Bad
            ):
                problems.extend(missing_limits(model, LimitsSection(), robot))
            # a field absent is the robot's default, or the paper's: not judged
            problems.extend(_joint_count_problems(
                get, n, model, lambda sec, key: _given(merged.get(sec), key)))  # fmt: skip
        raw_task = get(("joint_reference",))
        if isinstance(raw_task, Mapping):
            try:
                task = JointReferenceSection.model_validate(raw_task)
            except (ValidationError, ValueError, TypeError):
                task = None
            if task is not None:
                problems.extend(check_joint_task(task, robot))
        return problems

    @classmethod
    def from_toml(
        cls, text: str, *, source: str | None = None, base_dir: str | Path | None = None
    ) -> Scenario:
        """Parse and validate TOML text; a relative ``robot.urdf`` / ``robot.mjcf`` path is
        taken relative to ``base_dir`` (the scenario file's folder) when it is given."""
        data = _parse_toml(text, source)
        _resolve_robot_paths(data, base_dir)
        return cls.from_dict(data, source=source)

    @classmethod
    def for_robot(cls, robot: str | Path, locked_joints=(), **overrides: Any) -> Scenario:
        """The default scenario of a robot: a bundled name (``"panda"``, ``"ur5"``; ``"fara_at2"``
        gives the paper's scenario) or a ``.urdf`` / ``.xml`` (MJCF) path, with every
        robot-dependent field from :func:`tdsmc.reference.robot_defaults`; ``overrides`` as
        for :meth:`with_overrides` (dotted paths with ``__``)."""
        sec = robot_section_of(robot, locked_joints)
        items = {k.replace("__", "."): v for k, v in overrides.items()}
        if sec.get("model") == "fara_at2":  # the paper's scenario
            sc = cls.from_dict({"robot": sec})
            return sc.with_overrides(items) if items else sc
        # fields (not list entries) are set before validation: an override can give what the
        early = {k: v for k, v in items.items() if not any(p.isdigit() for p in k.split("."))}
        data: Any = {"robot": sec}  # robot cannot fill (the limits of a file that gives none)
        for path, value in early.items():
            data = _set_path(data, path.split("."), value, path)
        sc = cls.from_dict(data)
        d = robot_defaults(sc.robot)
        update = _named_after(sc, cls.from_dict, sec, d, early) if early else d
        sc = sc.model_copy(update={k: update[k] for k in ("name", "description") if k not in early})
        late = {k: v for k, v in items.items() if k not in early}
        return sc.with_overrides(late) if late else sc

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (lists, not tuples), TOML/JSON-shaped; ``from_dict`` inverts it.
        Optional sections and fields that are not set (``None``) are left out, as in TOML."""
        return self.model_dump(mode="json", exclude_none=True)

    def to_toml(self) -> str:
        """TOML text of every field; ``Scenario.from_toml(s.to_toml()) == s``."""
        return _to_toml(self)

    def replace(self, path: str, value: Any) -> Scenario:
        """Validated copy with the field at dotted ``path`` set, e.g. ``("time.substeps", 4)``.

        Vector components and disturbance terms are addressed by 0-based index:
        ``"limits.tau_max.1"``, ``"disturbance.terms.0.amplitude"``.
        """
        return self.with_overrides({path: value})

    def with_overrides(
        self, overrides: Mapping[str, Any] | None = None, /, **kwargs: Any
    ) -> Scenario:
        """Validated copy with several fields set.

        ``overrides`` maps dotted paths to values; keyword arguments use ``__`` for the dots
        (``with_overrides(time__substeps=4, seed=3)``). Unless the overrides set them, a copy
        that differs gets its own identity: the name gains ``+overrides`` (``"paper"`` ->
        ``"paper+overrides"``) and the description lists the changes (:func:`describe_changes`).
        """
        items = dict(overrides or {})
        items.update({k.replace("__", "."): v for k, v in kwargs.items()})
        data: Any = self.model_dump(mode="python")
        for path, value in items.items():
            data = _set_path(data, path.split("."), value, path)
        new = type(self).from_dict(data)
        if not _changes(new, self):
            return new
        suffix = "+overrides"
        generated = self.description == _PAPER_DESCRIPTION or self.description.startswith(
            _CHANGES_PREFIX
        )
        update = {}
        if generated and self.name in ("paper", "paper" + suffix) and not _changes(new, Scenario()):
            # overridden back to the paper's values: the paper again
            update = {"name": "paper", "description": _PAPER_DESCRIPTION}
        else:
            # a changed scenario is not the one it came from: "paper" -> "paper+overrides"
            update["name"] = self.name if self.name.endswith(suffix) else self.name + suffix
            update["description"] = (
                describe_changes(new) if generated else describe_changes(new, base=self)
            )
        update = {k: v for k, v in update.items() if k not in items}
        return new.model_copy(update=update)

    # ---------------------------------------------------------------- accessors for the sim

    @property
    def n_dof(self) -> int:
        """Number of joints of the scenario's robot (locked joints removed)."""
        if self.robot.model in ROBOT_N_DOF and not self.robot.locked_joints:
            return ROBOT_N_DOF[self.robot.model]
        return self.robot_info().n_dof

    def robot_info(self):
        """The scenario's robot as :func:`tdsmc.load_robot` returns it (limits, dynamics,
        the compiled model); loaded once per (robot section, file modification time)."""
        return load_robot_cached(self.robot)

    @property
    def n_steps(self) -> int:
        """Number of samples ``round(duration / sample_time) + 1`` (t_k = k K, k = 0..n-1)."""
        return round(self.time.duration_s / self.time.sample_time_s) + 1

    def time_grid(self) -> np.ndarray:
        """Sample times ``t_k = k * sample_time_s``, shape (n_steps,), float64."""
        return np.arange(self.n_steps, dtype=np.float64) * self.time.sample_time_s

    def friction_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(viscous, coulomb)`` as float64 arrays of shape (n_dof,) for :mod:`tdsmc.plant`."""
        return (
            np.array(self.friction.viscous, dtype=np.float64),
            np.array(self.friction.coulomb, dtype=np.float64),
        )

    def disturbance_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(joint int64, amplitude, omega, phase float64)``, one entry per term, for the plant."""
        terms = self.disturbance.terms
        return (
            np.array([t.joint for t in terms], dtype=np.int64),
            np.array([t.amplitude for t in terms], dtype=np.float64),
            np.array([t.omega_rad_s for t in terms], dtype=np.float64),
            np.array([t.phase_rad for t in terms], dtype=np.float64),
        )

    def disturbance_at(self, t: float) -> np.ndarray:
        """tau_d(t), shape (n_dof,) (pure Python; the plant uses the compiled version)."""
        out = np.zeros(self.n_dof)
        for term in self.disturbance.terms:
            out[term.joint] += term.amplitude * math.sin(term.omega_rad_s * t + term.phase_rad)
        return out

    def tau_max_array(self) -> np.ndarray:
        """Upper torque limits, float64 (n_dof,); the lower limits are ``-tau_max``."""
        return np.array(self.limits.tau_max, dtype=np.float64)

    def tau_min_array(self) -> np.ndarray:
        """Lower torque limits ``-tau_max``, float64 (n_dof,)."""
        return -self.tau_max_array()

    def robot_model(self):
        """The closed-form FARA AT2 (:class:`~tdsmc.robots.fara_at2.FaraAT2`) of the paper's
        scenario; for any other robot see :meth:`robot_info`."""
        if self.robot.model != "fara_at2":
            raise ValueError(
                f"robot_model(): the closed-form model exists for fara_at2 only, not for "
                f"{self.robot.display_name!r}; use robot_info()"
            )
        return FaraAT2(elbow=self.robot.elbow)


def _raw_getter(data: Any, bad_locs: list[tuple[str | int, ...]]):
    """``get`` for :func:`_cross_problems` on raw (unvalidated) data: a value that did not
    validate (any error at, above or below its path) is _BAD; an absent one is its default."""
    paper = Scenario.model_construct()  # defaults without validation (no recursion)

    def get(path: tuple[str | int, ...], whole: bool = True) -> Any:
        # whole=False: only an error at or above the path makes it _BAD (a list whose items
        # are checked one by one)
        for loc in bad_locs:
            above = len(loc) <= len(path) and tuple(path[: len(loc)]) == loc
            below = len(loc) > len(path) and loc[: len(path)] == tuple(path)
            if above or (whole and below):
                return _BAD
        node: Any = data
        default: Any = paper
        for part in path:
            if default is not _BAD:
                try:
                    default = default[part] if isinstance(part, int) else getattr(default, part)
                except (IndexError, AttributeError):
                    default = _BAD
            if node is _BAD:
                continue
            if isinstance(part, str) and isinstance(node, Mapping) and part in node:
                node = node[part]
            elif isinstance(part, int) and isinstance(node, (list, tuple)) and part < len(node):
                node = node[part]
            elif isinstance(part, str) and isinstance(node, BaseModel) and hasattr(node, part):
                node = getattr(node, part)
            elif isinstance(part, str) and isinstance(node, Mapping):
                node = _BAD  # absent: use the default
            else:
                return _BAD
        return default if node is _BAD else node

    return get


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = d
    return out


def _named_after(sc: Scenario, build, sec, d, early) -> dict[str, str]:
    """Name and description of :meth:`Scenario.for_robot` with overrides: as ``with_overrides``
    names them, from the robot's default scenario, or the overrides where there is none."""
    try:
        base = build({"robot": sec}).model_copy(update={k: d[k] for k in ("name", "description")})
    except ScenarioError:
        listed = "; ".join(f"{k} = {_show(v)}" for k, v in early.items())
        return {"name": d["name"] + "+overrides", "description": f"{d['description']} Set: {listed}."}
    if not _changes(sc, base):
        return {"name": d["name"], "description": d["description"]}
    return {"name": d["name"] + "+overrides", "description": describe_changes(sc, base=base)}


def _changes(new: Scenario, old: Scenario) -> list[str]:
    """``field = new (paper: old)`` for every field of ``new`` that differs from ``old``
    (name, description excluded); a list field is compared whole."""
    a = _flat({k: v for k, v in new.to_dict().items() if k not in ("name", "description")})
    b = _flat({k: v for k, v in old.to_dict().items() if k not in ("name", "description")})
    return [f"{k} = {_show(a[k], 60)} (was {_show(b.get(k), 60)})" for k in a if a[k] != b.get(k)]


_CHANGES_PREFIX = "The paper's section-4 scenario with these changes: "


def describe_changes(scenario: Scenario, base: Scenario | None = None) -> str:
    """A description of ``scenario`` generated from how it differs from ``base`` (default: the
    paper's scenario), e.g. ``"The paper's section-4 scenario with these changes:
    time.sample_time_s = 0.002 (was 0.001)."``. Partial scenario files and
    :meth:`Scenario.with_overrides` describe themselves with it."""
    if base is None:
        changes = _changes(scenario, Scenario())
        if not changes:
            return "The paper's section-4 scenario, unchanged."
        return _CHANGES_PREFIX + "; ".join(changes) + "."
    changes = _changes(scenario, base)
    return f"{base.description.rstrip()} Changed: {'; '.join(changes) or 'nothing'}."

