"""The ``tdsmc`` command line: the Typer app, the exit codes, the one error block, and the
helpers every command shares.

Exit codes: 0 success; 1 a run that failed or diverged (its outputs are still written), or
that could not be written (a full disk); 2 bad input or usage (every problem is printed as one
``error:`` block before any work; no traceback); 130 interrupted (Ctrl-C), with one message.
A reader that closes the pipe early (``tdsmc check f.toml | head -1``) ends the command
quietly, with 141 (128 + SIGPIPE, as ``cat`` would).
"""

from __future__ import annotations

import functools
import math
import sys
from enum import Enum
from pathlib import Path

import typer

#: Exit codes (also in ``tdsmc --help`` and the README).
EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT = 0, 1, 2
#: Ctrl-C (SIGINT): 128 + SIGINT, the shell's convention
EXIT_INTERRUPTED = 130
#: the reader of our output closed the pipe: 128 + SIGPIPE, what a process killed by it returns
EXIT_BROKEN_PIPE = 141

_EPILOG = """\b
Exit codes:
  0    success
  1    a run failed or diverged (its outputs are still written), or its
       outputs could not be written (a full disk)
  2    bad input or usage (all problems printed, nothing run)
  130  interrupted (Ctrl-C)

Run 'tdsmc COMMAND --help' for a command's options."""

class _App(typer.Typer):
    """The command line, ending quietly when the reader of its output goes away (SIGPIPE) and
    with 130 and one message on Ctrl-C wherever it lands."""

    def __call__(self, *args, **kwargs):
        try:
            return super().__call__(*args, **kwargs)
        except BrokenPipeError:
            _quiet_broken_pipe()
        except KeyboardInterrupt:
            _say_interrupted("interrupted")


def _quiet_broken_pipe():
    """The reader closed our stdout: stop without a word (Python would print an error when it
    flushes stdout at exit, so point it at /dev/null first)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover
        pass
    raise SystemExit(EXIT_BROKEN_PIPE)


def _say_interrupted(msg: str):
    try:
        typer.secho(msg, fg=typer.colors.YELLOW, err=True)
    except (BrokenPipeError, OSError):  # pragma: no cover
        pass
    raise SystemExit(EXIT_INTERRUPTED)


app = _App(
    help="Time-delay nonsingular fast terminal sliding mode control for robot manipulators: "
    "simulate the paper's controllers, reproduce its experiment, export the robot.",
    epilog=_EPILOG,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: no '<bool>' metavars, paragraphs rewrapped to the terminal
)


class Plant(str, Enum):
    closed_form = "closed-form"
    mujoco = "mujoco"


class PlantChoice(str, Enum):
    closed_form = "closed-form"
    mujoco = "mujoco"
    both = "both"


def _version() -> str:
    import importlib.metadata as md

    try:
        return md.version("tdsmc")
    except md.PackageNotFoundError:  # running from a source tree
        from .._version import __version__

        return __version__


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"tdsmc {_version()}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(
        False,
        "--version",
        help="Print the version and exit.",
        is_eager=True,
        callback=_version_callback,
    ),
) -> None:
    pass


def _fail(msg: str) -> None:
    _bad_input(str(msg).splitlines())


def _bad_input(problems: list[str]) -> None:
    """Print every problem as one ``error:`` block and exit 2."""
    lines = [ln for p in problems for ln in str(p).splitlines() if ln.strip()] or ["bad input"]
    if len(lines) == 1:
        typer.secho(f"error: {lines[0]}", fg=typer.colors.RED, err=True)
    else:
        typer.secho(f"error: {len(lines)} problems:", fg=typer.colors.RED, err=True)
        for ln in lines:
            typer.secho(f"  {ln}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code=EXIT_BAD_INPUT)


def _input_errors() -> tuple[type[BaseException], ...]:
    """Our validation errors: a bad scenario, controller or output path, or an OS error on a
    path. Anything else raised by a command is a bug and keeps its traceback."""
    from ..controllers import ControllerError
    from ..io import OutputPathError
    from ..robots import RobotError
    from ..scenario import ScenarioError

    return (ScenarioError, ControllerError, OutputPathError, RobotError, OSError)


#: errno values of a write that failed for want of room or of a working disk (exit 1)
_DISK_ERRNOS = {28, 122, 5}  # ENOSPC, EDQUOT, EIO


def _guard(fn):
    """Run a command; our validation errors become a clean ``error:`` block and exit 2; a full
    disk, exit 1 naming the path; Ctrl-C, exit 130 with one message; a closed pipe, quietly."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except BrokenPipeError:
            _quiet_broken_pipe()
        except KeyboardInterrupt:
            _say_interrupted("interrupted (Ctrl-C): nothing was written or replaced (outputs "
                             "appear only when complete)")  # fmt: skip
        except OSError as e:
            if e.errno not in _DISK_ERRNOS:
                _bad_input([_os_message(e)])
            typer.secho(f"error: {_os_message(e)}; nothing was written or replaced (outputs "
                        "appear only when complete): free some space and rerun",
                        fg=typer.colors.RED, err=True)  # fmt: skip
            raise typer.Exit(code=EXIT_RUN_FAILED) from None
        except _input_errors() as e:
            msg = str(e)
            if isinstance(e, OSError) and e.filename is not None and str(e.filename) not in msg:
                msg = f"{e.filename}: {msg}"
            _bad_input([msg])
        except _figure_error() as e:  # the run worked, drawing one figure did not: exit 1
            typer.secho(f"error: {e} (the output folder was not replaced; please report this "
                        "as a bug with the command you ran)", fg=typer.colors.RED, err=True)  # fmt: skip
            raise typer.Exit(code=1) from None

    return wrapper


