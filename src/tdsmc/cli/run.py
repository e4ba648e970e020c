"""The commands that run: ``simulate`` (and its animation), ``animate``, ``reproduce``, ``bounds``."""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path

import typer

from .app import (
    EXIT_RUN_FAILED,
    Plant,
    PlantChoice,
    _apply_overrides,
    _bad_input,
    _collect,
    _command_line,
    _controller_named,
    _controller_on,
    _fail,
    _guard,
    _has_none,
    _mark_compiled,
    _out_option,
    _say_written,
    _simulating_text,
    _version,
    app,
    controller_names_help,
)

_CONTROLLER_HELP = controller_names_help()


@app.command(short_help="One closed-loop simulation, written to a folder.")
@_guard
def simulate(
    controller: str = typer.Option(
        None,
        "--controller",
        "-c",
        metavar="NAME",
        help=_CONTROLLER_HELP,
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
        help="A bundled robot (panda, ur5, fara_at2), a URDF name of an installed "
        "example-robot-data (ur10_robot, kinova, ...) or a .urdf / .xml (MJCF) file, on its "
        "default task; with --scenario FILE (without [robot]) that file's fields on it.",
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
    from .. import controllers as C
    from ..io import RunDir, atomic_write_json, atomic_write_text, output_dir_problems, versions
    from ..report import _json_clean, _make_progress, overview_figure, save_figure
    from ..scenario import Scenario, load_scenario
    from ..sim import simulate as _simulate

    problems: list[str] = []
    if not isinstance(robot, str):  # also when called as a function without it (rerun)
        robot = None
    if not isinstance(params, str):
        params = None
    if robot is not None and scenario != "paper":  # the file's fields on the robot's defaults
        sc = _collect(problems, load_scenario, scenario, robot)
    elif robot is not None:
        sc = _collect(problems, Scenario.for_robot, robot)
    else:
        sc = _collect(problems, load_scenario, scenario)
    ctrl = _controller_named(problems, controller, params)
    if sc is not None:
        sc = _collect(problems, _apply_overrides, sc, substeps, seed, duration)
    if sc is not None and ctrl is not None:  # the robot's default gains and J_bar
        # parameters (a file, or an object when called as a function: rerun) are used as given;
        # a name, or none (proposed), gets the robot's default gains and J_bar
        given = params is not None or not (controller is None or isinstance(controller, str))
        ctrl = _controller_on(problems, sc, ctrl, params, given)
    if params is not None and sc is not None and ctrl is not None:  # per-joint lengths
        try:
            ctrl.pack(sc.n_dof, sc.time.sample_time_s, sc.tau_max_array())
        except C.ControllerError as e:
            problems += [f"{params}: params.{ln.split('.', 1)[-1]}" for ln in str(e).splitlines()]
    if sc is not None and ctrl is not None and not problems:  # the pre-flight, before any work
        from ..resolve import preflight

        _collect(problems, preflight, sc, ctrl, plant.value)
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
    if m.get("funnel_left"):  # a prescribed-performance law whose error left its funnel
        left = ", ".join(f"joint {i + 1} at {v:.4g} s"
                         for i, v in enumerate(m["funnel_exit_time_s"]) if v is not None)  # fmt: skip
        typer.secho(f"the error left the funnel (the prescribed performance was not kept): "
                    f"{left}", fg=typer.colors.YELLOW)  # fmt: skip
    elif "funnel_left" in m:
        typer.echo("the error stayed inside the funnel on every joint")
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
    from ..io import RunDir, atomic_write_json, output_dir_problems
    from ..report import _make_progress
    from ..report.animation import MAX_FRAMES, AnimationError, mujoco_render_status
    from ..result import Result
    from ..scenario import load_scenario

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
    from ..report.animation import FPS, SIZE, arm_motion, write_animation
    from ..report.run_page import write_run_page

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
    from ..io import output_dir_problems
    from ..report import reproduce as _reproduce
    from ..scenario import load_scenario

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
    from .. import fixedtime
    from ..controllers import ProposedParams

    for name, sys_ in zip(("MT1", "MT2", "MT3"), fixedtime.remark1_systems(), strict=True):
        typer.echo(f"{name}: T <= {sys_.bound():.4f} s")
    b = ProposedParams().settling_bounds(3)
    typer.echo("proposed: " + ", ".join(f"{k} = {v:.4f} s" for k, v in b.items()))


