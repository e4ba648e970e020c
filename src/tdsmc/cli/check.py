"""``tdsmc check``: every check a run makes before it starts, without running."""

from __future__ import annotations

import typer

from .app import (  # noqa: F401
    EXIT_BAD_INPUT,
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    Plant,
    PlantChoice,
    _apply_overrides,
    _bad_input,
    _collect,
    _command_line,
    _fail,
    _figure_error,
    _guard,
    _has_none,
    _input_errors,
    _mark_compiled,
    _os_message,
    _out_option,
    _say_interrupted,
    _say_written,
    _simulating_text,
    _version,
    app,
)


@app.command(short_help="Validate a scenario file without running anything.")
@_guard
def check(scenario: str = typer.Argument(..., help="Scenario name or TOML path.")) -> None:
    """Validate a scenario without running it: every check a run makes before it starts
    (fields, reference path, initial state, memory), all problems at once; print the TDE
    condition of the proposed controller's J_bar (the worst ||I - M(q)^-1 J_bar|| along the
    reference, < 1 needed) and where, and for a Cartesian path the worst point of each of its
    checks (IK residual, joint position and velocity limits, distance to singularity)."""
    from ..controllers import ControllerError
    from ..gains import REFERENCE_STRIDE, mass_along_reference, tde_condition
    from ..reference import path_checks
    from ..resolve import preflight
    from ..scenario import ScenarioError
    from ..sim import controller_for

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


