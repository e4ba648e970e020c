"""``tdsmc check``: every check a run makes before it starts, without running."""

from __future__ import annotations

import typer

from .app import (
    PlantChoice,
    _fail,
    _guard,
    app,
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
) -> None:  # fmt: skip
    """Validate a scenario without running it: every check a run makes before it starts
    (fields, reference path, initial state, memory, torque feasibility; with --plant mujoco
    MuJoCo's model against the compiled one), all problems at once; print the torque the
    reference needs on each joint (nominal and true plant, the worst sample's time), the TDE
    condition of the proposed controller's J_bar (the worst ||I - M(q)^-1 J_bar|| along the
    reference, < 1 needed) and where, with a warning near 1, and for a Cartesian path the worst
    point of each of its checks (IK residual, joint position and velocity limits, distance to
    singularity)."""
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
    typer.echo(f"{scenario}: valid ({pf.summary()})")
    for line in lines:
        typer.echo(line)
    if warning:
        typer.secho(warning, fg=typer.colors.YELLOW)
