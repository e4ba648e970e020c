"""``tdsmc check``: every check a run makes before it starts, without running."""

from __future__ import annotations

import typer

from .app import (
    PlantChoice,
    _bad_input,
    _controller_named,
    _controller_on,
    _fail,
    _guard,
    app,
    controller_names_help,
)


@app.command(short_help="Validate a scenario file without running anything.")
@_guard
def check(
    scenario: str = typer.Argument(..., help="Scenario name or TOML path."),
    plant: PlantChoice = typer.Option(
        PlantChoice.closed_form, "--plant", metavar="PLANT",
        help="closed-form, mujoco or both: also check that MuJoCo reads the robot and agrees "
        "with the compiled plant.",
    ),
    controller: str = typer.Option(
        None, "--controller", "-c", metavar="NAME",
        help="Also check this controller on the scenario, with the robot's default gains: "
        "the checks a run of it makes (its J_bar's TDE condition, an adaptive law's box or "
        "interval, a funnel around the initial error). " + controller_names_help(),
    ),
    params: str = typer.Option(
        None, "--params", metavar="FILE",
        help="Also check these controller parameters on the scenario (a TOML file as "
        "simulate --params takes).",
    ),
) -> None:  # fmt: skip
    """Validate a scenario without running it: every check a run makes before it starts
    (fields, reference path, initial state, memory, torque feasibility; with --plant mujoco
    MuJoCo's model against the compiled one), all problems at once; print the torque the
    reference needs on each joint (nominal and true plant, the worst sample's time), the TDE
    condition of the proposed controller's J_bar (the worst ||I - M(q)^-1 J_bar|| along the
    reference, < 1 needed) and where, with a warning near 1, and for a Cartesian path the worst
    point of each of its checks (IK residual, joint position and velocity limits, distance to
    singularity). With --controller or --params, also the controller's checks a run of it
    makes on this scenario (the TDE condition of its J_bar, an adaptive law's box or interval
    derived from the robot, a funnel around the initial error), all problems at once."""
    from ..controllers import ControllerError
    from ..resolve import preflight
    from ..resolve.feasibility import check_report
    from ..scenario import ScenarioError

    plants = ["closed-form", "mujoco"] if plant is PlantChoice.both else [plant.value]
    try:
        pf = preflight(scenario, plant=plants)
        lines, warning = check_report(pf)
    except (ScenarioError, ControllerError) as e:
        _fail(str(e))
    ctrl_line = None
    if controller is not None or params is not None:
        ctrl_line = _checked_controller(pf.scenario, controller, params)
    typer.echo(f"{scenario}: valid ({pf.summary()})")
    for line in lines:
        typer.echo(line)
    if ctrl_line:
        typer.echo(ctrl_line)
    if warning:
        typer.secho(warning, fg=typer.colors.YELLOW)


def _checked_controller(sc, controller: str | None, params: str | None) -> str:
    """The controller's checks on ``sc`` as a run makes them (exit 2 with every problem), and
    the line that says what was checked."""
    from .. import controllers as C

    problems: list[str] = []
    ctrl = _controller_named(problems, controller, params)
    if ctrl is not None:
        ctrl = _controller_on(problems, sc, ctrl, params, given=params is not None)
    if problems:
        _bad_input(problems)
    what = f"--params {params}" if params is not None else "the robot's default gains"
    extra = ""
    if isinstance(ctrl, C.ExtendedParams):
        pairs = zip(ctrl.J_min, ctrl.J_max, strict=True)  # equivalent (False): both have n_dof entries (checked)  # pragma: no mutate
        box = ", ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in pairs)
        extra = f"; J_bar box per joint {box}"
    elif isinstance(ctrl, C.AdaptiveScheduledParams):
        lo, hi = ctrl.bounds()
        extra = f"; beta interval [{lo:g}, {hi:g}]"
    return f"controller {ctrl.name} ({what}): valid on this scenario{extra}"
