"""The ``tdsmc`` command line.

Exit codes: 0 success; 1 a run that failed or diverged (its outputs are still written); 2 bad
input or usage (every problem is printed as one ``error:`` block before any work; no traceback).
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
#: Ctrl-C (SIGINT) during `tdsmc study run`: 128 + SIGINT, the shell's convention
EXIT_INTERRUPTED = 130

_EPILOG = """\b
Exit codes:
  0  success
  1  a run failed or diverged (its outputs are still written)
  2  bad input or usage (all problems printed, nothing run)

Run 'tdsmc COMMAND --help' for a command's options."""

app = typer.Typer(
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
    from .robots import RobotError
    from .scenario import ScenarioError

    return (ScenarioError, ControllerError, OutputPathError, RobotError, OSError)


def _guard(fn):
    """Run a command; our validation errors become a clean ``error:`` block and exit 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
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
        help="proposed (default), ntsmc, nftsmc, gntsmc, ctc or pdg.",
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
) -> None:
    """Run one closed-loop simulation and write result.npz, metrics.json, overview.png,
    scenario.toml (the scenario as run, overrides included), run.json (versions, seed) and
    manifest.json to OUT.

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
    if robot is not None and scenario != "paper":  # the file's fields on the robot's defaults
        sc = _collect(problems, load_scenario, scenario, robot)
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
        # parameters (a file, or an object when called as a function: rerun) are used as given;
        # a name, or none (proposed), gets the robot's default gains and J_bar
        given = params is not None or not (controller is None or isinstance(controller, str))
        ctrl = _collect(problems, controller_for, sc, ctrl if given else ctrl.name)
    if params is not None and sc is not None and ctrl is not None:  # per-joint lengths
        try:
            ctrl.pack(sc.n_dof, sc.time.sample_time_s, sc.tau_max_array())
        except C.ControllerError as e:
            problems += [f"{params}: params.{ln.split('.', 1)[-1]}" for ln in str(e).splitlines()]
    if sc is not None and ctrl is not None and not problems:  # the pre-flight, before any work
        from .resolve import preflight

        _collect(problems, preflight, sc, ctrl, plant.value)
    problems += output_dir_problems(out, "--out")
    if problems:
        _bad_input(problems)
    run_dir = RunDir(out, command="simulate", seed=sc.seed)
    with _make_progress(not quiet) as prog:
        task = prog.add_task(_simulating_text(f"{ctrl.name} on the {plant.value} plant"), total=1)
        res = _simulate(sc, ctrl, plant=plant.value)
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


def _has_none(obj) -> bool:
    if isinstance(obj, dict):
        return any(_has_none(v) for v in obj.values())
    if isinstance(obj, list):
        return any(_has_none(v) for v in obj)
    return obj is None


def _command_line() -> str:
    import shlex

    return shlex.join(sys.argv)


def _simulating_text(what: str) -> str:
    from .report.progress import kernels_cached

    if kernels_cached():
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


@app.command(short_help="Validate a scenario file without running anything.")
@_guard
def check(
    scenario: str = typer.Argument(..., help="Scenario name or TOML path."),
    plant: PlantChoice = typer.Option(
        PlantChoice.closed_form, "--plant", metavar="PLANT",
        help="closed-form, mujoco or both: also check that MuJoCo reads the robot and agrees "
        "with the compiled plant.",
    ),
) -> None:  # fmt: skip
    """Validate a scenario without running it: every check a run makes before it starts
    (fields, reference path, initial state, memory, torque feasibility; with --plant mujoco
    MuJoCo's model against the compiled one), all problems at once; print the torque the
    reference needs on each joint (nominal and true plant, the worst sample's time), the TDE
    condition of the proposed controller's J_bar (the worst ||I - M(q)^-1 J_bar|| along the
    reference, < 1 needed) and where, with a warning near 1, and for a Cartesian path the worst
    point of each of its checks (IK residual, joint position and velocity limits, distance to
    singularity)."""
    from .controllers import ControllerError
    from .resolve import preflight
    from .resolve.feasibility import check_report
    from .scenario import ScenarioError

    plants = ["closed-form", "mujoco"] if plant is PlantChoice.both else [plant.value]
    try:
        pf = preflight(scenario, plant=plants)
        lines, warning = check_report(pf)
    except (ScenarioError, ControllerError) as e:
        _fail(str(e))
    typer.echo(f"{scenario}: valid ({pf.summary()})")
    for line in lines:
        typer.echo(line)
    if warning:
        typer.secho(warning, fg=typer.colors.YELLOW)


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
    from .studies.runner import StudyClusterError, StudyInterrupted, run_study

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
    except StudyClusterError as e:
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
