"""The ``tdsmc`` command line.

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
        from ._version import __version__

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
    from .controllers import ControllerError
    from .io import OutputPathError
    from .scenario import ScenarioError

    return (ScenarioError, ControllerError, OutputPathError, OSError)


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
    from .report.engine import FigureError

    return FigureError


def _collect(problems: list[str], fn, *args):
    """Call ``fn(*args)`` while validating the inputs: our validation errors (and
    ``ValueError``/``TypeError`` raised by validation) are appended to ``problems``."""
    try:
        return fn(*args)
    except (*_input_errors(), ValueError, TypeError) as e:
        problems.extend(str(e).splitlines())
        return None


def _out_option(default=None, help_: str = "Output folder.", metavar: str = "DIR"):
    return typer.Option(default, "--out", "-o", help=help_, metavar=metavar, show_default=True)


def _say_written(out: Path, files: list[str]) -> None:
    typer.echo(f"wrote {out}/: " + ", ".join(files))


@app.command(short_help="One closed-loop simulation, written to a folder.")
@_guard
def simulate(
    controller: str = typer.Option(
        None,
        "--controller",
        "-c",
        metavar="NAME",
        help="proposed (default), ntsmc, nftsmc, gntsmc, ctc, pdg, or beyond the paper "
        "(docs/adaptive.md): adaptive_tde, adaptive_s, adaptive_gain, ppc.",
        show_default=False,
    ),
    scenario: str = typer.Option(
        "paper",
        "--scenario",
        "-s",
        metavar="NAME|FILE",
        help="'paper' (or another bundled name) or a path to a TOML file.",
    ),
    params: str = typer.Option(
        None,
        "--params",
        metavar="FILE",
        help="The controller's parameters from a TOML file (controller = NAME and a [params] "
        "table; what 'tdsmc tune' writes as best.toml). Default: the robot's default gains.",
    ),
    plant: Plant = typer.Option(
        Plant.closed_form, "--plant", metavar="PLANT", help="closed-form or mujoco."
    ),
    substeps: int = typer.Option(
        None,
        "--substeps",
        metavar="N",
        help="RK4 substeps per sample (default: the scenario's time.substeps, 1 to 1000).",
    ),
    seed: int = typer.Option(
        None, "--seed", metavar="N", help="Random seed (default: the scenario's seed)."
    ),
    duration: float = typer.Option(
        None,
        "--duration",
        metavar="SECONDS",
        help="Simulated time (default: the scenario's time.duration_s). An RMSE window that "
        "ended at the scenario's end ends at the new one.",
    ),
    robot: str = typer.Option(
        None,
        "--robot",
        "-r",
        metavar="NAME|FILE",
        help="Instead of --scenario: a bundled robot (panda, ur5, fara_at2) or a .urdf / .xml "
        "(MJCF) file, on its default task.",
    ),
    out: str = _out_option(..., "Output folder (created; a folder holding an earlier run is "
                           "replaced, one holding other files is refused)."),  # fmt: skip
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress messages."),
    animation: bool = typer.Option(
        True,
        "--animation/--no-animation",
        help="Also write the arm animated (arm.gif, arm.mp4 when ffmpeg is found) and "
        "report.html (the animation with play/pause and a time slider, and the overview).",
        show_default=False,
    ),
) -> None:
    """Run one closed-loop simulation and write result.npz, metrics.json, overview.png,
    scenario.toml (the scenario as run, overrides included), run.json (versions, seed), the
    arm animated (arm.gif; arm.mp4 when ffmpeg is on the PATH), report.html (the animation
    and the overview in one self-contained page) and manifest.json to OUT.

    Exits 1 if the run failed or diverged (its outputs are still written)."""
    from . import controllers as C
    from .io import RunDir, atomic_write_json, atomic_write_text, output_dir_problems, versions
    from .report import _json_clean, _make_progress, overview_figure, save_figure
    from .scenario import Scenario, load_scenario
    from .sim import controller_for
    from .sim import simulate as _simulate

    problems: list[str] = []
    if not isinstance(robot, str):  # also when called as a function without it (rerun)
        robot = None
    if not isinstance(params, str):
        params = None
    if robot is not None and scenario != "paper":
        problems.append("--robot: give either --scenario or --robot (its default task), not both")
        sc = None
    elif robot is not None:
        sc = _collect(problems, Scenario.for_robot, robot)
    else:
        sc = _collect(problems, load_scenario, scenario)
    if params is not None:
        from .params import load_params

        ctrl = _collect(problems, load_params, params)
        if ctrl is not None and controller is not None and controller != ctrl.name:
            problems.append(f"--controller: got {controller!r}, but --params {params} is for "
                            f"{ctrl.name!r}; expected the same controller or no --controller")  # fmt: skip
            ctrl = None
    else:
        ctrl = _collect(problems, C.resolve, controller or "proposed")
    if sc is not None:
        sc = _collect(problems, _apply_overrides, sc, substeps, seed, duration)
    if sc is not None and ctrl is not None:  # the robot's default gains and J_bar
        given = params is not None or not isinstance(controller, str)  # parameters, not a name
        ctrl = _collect(problems, controller_for, sc, ctrl if given else ctrl.name)
    if params is not None and sc is not None and ctrl is not None:  # per-joint lengths
        try:
            ctrl.pack(sc.n_dof, sc.time.sample_time_s, sc.tau_max_array())
        except C.ControllerError as e:
            problems += [f"{params}: params.{ln.split('.', 1)[-1]}" for ln in str(e).splitlines()]
    problems += output_dir_problems(out, "--out")
    if problems:
        _bad_input(problems)
    run_dir = RunDir(out, command="simulate", seed=sc.seed)
    with _make_progress(not quiet) as prog:
        task = prog.add_task(_simulating_text(f"{ctrl.name} on the {plant.value} plant",
                                              plant.value), total=1)  # fmt: skip
        res = _simulate(sc, ctrl, plant=plant.value)
        _mark_compiled(plant.value)
        prog.advance(task)
        prog.update(task, description="simulated")
        wtask = prog.add_task("writing", total=1)
        m = _json_clean(res.metrics())  # NaN (a value that does not exist) -> null
        if "null_values" not in m and _has_none(m):
            m["null_values"] = (
                "null marks a value that does not exist: a metric whose window the run did not "
                "reach (see status, t_stop), or a time never reached (a joint that never "
                "converged)"
            )
        with run_dir as rd:
            res.save(rd.path / "result.npz")
            atomic_write_json(rd.path / "metrics.json", m)
            atomic_write_text(rd.path / "scenario.toml", sc.to_toml())
            atomic_write_json(
                rd.path / "run.json",
                {
                    "command": "simulate",
                    "command_line": _command_line(),
                    "controller": ctrl.name,
                    "controller_params": ctrl.table(),
                    "plant": plant.value,
                    "substeps": res.meta["substeps"],
                    "seed": sc.seed,
                    "duration_s": sc.time.duration_s,
                    "overrides": {"substeps": substeps, "seed": seed, "duration_s": duration},
                    "params_file": params,
                    "status": res.status,
                    "versions": versions(),
                },  # fmt: skip
            )
            save_figure(overview_figure(res), rd.path / "overview.png")
            if animation is not False and len(res.t):
                _animate_into(rd.path, res, sc, prog, overview=rd.path / "overview.png")
            files = sorted(p.name for p in rd.path.iterdir()) + ["manifest.json"]
        prog.advance(wtask)
        prog.update(wtask, description="written")
    color = typer.colors.GREEN if res.ok else typer.colors.RED
    typer.secho(f"{ctrl.name} on {sc.name} ({plant.value}): {res.message}", fg=color)
    w0, w1 = m["rmse_window_s"]
    rm = ", ".join("n/a" if v is None else f"{v:.3e}" for v in m["rmse"])
    typer.echo(f"RMSE [rad] over {w0:g}-{w1:g} s: {rm}")
    _say_written(run_dir.final, files)
    if not res.ok:
        typer.secho(
            f"the run did not complete ({res.status}): outputs written up to t = "
            f"{res.t_stop:g} s; exit code {EXIT_RUN_FAILED}",
            fg=typer.colors.RED,
            err=True,
        )
        raise typer.Exit(code=EXIT_RUN_FAILED)


class Renderer(str, Enum):
    auto = "auto"
    drawn = "drawn"
    mujoco = "mujoco"


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise ValueError(f"--size: got {text!r}; expected WIDTHxHEIGHT in pixels, e.g. 640x480") from None
    if not (160 <= w <= 3840 and 120 <= h <= 2160):
        raise ValueError(f"--size: got {text!r}; expected 160x120 to 3840x2160 pixels")
    return w, h


@app.command(short_help="The arm of a 'tdsmc simulate' run, animated (GIF, MP4, HTML).")
@_guard
def animate(
    run_dir: str = typer.Argument(..., metavar="RUN_DIR", help="A folder written by 'tdsmc simulate'."),
    out: str = _out_option(None, "Output folder (default: RUN_DIR-animation beside RUN_DIR; a "
                           "folder holding an earlier run is replaced, one holding other files "
                           "is refused)."),  # fmt: skip
    fps: float = typer.Option(20.0, "--fps", metavar="N", help="Frames per second of simulated "
                              "time (at most 500 frames: a longer run gets fewer)."),  # fmt: skip
    size: str = typer.Option("640x480", "--size", metavar="WxH", help="Frame size in pixels."),
    renderer: Renderer = typer.Option(
        Renderer.auto, "--renderer", metavar="NAME",
        help="auto (MuJoCo when it can render off-screen: MUJOCO_GL=egl or osmesa; else "
        "drawn), drawn (Pillow) or mujoco.",
    ),  # fmt: skip
    mp4: bool = typer.Option(True, "--mp4/--no-mp4", help="Also arm.mp4 when ffmpeg is on the PATH.",
                             show_default=False),  # fmt: skip
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress messages."),
) -> None:
    """Animate the arm of the run in RUN_DIR (its result.npz and scenario.toml): the kinematic
    chain through the robot's joint frames (forward kinematics of the run's q), the reference
    path and the end effector's trace, the joints red while |tau_cmd| > tau_max, the time.
    Writes arm.gif, arm.mp4 (when ffmpeg is on the PATH), report.html (play/pause and a time
    slider, self-contained), animation.json and manifest.json to OUT."""
    from .io import RunDir, atomic_write_json, output_dir_problems
    from .report import _make_progress
    from .report.animation import MAX_FRAMES, AnimationError, mujoco_render_status
    from .result import Result
    from .scenario import load_scenario

    problems: list[str] = []
    src = Path(run_dir)
    res = sc = None
    if not (src / "result.npz").is_file():
        problems.append(f"RUN_DIR: got {run_dir!r}; expected a folder written by 'tdsmc simulate' "
                        "(with result.npz)")  # fmt: skip
    else:
        res = _collect(problems, Result.load, src / "result.npz")
        if (src / "scenario.toml").is_file():
            sc = _collect(problems, load_scenario, str(src / "scenario.toml"))
        elif res is not None:
            sc = _collect(problems, lambda: res.scenario)
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= 1000):
        problems.append(f"--fps: got {fps!r}; expected a number > 0 and <= 1000")
    wh = _collect(problems, _parse_size, size)
    if renderer == Renderer.mujoco:
        can, why = mujoco_render_status()
        if not can:
            problems.append(f"--renderer: got 'mujoco', but {why}; expected auto or drawn here")
    out = out if isinstance(out, str) else str(src.resolve().parent / f"{src.resolve().name}-animation")
    o, r = Path(out).resolve(), src.resolve()
    if o == r or o in r.parents or r in o.parents:
        problems.append(f"--out: got {out!r}; expected a folder outside RUN_DIR {run_dir!r} and not "
                        "holding it (the animation would replace or change the run it reads)")  # fmt: skip
    else:
        problems += output_dir_problems(out, "--out")
    if res is not None and not len(res.t):
        problems.append(f"RUN_DIR: {run_dir}/result.npz has no samples; nothing to animate")
    if problems:
        _bad_input(problems)
    run = RunDir(out, command="animate", seed=sc.seed)
    with _make_progress(not quiet) as prog, run as rd:
        try:
            anim = _animate_into(
                rd.path, res, sc, prog, fps=fps, size=wh, renderer=renderer.value, mp4=mp4,
                provenance=f"tdsmc {_version()}; animated from {src.resolve()} (result.npz, "
                "scenario.toml) by: " + _command_line() + ".",
            )  # fmt: skip
        except AnimationError as e:
            _fail(str(e))
        atomic_write_json(rd.path / "animation.json", {
            "source": str(src.resolve()), "controller": res.controller, "plant": res.plant,
            "status": res.status, "renderer": anim.renderer, "note": anim.note, "fps": anim.fps,
            "frames": len(anim.frames), "max_frames": MAX_FRAMES, "size": list(wh),
            "t_first_s": anim.t[0], "t_last_s": anim.t[-1],
            "files": sorted(p.name for p in anim.files.values()),
        })  # fmt: skip
        files = sorted(p.name for p in rd.path.iterdir()) + ["manifest.json"]
    typer.echo(f"{anim.note} {len(anim.frames)} frames at {anim.fps:g} fps of simulated time.")
    if "mp4" not in anim.files and mp4:
        typer.echo("no arm.mp4: ffmpeg is not on the PATH")
    _say_written(run.final, files)


def _frame_progress(prog, what: str, n: int):
    """A progress task for drawing ``n`` frames, updated about ten times (a pipe or a log gets
    one line per update)."""
    task = prog.add_task(what, total=n)
    every = max(1, n // 10)

    def update(k: int, n: int) -> None:
        if k % every == 0 or k == n:
            prog.update(task, completed=k)

    return update


def _animate_into(out: Path, res, sc, prog, *, overview: Path | None = None, fps=None, size=None,
                  renderer: str = "auto", mp4: bool = True, provenance: str = ""):  # fmt: skip
    """Write arm.gif (arm.mp4) and report.html of the run ``res`` into ``out``; return the
    :class:`~tdsmc.report.animation.Animation`."""
    from .report.animation import FPS, SIZE, arm_motion, write_animation
    from .report.run_page import write_run_page

    motion = arm_motion(res, sc, fps=fps or FPS)
    anim = write_animation(
        motion, out, size=size or SIZE, renderer=renderer, mp4=mp4,
        progress=_frame_progress(prog, f"animating the arm ({motion.n_frames} frames)",
                                 motion.n_frames),
    )  # fmt: skip
    anim.caption = (f"The arm of this run (arm.gif: {motion.n_frames} frames at {motion.fps:g} "
                    "frames per second of simulated time), the joints red while "
                    "|τ_cmd| > τ_max.")  # fmt: skip
    links = {p.name: p.name for p in anim.files.values()}
    if not provenance:
        provenance = (f"tdsmc {_version()}; command: {_command_line()}. The files: result.npz "
                      "(every array), metrics.json, scenario.toml, run.json, manifest.json.")  # fmt: skip
    write_run_page(out, res, anim, scenario=sc, links=links, provenance=provenance,
                   overview_png=overview.read_bytes() if overview is not None else None)  # fmt: skip
    return anim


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
    from .report.progress import mark_kernels_compiled

    mark_kernels_compiled(plant)


def _simulating_text(what: str, plant: str = "closed-form") -> str:
    from .report.progress import kernels_cached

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


@app.command(short_help="The paper's section 4 as a self-contained HTML report.")
@_guard
def reproduce(
    out: str = _out_option(
        "tdsmc-reproduce",
        "Output folder (created; a folder holding an earlier run is replaced, one holding "
        "other files is refused).",
    ),
    plant: PlantChoice = typer.Option(
        PlantChoice.both, "--plant", metavar="PLANT", help="closed-form, mujoco or both."
    ),
    scenario: str = typer.Option(
        "paper", "--scenario", "-s", metavar="NAME|FILE", help="Scenario name or TOML path."
    ),
    progress: bool = typer.Option(
        True,
        "--progress/--no-progress",
        help="Progress: a bar on a terminal, one line per stage on stderr otherwise.",
        show_default=False,
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress messages."),
    workers: int = typer.Option(
        None,
        "--workers",
        metavar="N",
        help="Processes rendering figures (default: one per CPU, at most 4).",
    ),
) -> None:
    """Run section 4 of the paper (and Remark 1) for NTSMC, NFTSMC, GNTSMC and the proposed
    controller and write a self-contained report to OUT: report.html (figures embedded),
    figures/*.png and *.pdf, tables/*.csv, summary.json, scenario.toml, run.json and
    manifest.json.

    Exits 1 if a run failed or diverged (the report is still written)."""
    from .io import output_dir_problems
    from .report import reproduce as _reproduce
    from .scenario import load_scenario

    problems: list[str] = []
    sc = _collect(problems, load_scenario, scenario)
    if workers is not None and workers < 1:
        problems.append(f"--workers: got {workers}; expected an integer >= 1")
    problems += output_dir_problems(out, "--out")
    if problems:
        _bad_input(problems)
    plants = ("closed-form", "mujoco") if plant == PlantChoice.both else (plant.value,)
    summary = _reproduce(
        sc, out, plants=plants, progress=progress and not quiet, workers=workers
    )
    w0, w1 = summary["rmse_window_s"]
    typer.echo(
        f"RMSE [rad] over {w0:g}-{w1:g} s ({summary['primary_plant']} plant; paper's Table 2):"
    )
    for c, vals in summary["rmse"].items():
        ours = "  ".join(f"{v:.3e}" if v is not None else "   n/a   " for v in vals)
        paper = "  ".join(f"{v:.3e}" for v in summary["paper_rmse"][c])
        typer.echo(f"  {c:<9} {ours}   (paper {paper})")
    t = summary["timing_s"]
    typer.echo(
        f"wrote {Path(out).resolve() / 'report.html'} in {summary['wall_time_s']:.1f} s "
        f"(simulation {t['simulation_s']:.1f} s, figures {t['figures_s']:.1f} s)"
    )
    failed = [
        f"{c}/{p}: {s}" for c, d in summary["status"].items() for p, s in d.items() if s != "ok"
    ]
    if failed:
        typer.secho(
            "runs that did not complete: " + ", ".join(failed), fg=typer.colors.RED, err=True
        )
        raise typer.Exit(code=EXIT_RUN_FAILED)


@app.command(short_help="Fixed-time settling-time bounds (Remark 1, proposed).")
@_guard
def bounds() -> None:
    """Print the fixed-time settling-time bounds: Remark 1 (MT1-3) and the proposed
    controller's T_s, T_r, T_c."""
    from . import fixedtime
    from .controllers import ProposedParams

    for name, sys_ in zip(("MT1", "MT2", "MT3"), fixedtime.remark1_systems(), strict=True):
        typer.echo(f"{name}: T <= {sys_.bound():.4f} s")
    b = ProposedParams().settling_bounds(3)
    typer.echo("proposed: " + ", ".join(f"{k} = {v:.4f} s" for k, v in b.items()))


@app.command(short_help="Write the FARA AT2 as URDF or MJCF.")
@_guard
def export(
    fmt: str = typer.Argument(..., metavar="FORMAT", help="urdf or mjcf"),
    out: str = _out_option(..., "Output file (replaced atomically if it exists).", "FILE"),
) -> None:
    """Write the FARA AT2 as URDF or MJCF, generated from its parameters."""
    from .io import check_output_file, output_file_problems
    from .robots import export as ex

    problems = []
    if fmt not in ("urdf", "mjcf"):
        problems.append(f"FORMAT: got {fmt!r}; expected urdf or mjcf")
    problems += output_file_problems(out, "--out")
    if problems:
        _bad_input(problems)
    path = check_output_file(out, "--out")
    if fmt == "urdf":
        ex.write_urdf(path)
    else:
        ex.write_mjcf(path)
    typer.echo(f"wrote {path}")


@app.command("export-c", short_help="Write a controller as dependency-free C99 (.h + .c).")
@_guard
def export_c(
    controller: str = typer.Option(
        None, "--controller", "-c", metavar="NAME",
        help="proposed (default; the C export covers the proposed law).", show_default=False,
    ),
    scenario: str = typer.Option(
        "paper", "--scenario", "-s", metavar="NAME|FILE",
        help="'paper' (or another bundled name) or a path to a TOML file.",
    ),
    params: str = typer.Option(
        None, "--params", metavar="FILE",
        help="The controller's parameters from a TOML file (as 'tdsmc simulate --params'). "
        "Default: the robot's default gains.",
    ),
    robot: str = typer.Option(
        None, "--robot", "-r", metavar="NAME|FILE",
        help="Instead of --scenario: a bundled robot (panda, ur5, fara_at2) or a .urdf / .xml "
        "(MJCF) file, on its default task.",
    ),
    out: str = _out_option(..., "Output folder (created if missing); only the generated files "
                           "in it are written, each replaced atomically."),  # fmt: skip
    prefix: str = typer.Option(
        "tdsmc_ctrl", "--prefix", metavar="NAME",
        help="C name prefix and file name: NAME.h, NAME.c, NAME_step, NAME_state.",
    ),
    plant: bool = typer.Option(
        False, "--plant/--no-plant",
        help="Also write the FARA AT2 closed-form plant and reference path as C (PLANT.h, "
        "PLANT.c) for a C closed loop (examples/c).",
    ),
    plant_prefix: str = typer.Option(
        "tdsmc_plant", "--plant-prefix", metavar="PLANT", help="The plant's prefix."
    ),
) -> None:
    """Write the scenario's controller (robot, gains, J_bar, torque limits, sample time) as C99:
    OUT/PREFIX.h and OUT/PREFIX.c, libm only, no heap, no global state, no I/O, every
    parameter baked in. See docs/deployment.md."""
    from .cexport import export_c as _export_c

    for name, value in (("--controller", controller), ("--params", params), ("--robot", robot)):
        if value is not None and not isinstance(value, str):  # called as a function
            _bad_input([f"{name}: got {value!r}; expected text"])
    res = _export_c(scenario, controller, out=out, robot=robot, params=params, prefix=prefix,
                    plant=plant, plant_prefix=plant_prefix)  # fmt: skip
    inp = res.inputs
    typer.echo(f"{inp.controller.name} for {inp.n_dof} joint(s) ({inp.robot}, K = "
               f"{inp.sample_time:g} s), scenario {inp.scenario.name} "
               f"(sha256 {inp.scenario_sha256[:12]})")  # fmt: skip
    typer.echo("wrote " + ", ".join(str(p) for p in res.files))


@app.command("rt-bench", short_help="A controller step at a fixed rate on the wall clock: "
             "Python, C via ctypes, native C.")
@_guard
def rt_bench(
    controller: str = typer.Option(
        None, "--controller", "-c", metavar="NAME", help="proposed (default).",
        show_default=False,
    ),
    scenario: str = typer.Option(
        "paper", "--scenario", "-s", metavar="NAME|FILE",
        help="'paper' or a TOML file on the FARA AT2 (the simulated plant is its closed form).",
    ),
    params: str = typer.Option(
        None, "--params", metavar="FILE", help="The controller's parameters from a TOML file."
    ),
    seconds: float = typer.Option(
        10.0, "--seconds", metavar="S", help="Wall-clock seconds per loop (0 < S <= 3600)."
    ),
    rate: float = typer.Option(1000.0, "--rate", metavar="HZ", help="Loop rate (1 to 20000 Hz)."),
    modes: str = typer.Option(
        "python,ctypes,native", "--modes", metavar="LIST",
        help="Comma-separated loops to run: python, ctypes, native.",
    ),
    out: str = _out_option(..., "Output folder: rt_bench.json, rt_bench.md, rt_bench.png, "
                           "samples.npz, manifest.json."),  # fmt: skip
) -> None:
    """Run the controller step at a fixed rate against the simulated FARA AT2 on the wall clock,
    three ways (tdsmc's make_step from Python, the exported C step through ctypes, the native
    C loop with clock_nanosleep on absolute deadlines); report step-time percentiles, wake-up
    latency and deadline misses as a table and a histogram figure. Needs a C compiler (cc, or
    `pip install ziglang`)."""
    import numpy as np

    from .cexport.build import CompileError, find_compiler
    from .cexport.rtbench import MODES, figure, table
    from .cexport.rtbench import rt_bench as _rt_bench
    from .io import (
        RunDir,
        atomic_write_bytes,
        atomic_write_json,
        atomic_write_text,
        output_dir_problems,
    )
    from .report import save_figure

    problems = []
    chosen = [m.strip() for m in str(modes).split(",") if m.strip()]
    bad = [m for m in chosen if m not in MODES]
    if bad or not chosen:
        problems.append(f"--modes: got {modes!r}; expected a comma-separated list of "
                        f"{', '.join(MODES)}")  # fmt: skip
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= 3600):
        problems.append(f"--seconds: got {seconds!r}; expected a number > 0 and <= 3600")
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and 1 <= rate <= 20000):
        problems.append(f"--rate: got {rate!r}; expected a number from 1 to 20000 (Hz)")
    if find_compiler() is None:
        problems.append("no C compiler: install cc/gcc/clang, or `pip install ziglang`")
    problems += output_dir_problems(out, "--out")
    if problems:
        _bad_input(problems)
    typer.echo(f"rt-bench: {', '.join(chosen)}, {seconds:g} s each at {rate:g} Hz ...", err=True)
    try:
        rep = _rt_bench(scenario, controller, params=params if isinstance(params, str) else None,
                        seconds=float(seconds), rate=float(rate), modes=tuple(chosen))  # fmt: skip
    except CompileError as e:
        typer.secho(f"error: {e}", fg=typer.colors.RED, err=True)
        raise typer.Exit(code=EXIT_RUN_FAILED) from None
    except RuntimeError as e:
        typer.secho(f"error: {e}", fg=typer.colors.RED, err=True)
        raise typer.Exit(code=EXIT_RUN_FAILED) from None
    md = table(rep)
    m = rep["machine"]
    head = (f"{rep['controller']}, {rep['n_dof']} joints, {rep['rate_hz']:g} Hz, "
            f"{rep['seconds']:g} s per loop, times in us; {m['cpu']}, {m['logical_cpus']} "
            f"logical CPUs, load average {m['load_average_1_5_15']}")  # fmt: skip
    with RunDir(out, command="rt-bench") as rd:
        summary = {k: v for k, v in rep.items() if k != "samples"}
        atomic_write_json(rd.path / "rt_bench.json", summary)
        atomic_write_text(rd.path / "rt_bench.md", head + "\n\n" + md + "\n")
        import io as _io

        buf = _io.BytesIO()
        np.savez(buf, **{f"{k}_{w}_ns": a for k, (s, wk) in rep["samples"].items()
                         for w, a in (("step", s), ("wake", wk))})  # fmt: skip
        atomic_write_bytes(rd.path / "samples.npz", buf.getvalue())
        save_figure(figure(rep), rd.path / "rt_bench.png")
        files = sorted(p.name for p in rd.path.iterdir()) + ["manifest.json"]
    typer.echo(head)
    typer.echo(md)
    _say_written(Path(out), files)


@app.command(short_help="Validate a scenario file without running anything.")
@_guard
def check(scenario: str = typer.Argument(..., help="Scenario name or TOML path.")) -> None:
    """Validate a scenario without running it: every check a run makes before it starts
    (fields, reference path, initial state, memory), all problems at once; print the TDE
    condition of the proposed controller's J_bar (the worst ||I - M(q)^-1 J_bar|| along the
    reference, < 1 needed) and where, and for a Cartesian path the worst point of each of its
    checks (IK residual, joint position and velocity limits, distance to singularity)."""
    from .controllers import ControllerError
    from .gains import REFERENCE_STRIDE, mass_along_reference, tde_condition
    from .reference import path_checks
    from .resolve import preflight
    from .scenario import ScenarioError
    from .sim import controller_for

    try:
        pf = preflight(scenario)
        ctrl = controller_for(pf.scenario, "proposed")
        t, Ms = mass_along_reference(pf.scenario, pf.reference)
        checks = path_checks(pf.scenario, pf.reference)
    except (ScenarioError, ControllerError) as e:
        _fail(str(e))
    typer.echo(f"{scenario}: valid ({pf.summary()})")
    if checks is not None:
        typer.echo("Cartesian path, worst point of each check:")
        for line in checks.lines():
            typer.echo(f"  {line}")
    worst, k = tde_condition(Ms, ctrl.J_bar)
    q = pf.reference.q[k * REFERENCE_STRIDE]
    typer.echo(
        f"TDE condition, proposed J_bar = [{', '.join(f'{x:.4g}' for x in ctrl.J_bar)}]: worst "
        f"||I - M(q)^-1 J_bar|| = {worst:.4f} (< 1 needed) at t = {t[k]:.4g} s, "
        f"q_ref = [{', '.join(f'{x:.4g}' for x in q)}] rad"
    )


# ------------------------------------------------------------------------------------ tuning


@app.command(short_help="Tune a controller's gains (Optuna TPE); resumable.")
@_guard
def tune(
    controller: str = typer.Option(
        ...,
        "--controller",
        "-c",
        metavar="NAME|all",
        help="A controller with a search space (proposed, ntsmc, nftsmc, gntsmc, ctc, pdg), or "
        "'all': the study's controllers (else the paper's four), one sub-folder each.",
    ),
    scenario: str = typer.Option(
        None,
        "--scenario",
        "-s",
        metavar="NAME|FILE",
        help="Tune on this scenario's default conditions (docs/tuning.md; default: paper).",
    ),
    study: str = typer.Option(
        None,
        "--study",
        metavar="STUDY.toml",
        help="Tune on the sampled conditions of a study file (and read its [tune] table).",
    ),
    trials: int = typer.Option(
        None,
        "--trials",
        "-n",
        metavar="N",
        help="Trials per controller, failed ones included (default: the study's [tune] trials).",
    ),
    out: str = _out_option(..., "Tuning folder (optuna.db, best.toml, trials.csv, tune.json; "
                           "rerunning the same command resumes)."),  # fmt: skip
    seed: int = typer.Option(
        None, "--seed", metavar="N", help="Sampler seed (default: the study's [tune] seed, or 0)."
    ),
    workers: int = typer.Option(
        None,
        "--workers",
        metavar="N",
        help="Threads running a trial's conditions (default: one per CPU).",
    ),
    restart: bool = typer.Option(
        False, "--restart", help="Discard the tuning in OUT and start over."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress messages."),
) -> None:
    """Tune a controller's gains with Optuna (TPE, seeded) over its declared search space
    (every trial meets the paper's conditions; J_bar is not tuned), minimising the mean over
    fixed conditions of RMSE plus effort and chattering penalties (docs/tuning.md); a trial
    whose run diverges is FAILED. Writes OUT/best.toml (load it with 'tdsmc simulate
    --params'), OUT/trials.csv, OUT/tune.json and OUT/optuna.db. Rerunning the same command
    resumes a killed tuning. With --controller all and a study whose [tune] table sets
    holdout_seed and holdout_samples, every controller is tuned with the same budget and then
    compared with its paper gains on held-out conditions (OUT/comparison.json, .csv).

    Exits 1 if a controller had no completed trial, 130 on Ctrl-C (rerun to resume)."""
    from .tune import tune as _tune

    try:
        summaries = _tune(controller, scenario=scenario, study=study, trials=trials, out=out,
                          seed=seed, workers=workers, restart=restart, progress=not quiet)  # fmt: skip
    except KeyboardInterrupt:  # Optuna's store keeps every finished trial; the one running is redone
        typer.secho(f"interrupted: the finished trials are stored in {out}; rerun the same "
                    "command to resume", fg=typer.colors.YELLOW, err=True)  # fmt: skip
        raise typer.Exit(code=EXIT_INTERRUPTED) from None
    bad = []
    for s in summaries:
        best = "no completed trial" if s.best_value is None else (
            f"best J = {s.best_value:.4g} (trial {s.best_index})")  # fmt: skip
        typer.echo(f"{s.controller}: {s.n_trials} trial{'s' * (s.n_trials != 1)} ({s.n_run} run "
                   f"now), {s.n_complete} "
                   f"complete, {s.n_diverged} diverged; {best}; wrote {s.out}/")  # fmt: skip
        if s.best_value is None:
            bad.append(s.controller)
    comp = Path(out) / "comparison.json"
    if controller == "all" and comp.exists():
        typer.echo(f"held-out comparison: {comp}")
    if bad:
        typer.secho(f"no completed trial for {', '.join(bad)} (every trial diverged); exit code "
                    f"{EXIT_RUN_FAILED}", fg=typer.colors.RED, err=True)  # fmt: skip
        raise typer.Exit(code=EXIT_RUN_FAILED)


# ----------------------------------------------------------------------------------- studies

study_app = typer.Typer(
    help="Studies: many runs over sampled conditions, stored crash-safely in DIR/study.db "
    "(run, resume, export, rerun one row). See docs/studies.md.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
app.add_typer(study_app, name="study", short_help="Many runs over sampled conditions: run, export, rerun, report.")


@study_app.command("run", short_help="Run (or resume) a study into a folder.")
@_guard
def study_run(
    study_file: str = typer.Argument(..., metavar="STUDY.toml", help="The study file."),
    out: str = _out_option(..., "Study folder (holds study.db; rerunning resumes)."),
    workers: int = typer.Option(
        None, "--workers", metavar="N", help="Threads running simulations (default: one per CPU)."
    ),
    scheduler: str = typer.Option(
        None,
        "--scheduler",
        metavar="ADDRESS",
        help="Run on an existing Dask distributed cluster, e.g. tcp://127.0.0.1:8786.",
    ),
    restart: bool = typer.Option(
        False, "--restart", help="Discard the results in OUT and start the study over."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress messages."),
) -> None:
    """Plan the study (every condition pre-flighted first), store the plan in OUT/study.db and
    run every planned run that has no result yet, storing each as it finishes. Rerunning the
    same command resumes; a different study into the same OUT is refused unless --restart.

    Exits 1 if some runs failed or diverged (the study itself completed) or the Dask cluster
    failed under it; 130 on Ctrl-C (the runs in flight are finished and stored; rerunning
    resumes)."""
    from .studies.runner import StudyClusterError, StudyDiskFull, StudyInterrupted, run_study

    problems: list[str] = []
    if workers is not None and workers < 1:
        problems.append(f"--workers: got {workers}; expected an integer >= 1")
    if scheduler is not None and not scheduler.startswith(("tcp://", "tls://", "inproc://")):
        problems.append(f"--scheduler: got {scheduler!r}; expected an address such as "
                        "tcp://HOST:PORT")  # fmt: skip
    if problems:
        _bad_input(problems)
    try:
        s = run_study(study_file, out, workers=workers, scheduler=scheduler, restart=restart,
                      progress=not quiet)  # fmt: skip
    except StudyInterrupted as e:
        typer.secho(f"study: {e}", fg=typer.colors.YELLOW, err=True)
        raise typer.Exit(code=EXIT_INTERRUPTED) from None
    except KeyboardInterrupt:  # while planning: the store holds a whole plan or nothing
        typer.secho("study: interrupted before any run started; nothing new was stored",
                    fg=typer.colors.YELLOW, err=True)  # fmt: skip
        raise typer.Exit(code=EXIT_INTERRUPTED) from None
    except (StudyClusterError, StudyDiskFull) as e:
        typer.secho(f"error: {e}", fg=typer.colors.RED, err=True)
        raise typer.Exit(code=EXIT_RUN_FAILED) from None
    typer.echo(
        f"study: {s.n_planned} runs, {s.n_ok} ok, {s.n_failed} failed ({s.n_run} run now, "
        f"{s.n_already_done} done before) in {s.wall_time_s:.1f} s; results in "
        f"{Path(out) / 'study.db'}"
    )
    if s.n_failed:
        typer.secho(f"{s.n_failed} runs did not complete ('tdsmc study export' lists them); "
                    f"exit code {EXIT_RUN_FAILED}", fg=typer.colors.RED, err=True)  # fmt: skip
        raise typer.Exit(code=EXIT_RUN_FAILED)


@study_app.command("export", short_help="One row per run as CSV (or Parquet).")
@_guard
def study_export(
    directory: str = typer.Argument(..., metavar="DIR", help="A study folder."),
    csv: str = typer.Option(None, "--csv", metavar="FILE", help="Write a CSV file."),
    parquet: str = typer.Option(
        None, "--parquet", metavar="FILE", help="Write a Parquet file (needs pyarrow)."
    ),
) -> None:
    """Write one row per planned run: run_id, controller, seed, status, one column per factor
    (its dotted path) and one per metric (rmse_1 .. rmse_n, ...); empty (null) where a value
    does not exist or the run has no result yet (status 'pending'). Files are written
    atomically."""
    from .io import output_file_problems
    from .studies.export import export_csv, export_parquet, parquet_problem

    problems: list[str] = []
    if csv is None and parquet is None:
        problems.append("expected --csv FILE and/or --parquet FILE")
    if csv is not None:
        problems += output_file_problems(csv, "--csv")
    if parquet is not None:
        problems += output_file_problems(parquet, "--parquet")
        problems += parquet_problem()
    if not (Path(directory) / "study.db").is_file():
        problems.append(f"DIR: got {directory!r}; expected a study folder (with study.db)")
    if problems:
        _bad_input(problems)
    for path, fn in ((csv, export_csv), (parquet, export_parquet)):
        if path is not None:
            n = fn(directory, path)
            typer.echo(f"wrote {path}: {n} rows")


@study_app.command("report", short_help="An HTML report of a study, with its figures as PNG.")
@_guard
def study_report(
    directory: str = typer.Argument(..., metavar="DIR", help="A study folder."),
    out: str = _out_option(None, "Report folder (default: DIR/report; replaced atomically).",
                           metavar="REPORT_DIR"),  # fmt: skip
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress messages."),
) -> None:
    """Write REPORT_DIR/report.html and the same figures as PNG: robustness curves of each
    metric against each factor (median and interquartile band per controller), distributions
    per controller, failure and saturation rates, the worst runs with their 'tdsmc study
    rerun' commands, the study's configuration, seeds and versions; the tables as CSV. Reads
    the store only (no simulation); a study still running or interrupted gets a report of the
    rows stored so far."""
    from .io import output_dir_problems

    out = out if isinstance(out, str) else str(Path(directory) / "report")
    problems = output_dir_problems(out, "--out")
    if not (Path(directory) / "study.db").is_file():
        problems.append(f"DIR: got {directory!r}; expected a study folder (with study.db)")
    if problems:
        _bad_input(problems)
    from .report.study import write_study_report

    if not quiet:
        typer.echo("study report: drawing the figures", err=True)
    final = write_study_report(directory, out)
    files = sorted(p.name for p in Path(final).iterdir())
    _say_written(Path(final), files)


@study_app.command("rerun", short_help="Rerun one row of a study as an ordinary run folder.")
@_guard
def study_rerun(
    directory: str = typer.Argument(..., metavar="DIR", help="A study folder."),
    run_id: str = typer.Argument(..., metavar="RUN_ID", help="A run id, e.g. c00017-proposed."),
    out: str = _out_option(..., "Output folder, as 'tdsmc simulate --out'."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress messages."),
) -> None:
    """Rerun one planned run exactly (same scenario, seed and controller) and write it as
    'tdsmc simulate' does; report whether its metrics equal the stored row.

    Exits 1 if the run failed or diverged (as 'tdsmc simulate')."""
    import tempfile

    from .io import output_dir_problems
    from .studies.export import rerun_scenario

    problems = output_dir_problems(out, "--out")
    if not (Path(directory) / "study.db").is_file():
        problems.append(f"DIR: got {directory!r}; expected a study folder (with study.db)")
    if problems:
        _bad_input(problems)
    sc, controller, stored = rerun_scenario(directory, run_id)
    with tempfile.TemporaryDirectory(prefix="tdsmc-rerun-") as tmp:
        path = Path(tmp) / f"{run_id}.toml"
        path.write_text(sc.to_toml(), encoding="utf-8")
        code = 0
        try:
            simulate(controller=controller, scenario=str(path), plant=Plant.closed_form,
                     substeps=None, seed=None, duration=None, out=out, quiet=quiet)  # fmt: skip
        except typer.Exit as e:
            code = e.exit_code
    if stored is not None:
        import numpy as np

        from .io import loads_strict
        from .result import Result
        from .studies.export import compare_metrics

        tau = Result.load(Path(out) / "result.npz").tau_applied
        peak = np.max(np.abs(tau), axis=0).tolist() if len(tau) else None
        metrics = loads_strict((Path(out) / "metrics.json").read_text(encoding="utf-8"))
        diffs = compare_metrics(metrics, stored, peak)
        if diffs:
            typer.secho(f"{run_id}: differs from the stored row: {', '.join(diffs)}",
                        fg=typer.colors.RED, err=True)  # fmt: skip
        else:
            typer.echo(f"{run_id}: metrics equal the stored row exactly")
    if code:
        raise typer.Exit(code=code)


if __name__ == "__main__":  # pragma: no cover
    app()
