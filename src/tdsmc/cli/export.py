"""The commands that write a controller or a robot out: ``export`` (URDF / MJCF), ``export-c``
(C99) and ``rt-bench`` (a step on the wall clock)."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from .app import (
    EXIT_RUN_FAILED,
    _bad_input,
    _guard,
    _out_option,
    _say_written,
    app,
)


@app.command(short_help="Write the FARA AT2 as URDF or MJCF.")
@_guard
def export(
    fmt: str = typer.Argument(..., metavar="FORMAT", help="urdf or mjcf"),
    out: str = _out_option(..., "Output file (replaced atomically if it exists).", "FILE"),
) -> None:
    """Write the FARA AT2 as URDF or MJCF, generated from its parameters."""
    from ..io import check_output_file, output_file_problems
    from ..robots import export as ex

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
        help="proposed (default), adaptive_tde, adaptive_s, adaptive_gain, ppc (any arm); "
        "ntsmc, nftsmc, gntsmc, ctc (model-based: the FARA AT2's closed form only).",
        show_default=False,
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
    parameter baked in; its step equals tdsmc's compiled step to the bit (with glibc's libm).
    The model-free laws (proposed and the adaptive ones) for any arm; the model-based
    baselines (ntsmc, nftsmc, gntsmc, ctc) for the FARA AT2's closed form, whose nominal model
    the C evaluates (another arm: an error, exit 2). See docs/deployment.md."""
    from ..cexport import export_c as _export_c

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
    rt_setup: bool = typer.Option(
        True, "--rt-setup/--no-rt-setup",
        help="The native loop locks its memory (mlockall) and asks for SCHED_FIFO where "
        "permitted; the report says which took effect.",
    ),
) -> None:
    """Run the controller step at a fixed rate against the simulated FARA AT2 on the wall clock,
    three ways (tdsmc's make_step from Python, the exported C step through ctypes, the native
    C loop with clock_nanosleep on absolute deadlines); report step-time percentiles, wake-up
    latency and deadline misses as a table and a histogram figure. Needs a C compiler (cc, or
    `pip install ziglang`)."""
    import numpy as np

    from ..cexport.build import CompileError, find_compiler
    from ..cexport.rtbench import MODES, figure, table
    from ..cexport.rtbench import rt_bench as _rt_bench
    from ..io import (
        RunDir,
        atomic_write_bytes,
        atomic_write_json,
        atomic_write_text,
        output_dir_problems,
    )
    from ..report import save_figure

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
                        seconds=float(seconds), rate=float(rate), modes=tuple(chosen),
                        rt_setup=bool(rt_setup))  # fmt: skip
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
    if "native" in rep["results"]:
        head += f"; native loop: {rep['results']['native']['rt_setup']}"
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


