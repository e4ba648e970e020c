"""Controller parameters in a TOML file: ``tdsmc simulate --params FILE``, ``tdsmc.load_params``.

::

    controller = "proposed"      # a registered controller name

    [params]                     # any of its parameters; the others keep their defaults
    J_bar = [0.4, 0.4, 0.2]
    zeta_bar = 50.0
    m7 = [3.0, 3.0, 2.5]         # a per-joint gain: one number or one per joint

``tdsmc tune`` writes its result (``DIR/best.toml``) in this form, every parameter written out.
A file is validated like a scenario: every problem at once, one line each, ``<field>: got
<value>; expected <what>``, prefixed by the file name (:class:`ParamsFileError`, exit code 2 on
the command line). The parameters' own checks (the paper's conditions) are the parameter
model's (:class:`tdsmc.controllers.ControllerParams`).
"""

from __future__ import annotations

import stat
import tomllib
from pathlib import Path

from .controllers import REGISTRY, ControllerError, ControllerParams, controller_class

__all__ = ["ParamsFileError", "dump_params", "load_params", "parse_params", "save_params"]

#: the largest parameter file read (bytes)
MAX_PARAMS_BYTES = 1 << 20
_KEYS = ("controller", "params")


class ParamsFileError(ControllerError):
    """An invalid parameter file; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str], source: str | None = None) -> None:
        self.problems = [" ".join(str(p).split()) for p in problems]
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__("\n".join(prefix + p for p in self.problems))


def _show(v) -> str:
    from .scenario.errors import _show as show

    return show(v)


def parse_params(text: str, *, source: str | None = None) -> ControllerParams:
    """Validate parameter-file TOML text; raise one :class:`ParamsFileError` with every
    problem (the file's keys, the controller's name and each parameter)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParamsFileError([f"invalid TOML: {exc}"], source=source) from None
    except RecursionError:
        raise ParamsFileError(["invalid TOML: nested too deeply to parse"], source=source) from None
    problems: list[str] = []
    for k in data:
        if k not in _KEYS:
            problems.append(f"{k}: unknown key; expected only controller = \"NAME\" and a "
                            "[params] table")  # fmt: skip
    name = data.get("controller")
    cls = None
    if name is None:
        problems.append(f"controller: missing; expected one of {', '.join(REGISTRY)}")
    elif not isinstance(name, str):
        problems.append(f"controller: got {_show(name)}; expected a string, one of "
                        f"{', '.join(REGISTRY)}")  # fmt: skip
    else:
        try:
            cls = controller_class(name)
        except ControllerError as exc:
            problems.append(str(exc))
    params = data.get("params", {})
    if not isinstance(params, dict):
        problems.append(f"params: got {_show(params)}; expected a [params] table of parameter = "
                        "value")  # fmt: skip
        params = None
    ctrl = None
    if cls is not None and params is not None:
        try:
            ctrl = cls(**params)
        except ControllerError as exc:
            model = f"{cls.__name__}."  # "ProposedParams.m3: ..." -> "params.m3: ..."
            problems.extend(f"params.{line.removeprefix(model)}" for line in str(exc).splitlines())
    if problems:
        raise ParamsFileError(problems, source=source)
    return ctrl


def load_params(path: str | Path) -> ControllerParams:
    """Read a controller's parameters from a TOML file (module docstring): the validated,
    frozen parameter object, to pass to :func:`tdsmc.simulate` as ``controller``."""
    p = Path(path)
    src = str(path)
    try:
        st = p.stat()
        if stat.S_ISDIR(st.st_mode):
            raise ParamsFileError(["is a directory; expected a .toml file"], source=src)
        if st.st_size > MAX_PARAMS_BYTES:
            raise ParamsFileError([f"larger than {MAX_PARAMS_BYTES} bytes; expected a "
                                   "parameter .toml file"], source=src)  # fmt: skip
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ParamsFileError(["no such file"], source=src) from None
    except UnicodeDecodeError:
        raise ParamsFileError(["not UTF-8 text; expected a .toml file"], source=src) from None
    except OSError as exc:
        raise ParamsFileError([f"cannot read file: {exc.strerror or exc}"], source=src) from None
    return parse_params(text, source=src)


def dump_params(params: ControllerParams, header: str = "") -> str:
    """The parameter file of ``params`` (every parameter written out but those left as None), as
    TOML text; ``header``
    becomes leading ``#`` comment lines. :func:`parse_params` of it gives ``params`` back."""
    import tomli_w

    # a field left as None (an adaptive law's J_min / J_max: the robot's) is left out: TOML has
    # no null, and parsing the file leaves it at its default None again
    fields = {k: v for k, v in params.model_dump(mode="json").items() if v is not None}
    body = tomli_w.dumps({"controller": params.name, "params": fields})
    lines = [f"# {ln}".rstrip() for ln in header.splitlines()]
    return ("\n".join(lines) + "\n\n" if lines else "") + body


def save_params(params: ControllerParams, path, header: str = "") -> Path:
    """Write :func:`dump_params` to ``path`` atomically (:func:`tdsmc.io.atomic_write_text`)."""
    from .io import atomic_write_text

    return atomic_write_text(path, dump_params(params, header))