def _os_message(e: OSError) -> str:
    msg = str(e)
    if e.filename is not None and str(e.filename) not in msg:
        msg = f"{e.filename}: {msg}"
    return msg


def _figure_error():
    from ..report.engine import FigureError

    return FigureError


def _collect(problems: list[str], fn, *args):
    """Call ``fn(*args)`` while validating the inputs: our validation errors (and
    ``ValueError``/``TypeError`` raised by validation) are appended to ``problems``."""
    try:
        return fn(*args)
    except (*_input_errors(), ValueError, TypeError) as e:
        problems.extend(str(e).splitlines())
        return None


def _controller_named(problems: list[str], controller: str | None, params: str | None,
                      default: str | None = "proposed"):  # fmt: skip
    """The controller of ``--controller NAME`` / ``--params FILE`` (the file's, when both are
    given they must agree), its problems appended to ``problems``; ``default`` without
    either."""
    from .. import controllers as C

    if params is None:
        return _collect(problems, C.resolve, controller or default)
    from ..params import load_params

    ctrl = _collect(problems, load_params, params)
    if ctrl is not None and controller is not None and controller != ctrl.name:
        problems.append(f"--controller: got {controller!r}, but --params {params} is for "
                        f"{ctrl.name!r}; expected the same controller or no --controller")  # fmt: skip
        return None
    return ctrl


def _controller_on(problems: list[str], sc, ctrl, params: str | None, given: bool):
    """The controller a run of ``sc`` uses (:func:`tdsmc.resolve.controller_for`): ``ctrl`` as
    given (a --params file, a parameter object) or, with ``given`` False, its name with the
    robot's default gains; its robot-dependent checks (lengths, the TDE condition, an adaptive
    law's box or interval, a funnel) appended to ``problems``, a setting of a --params file
    named as the file names it (``FILE: params.rho0: ...``)."""
    from ..resolve import controller_for

    before, model = len(problems), f"{type(ctrl).__name__}."
    out = _collect(problems, controller_for, sc, ctrl if given else ctrl.name)
    if params is not None:
        problems[before:] = [f"{params}: params.{p.removeprefix(model)}"
                             if p.startswith(model) else p for p in problems[before:]]  # fmt: skip
    return out


def _out_option(default=None, help_: str = "Output folder.", metavar: str = "DIR"):
    return typer.Option(default, "--out", "-o", help=help_, metavar=metavar, show_default=True)


def _say_written(out: Path, files: list[str]) -> None:
    typer.echo(f"wrote {out}/: " + ", ".join(files))



def _has_none(obj) -> bool:
    if isinstance(obj, dict):
        return any(_has_none(v) for v in obj.values())
    if isinstance(obj, list):
        return any(_has_none(v) for v in obj)
    return obj is None


def _command_line() -> str:
    import shlex

    return shlex.join(sys.argv)


def _mark_compiled(plant: str) -> None:
    from ..report.progress import mark_kernels_compiled

    mark_kernels_compiled(plant)


def _simulating_text(what: str, plant: str = "closed-form") -> str:
    from ..report.progress import kernels_cached

    if kernels_cached(plant):
        return f"simulating {what}"
    return f"compiling kernels (first run, 10-30 s), then simulating {what}"


def _apply_overrides(sc, substeps, seed, duration):
    """The scenario with the command line's overrides, validated like the scenario's fields."""
    ov: dict = {}
    if substeps is not None:
        ov["time.substeps"] = substeps
    if seed is not None:
        ov["seed"] = seed
    if duration is not None:
        ov["time.duration_s"] = duration
        w0, w1 = sc.metrics.rmse_window_s
        # a window that ran to the scenario's end follows the new end (an invalid duration is
        # left to the scenario's own check, which names time.duration_s)
        if w1 >= sc.time.duration_s and math.isfinite(duration) and duration > 0:
            if duration <= w0:
                raise ValueError(
                    f"--duration: got {duration:g}; expected more than {w0:g} s, the start of "
                    "the scenario's RMSE window (metrics.rmse_window_s)"
                )
            ov["metrics.rmse_window_s"] = [w0, duration]
    return sc.with_overrides(ov) if ov else sc


def controller_names_help() -> str:
    """The registered names (the registry, not a list kept here): the paper's, ours, then the
    laws beyond the paper (docs/adaptive.md)."""
    from ..controllers import REGISTRY

    names = list(REGISTRY)
    ours = [n for n in ("ctc", "pdg") if n in names]
    beyond = [n for n in names if n != "proposed" and n not in ("ntsmc", "nftsmc", "gntsmc")
              and n not in ours]  # fmt: skip
    return (f"proposed (default), ntsmc, nftsmc, gntsmc, {', '.join(ours)}, or beyond the paper "
            f"(docs/adaptive.md): {', '.join(beyond)}.")  # fmt: skip
