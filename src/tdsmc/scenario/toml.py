"""Scenario data as TOML: parsing (every failure one :class:`~tdsmc.scenario.ScenarioError`),
writing, relative robot paths, dotted-path overrides and the nesting guard."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import ScenarioError, _show
from .fields import MAX_NESTING


def _resolve_robot_paths(data: Any, base_dir: str | Path | None) -> None:
    """Make a relative ``robot.urdf`` / ``robot.mjcf`` of TOML ``data`` relative to ``base_dir``
    (the scenario file's folder), in place."""
    robot = data.get("robot") if isinstance(data, dict) else None
    if base_dir is None or not isinstance(robot, dict):
        return
    for key in ("urdf", "mjcf"):
        v = robot.get(key)
        if isinstance(v, str) and v and not Path(v).expanduser().is_absolute():
            robot[key] = str(Path(base_dir) / v)



class _TooDeep:
    """Stands in for data nested deeper than :data:`MAX_NESTING` (so that validation reports
    it as a wrong value, together with every other problem, instead of recursing into it)."""

    def __repr__(self) -> str:
        return f"<lists or tables nested more than {MAX_NESTING} levels deep>"


def _limit_nesting(data: Any) -> Any:
    """Copy of ``data`` with every list/table deeper than :data:`MAX_NESTING` replaced by a
    :class:`_TooDeep` marker. Iterative: no recursion, whatever the depth."""

    def shallow(node: Any) -> Any:
        if isinstance(node, Mapping):
            return dict(node)
        if isinstance(node, (list, tuple)):
            return list(node)
        return node

    root = shallow(data)
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        keys = list(node) if isinstance(node, dict) else range(len(node))
        for k in keys:
            child = node[k]
            if isinstance(child, (Mapping, list, tuple)):
                if depth >= MAX_NESTING:
                    node[k] = _TooDeep()
                else:
                    node[k] = shallow(child)
                    stack.append((node[k], depth + 1))
    return root



def _set_path(data: Any, parts: list[str], value: Any, full: str) -> Any:
    """Copy of nested ``data`` with ``value`` at ``parts`` (dict keys / sequence indices)."""
    if not parts:
        return value
    head, rest = parts[0], parts[1:]
    if isinstance(data, (list, tuple)):
        try:
            i = int(head)
        except ValueError:
            raise ScenarioError([f"{full}: {head!r} is not an index into a list"]) from None
        if not -len(data) <= i < len(data):
            raise ScenarioError([f"{full}: index {i} out of range (length {len(data)})"])
        out = list(data)
        out[i] = _set_path(out[i], rest, value, full)
        return out
    if isinstance(data, Mapping):
        out_d = dict(data)
        # an unknown key is kept so that validation reports it with the allowed keys
        out_d[head] = _set_path(out_d.get(head, {} if rest else None), rest, value, full)
        return out_d
    raise ScenarioError([f"{full}: cannot set a field inside {_show(data)}"])



def _to_toml(s) -> str:
    """The scenario as TOML (``tomli_w``): the top-level fields, then one table per section;
    fields not set (``None``) are left out (TOML has no null). Every number is finite (the
    fields' validation), so the text loads back to an equal scenario."""
    import tomli_w

    data = s.model_dump(mode="python", exclude_none=True)
    return "# tdsmc scenario (written by Scenario.to_toml)\n" + tomli_w.dumps(data)



def _parse_toml(text: str, source: str | None) -> dict[str, Any]:
    """``tomllib.loads`` with its failures (syntax, nesting too deep for the parser) as one
    :class:`ScenarioError`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"invalid TOML: {exc}"], source=source) from None
    except RecursionError:
        raise ScenarioError(
            ["invalid TOML: arrays or inline tables nested too deeply to parse"], source=source
        ) from None
