"""The ``tdsmc`` command line."""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import typer

app = typer.Typer(
    help="Time-delay nonsingular fast terminal sliding mode control for robot manipulators: "
    "simulate the paper's controllers, reproduce its experiment, export the robot.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


class Plant(str, Enum):
    closed_form = "closed-form"
    mujoco = "mujoco"


class PlantChoice(str, Enum):
    closed_form = "closed-form"
    mujoco = "mujoco"
    both = "both"


def _fail(msg: str) -> None:
    typer.secho(f"error: {msg}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code=2)


@app.command()
def simulate(
    controller: str = typer.Option(
        "proposed", "--controller", "-c", help="proposed, ntsmc, nftsmc, gntsmc or ctc."
    ),
    scenario: str = typer.Option(
        "paper",
        "--scenario",
        "-s",
        help="'paper' (or another bundled name) or a path to a TOML file.",
    ),
    plant: Plant = typer.Option(Plant.closed_form, "--plant", help="Plant model."),
    substeps: int = typer.Option(
        None, "--substeps", help="RK4 substeps per sample (default: the scenario's)."
    ),
    robot: str = typer.Option(
        None,
        "--robot",
        "-r",
        help="Instead of --scenario: a bundled robot (panda, ur5, fara_at2) or a .urdf / .xml "
        "(MJCF) file, on its default task.",
    ),
    out: Path = typer.Option(..., "--out", "-o", help="Output directory."),
) -> None:
    """Run one closed-loop simulation; write result.npz, metrics.json, overview.png, scenario.toml
    and run.json (versions, seed) to OUT."""
    from . import controllers as C
    from .io import atomic_write_json, atomic_write_text, versions
    from .report import overview_figure, save_figure
    from .scenario import Scenario, ScenarioError, load_scenario
    from .sim import controller_for
    from .sim import simulate as _simulate

    try:
        if robot is not None and scenario != "paper":
            raise ValueError("--robot: give either --scenario or --robot (its default task)")
        sc = Scenario.for_robot(robot) if robot is not None else load_scenario(scenario)
        ctrl = controller_for(sc, controller)
        if substeps is not None and substeps < 1:
            raise ValueError(f"--substeps: got {substeps}; expected an integer >= 1")
    except (ScenarioError, C.ControllerError, ValueError) as e:
        _fail(str(e))
    res = _simulate(sc, ctrl, plant=plant.value, substeps=substeps)
    out.mkdir(parents=True, exist_ok=True)
    res.save(out / "result.npz")
    m = res.metrics()
    atomic_write_json(out / "metrics.json", m)
    atomic_write_text(out / "scenario.toml", sc.to_toml())
    atomic_write_json(
        out / "run.json",
        {
            "command": "simulate",
            "controller": ctrl.name,
            "controller_params": ctrl.table(),
            "plant": plant.value,
            "substeps": res.meta["substeps"],
            "seed": sc.seed,
            "versions": versions(),
        },  # fmt: skip
    )
    save_figure(overview_figure(res), out / "overview.png")
    color = typer.colors.GREEN if res.ok else typer.colors.RED
    typer.secho(f"{ctrl.name} on {sc.name} ({plant.value}): {res.message}", fg=color)
    w0, w1 = m["rmse_window_s"]
    rm = ", ".join(f"{v:.3e}" for v in m["rmse"])
    typer.echo(f"RMSE [rad] over {w0:g}-{w1:g} s: {rm}")
    typer.echo(f"wrote {out}/result.npz, metrics.json, overview.png")
    if not res.ok:
        raise typer.Exit(code=1)


@app.command()
def reproduce(
    out: Path = typer.Option(Path("tdsmc-reproduce"), "--out", "-o", help="Output directory."),
    plant: PlantChoice = typer.Option(PlantChoice.both, "--plant", help="Plant(s) to run."),
    scenario: str = typer.Option("paper", "--scenario", "-s", help="Scenario name or TOML path."),
    progress: bool = typer.Option(
        True, "--progress/--no-progress", help="Progress display (only on a terminal)."
    ),
    workers: int = typer.Option(
        None, "--workers", help="Processes rendering figures (default: one per CPU, at most 4)."
    ),
) -> None:
    """Run section 4 of the paper (and Remark 1) for NTSMC, NFTSMC, GNTSMC and the proposed
    controller and write a self-contained report to OUT: report.html (figures embedded),
    figures/*.png and *.pdf, tables/*.csv, summary.json, scenario.toml and run.json."""
    from .report import reproduce as _reproduce
    from .scenario import ScenarioError, load_scenario

    try:
        sc = load_scenario(scenario)
        if workers is not None and workers < 1:
            raise ValueError(f"--workers: got {workers}; expected an integer >= 1")
    except (ScenarioError, ValueError) as e:
        _fail(str(e))
    plants = ("closed-form", "mujoco") if plant == PlantChoice.both else (plant.value,)
    summary = _reproduce(sc, out, plants=plants, progress=progress, workers=workers)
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
        f"wrote {out / 'report.html'} in {summary['wall_time_s']:.1f} s "
        f"(simulation {t['simulation_s']:.1f} s, figures {t['figures_s']:.1f} s)"
    )
    failed = [
        f"{c}/{p}: {s}" for c, d in summary["status"].items() for p, s in d.items() if s != "ok"
    ]
    if failed:
        typer.secho(
            "runs that did not complete: " + ", ".join(failed), fg=typer.colors.RED, err=True
        )
        raise typer.Exit(code=1)


@app.command()
def bounds() -> None:
    """Print the fixed-time settling-time bounds: Remark 1 (MT1-3) and the proposed T_s, T_r, T_c."""
    from . import fixedtime
    from .controllers import ProposedParams

    for name, sys_ in zip(("MT1", "MT2", "MT3"), fixedtime.remark1_systems(), strict=True):
        typer.echo(f"{name}: T <= {sys_.bound():.4f} s")
    b = ProposedParams().settling_bounds(3)
    typer.echo("proposed: " + ", ".join(f"{k} = {v:.4f} s" for k, v in b.items()))


@app.command()
def export(
    fmt: str = typer.Argument(..., help="urdf or mjcf"),
    out: Path = typer.Option(..., "--out", "-o", help="Output file."),
) -> None:
    """Write the FARA AT2 as URDF or MJCF, generated from its parameters."""
    from .robots import export as ex

    if fmt == "urdf":
        ex.write_urdf(out)
    elif fmt == "mjcf":
        ex.write_mjcf(out)
    else:
        _fail(f"format: got {fmt!r}; expected urdf or mjcf")
    typer.echo(f"wrote {out}")


@app.command()
def check(scenario: str = typer.Argument(..., help="Scenario name or TOML path.")) -> None:
    """Validate a scenario file without running anything; print the TDE condition of the
    proposed controller's J_bar (the worst ||I - M(q)^-1 J_bar|| along the reference, < 1 needed)."""
    from .controllers import ControllerError
    from .gains import REFERENCE_STRIDE, mass_along_reference, tde_condition
    from .reference import make_reference
    from .scenario import ScenarioError, load_scenario
    from .sim import controller_for

    try:
        sc = load_scenario(scenario)
        ctrl = controller_for(sc, "proposed")
        t, Ms = mass_along_reference(sc)
    except (ScenarioError, ControllerError, ValueError) as e:
        _fail(str(e))
    typer.echo(f"{scenario}: valid ({sc.name}, {sc.n_steps} samples)")
    worst, k = tde_condition(Ms, ctrl.J_bar)
    q = make_reference(sc).q[k * REFERENCE_STRIDE]
    typer.echo(
        f"TDE condition, proposed J_bar = [{', '.join(f'{x:.4g}' for x in ctrl.J_bar)}]: worst "
        f"||I - M(q)^-1 J_bar|| = {worst:.4f} (< 1 needed) at t = {t[k]:.4g} s, "
        f"q_ref = [{', '.join(f'{x:.4g}' for x in q)}] rad"
    )


if __name__ == "__main__":  # pragma: no cover
    app()
