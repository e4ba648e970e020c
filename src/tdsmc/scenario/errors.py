"""The rendering of validation errors: one line per problem, ``<dotted.path>: got <value>;
expected <what>``, whatever pydantic or a model validator found (the design of the error
block every tdsmc command prints: ``docs/reliability.md``).

The schema only *produces* problem records (pydantic's errors, :class:`_Problems` of a model
validator, each field's :class:`_Expect` text); this module turns them into
:class:`ScenarioError` lines, and gives the small helpers every other error message of tdsmc
uses (:func:`_show` a value, :func:`_did_you_mean` a name). It imports nothing of tdsmc.
"""

from __future__ import annotations

import difflib
import inspect
import typing
from collections.abc import Mapping
from typing import Annotated, Any

from pydantic import BaseModel, ValidationError

__all__ = ["ScenarioError"]


class _Expect:
    """Annotation metadata: what a field expects, in words, for error messages."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return f"_Expect({self.text!r})"



class _Problems(ValueError):
    """Cross-field problems found by a model validator: ``(relative_loc, value, expected)``."""

    def __init__(self, problems: list[tuple[tuple[str | int, ...], Any, str]]) -> None:
        super().__init__("; ".join(f"{'.'.join(map(str, p[0]))}: {p[2]}" for p in problems))
        self.problems = problems



class ScenarioError(ValueError):
    """An invalid scenario. ``problems`` holds one line per problem (without the source)."""

    def __init__(self, problems: list[str], source: str | None = None) -> None:
        # one line per problem, whatever a key, a value or a file name holds
        self.problems = [_one_line(p) for p in problems]
        self.source = _one_line(source) if source is not None else None
        prefix = f"{self.source}: " if source else ""  # a file name with a newline: one line
        super().__init__("\n".join(prefix + p for p in self.problems))

    @classmethod
    def from_validation_error(
        cls,
        exc: ValidationError,
        root: type[BaseModel],
        source: str | None = None,
        data: Any = None,
    ) -> ScenarioError:
        """One line per problem of ``exc`` (validating the model ``root``); with the raw ``data``
        of a model that has cross-field rules (``root._problems_of_raw_data``, the
        :class:`~tdsmc.scenario.Scenario`'s), also the cross-field problems among the fields that
        did validate (all problems at once)."""
        lines: list[str] = []
        errors = exc.errors(include_url=False)  # equivalent: the url key is never read  # pragma: no mutate
        for err in errors:
            lines.extend(_describe_error(err, root))
        raw = getattr(root, "_problems_of_raw_data", None)  # the Scenario's cross-field rules
        if raw is not None and isinstance(data, Mapping):
            lines.extend(
                f"{_dotted(loc)}: got {_show(v)}; expected {what}"
                for loc, v, what in raw(data, _error_locs(errors))
            )
        return cls(lines, source=source)


def _error_locs(errors) -> list[tuple[str | int, ...]]:
    """Where validation failed: an error's location, or for a section's model validator's
    :class:`_Problems` (its rule between its fields) the location of each field it names, not
    the whole section's (so that the section's other fields still take part in the cross-field
    rules). The root's own ``_Problems`` (loc ``()``: every field valid, so the scenario's rules
    all ran and reported) stays the root: nothing is judged again."""
    out: list[tuple[str | int, ...]] = []
    for e in errors:
        loc = tuple(e["loc"])
        err = e.get("ctx", {}).get("error")
        if loc and e["type"] == "value_error" and isinstance(err, _Problems):
            out.extend(loc + tuple(rel) for rel, _, _ in err.problems)
        else:
            out.append(loc)
    return out


def _show(v: Any, limit: int = 120) -> str:
    """``repr`` of a value for a message, shortened when long (a 10**6-item list, a 500-deep
    nest) so that the message stays readable."""
    if isinstance(v, tuple):
        v = list(v)
    if isinstance(v, BaseModel):
        v = v.model_dump(mode="json")
    try:
        text = repr(v)
    except RecursionError:  # pragma: no cover - deep data is cut by _limit_nesting first
        text = f"<{type(v).__name__} nested too deeply to show>"
    if len(text) > limit:
        size = f", {len(v)} items" if isinstance(v, (list, dict, str)) else ""
        text = f"{text[: limit - 20]}... ({len(text)} characters{size})"
    return text


def _one_line(text: str) -> str:
    return str(text).replace("\r", "\\r").replace("\n", "\\n")


def _dotted(loc: tuple[str | int, ...]) -> str:
    """``time.duration_s``; a key that is not a plain name is quoted (``limits.'a b'``)."""
    parts = [p if isinstance(p, str) and p.isidentifier() else (
        str(p) if isinstance(p, int) else repr(p)) for p in loc]  # fmt: skip
    return ".".join(parts) if loc else "<scenario>"


def _unwrap(annotation: Any) -> tuple[Any, list[Any]]:
    meta: list[Any] = []
    while True:
        if typing.get_origin(annotation) is Annotated:
            meta = list(annotation.__metadata__) + meta
            annotation = typing.get_args(annotation)[0]
            continue
        args = typing.get_args(annotation)
        if type(None) in args and len(args) == 2:  # Optional[X] (an optional section / field)
            annotation = next(a for a in args if a is not type(None))
            continue
        return annotation, meta


def _is_model(t: Any) -> bool:
    return inspect.isclass(t) and issubclass(t, BaseModel)


def _resolve(root: type[BaseModel], loc: tuple[str | int, ...]) -> tuple[Any, str | None]:
    """Follow ``loc`` through the schema: (model class at the end or None, expectation text)."""
    ann: Any = root
    meta: list[Any] = []
    for part in loc:
        if isinstance(part, str):
            if not _is_model(ann) or part not in ann.model_fields:
                return None, None
            f = ann.model_fields[part]
            ann, meta = _unwrap(f.annotation)
            meta = list(f.metadata) + meta
        else:
            args = typing.get_args(ann)
            if typing.get_origin(ann) not in (tuple, list) or not args:
                return None, None
            ann, meta = _unwrap(args[0])
    text = next((m.text for m in meta if isinstance(m, _Expect)), None)
    if text is None and _is_model(ann):
        text = f"a table with keys {', '.join(ann.model_fields)}"
    return (ann if _is_model(ann) else None), text


def _describe_error(err: Mapping[str, Any], root: type[BaseModel]) -> list[str]:
    loc = tuple(err["loc"])
    kind = err["type"]
    path = _dotted(loc)
    value = err.get("input")
    if kind == "value_error" and isinstance(err.get("ctx", {}).get("error"), _Problems):
        return [
            f"{_dotted(loc + rel)}: got {_show(v)}; expected {what}"
            for rel, v, what in err["ctx"]["error"].problems
        ]
    if kind == "extra_forbidden":
        parent, _ = _resolve(root, loc[:-1])
        allowed = ", ".join(parent.model_fields) if parent is not None else "?"
        return [f"{path}: unknown key {str(loc[-1])!r} (allowed: {allowed})"]
    _, expect = _resolve(root, loc)
    if kind == "finite_number":
        expect = "a finite number"
    if expect is None:
        msg = str(err.get("msg", kind))
        expect = msg.removeprefix("Input should be ").removeprefix("Value error, ")
    if kind == "missing":
        return [f"{path}: missing required key; expected {expect}"]
    return [f"{path}: got {_show(value)}; expected {expect}"]



def _did_you_mean(value: Any, choices: typing.Sequence[str]) -> str:
    if isinstance(value, str):
        close = difflib.get_close_matches(value, list(choices), n=1, cutoff=0.6)  # equivalent: n=2 has the same best match first  # pragma: no mutate
        if close:
            return f" (did you mean {close[0]!r}?)"
    return ""


def _os_reason(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__

