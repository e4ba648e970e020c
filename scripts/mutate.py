"""Mutation testing of tdsmc: does the test suite notice when the code is wrong?

A small AST-level mutator (mutmut does not fit the numba kernels: it rewrites functions through
trampolines numba cannot compile). Each mutant changes ONE thing in one source file:

* a comparison flipped: ``<`` <-> ``<=``, ``>`` <-> ``>=``, ``==`` <-> ``!=``, ``is`` <-> ``is not``,
  ``in`` <-> ``not in``;
* an arithmetic operator swapped: ``+`` <-> ``-``, ``*`` <-> ``/``, ``**`` -> ``*``, ``//`` -> ``/``,
  ``%`` -> ``//`` (also in ``+=`` etc.);
* ``and`` <-> ``or``; a unary ``-`` or ``not`` removed;
* a number constant changed (``c`` -> ``c + 1``; floats ``c`` -> ``c * 1.5 + 0.25``); ``True`` <-> ``False``;
* a branch removed: ``if cond:`` without ``else`` -> ``if False:``.

Docstrings, other strings, annotations, f-strings and the arguments of ``raise`` are not
mutated; a line ending in ``# pragma: no mutate`` is skipped. The mutated module (``ast.unparse``
of the whole file) is written into a temporary copy of ``src/``, and the file's targeted tests
run against it in a forked child of a process that has already imported numpy, scipy, numba
(with ``NUMBA_DISABLE_JIT=1``: pure Python, no compilation per mutant), pydantic and pytest.
A mutant is *killed* when a test fails or errors (a collection error included), or when it
runs longer than the time limit
(``--timeout``, default 5x the unmutated run; reported separately as "timeout"). The
unmutated file, unparsed the same way, must pass first (else the run stops).

Usage (from the repository root)::

    python scripts/mutate.py                       # every target of TARGETS
    python scripts/mutate.py src/tdsmc/metrics.py  # one file, its tests from TARGETS
    python scripts/mutate.py src/tdsmc/metrics.py --tests tests/test_metrics_pinned.py
    python scripts/mutate.py --budget 3600 --json mutants.json   # stop after an hour
    python scripts/mutate.py src/tdsmc/metrics.py --survivors-of mutants.json  # after new tests
    python scripts/mutate.py --report mutants.json               # markdown table of a run

It prints one line per surviving mutant (file:line, the change, the mutated line) and a score
per file; ``--json`` writes every mutant with its outcome. Record the results in
docs/reliability.md ("Mutation testing").
"""

from __future__ import annotations

import argparse
import ast
import copy
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: a line whose comment holds this is never mutated (the reason may follow it on the line)
_NO_MUTATE = re.compile(r"#.*pragma: no mutate")

#: source file -> the tests that should notice a change in it (kept fast: no slow marks)
_CTRL_TESTS = ["tests/test_controllers.py", "tests/test_baselines.py", "tests/test_proposed.py"]
_ROBOT_TESTS = [
    "tests/test_pinned_robots.py",
    "tests/test_robots.py::test_payload_adds_its_gravity_and_inertia",
    "tests/test_robots.py::test_locked_joints_give_the_submatrices",
    "tests/test_robots.py::test_bad_locked_joints",
]
TARGETS: dict[str, list[str]] = {
    "src/tdsmc/metrics.py": ["tests/test_metrics_pinned.py"],
    "src/tdsmc/verdicts.py": ["tests/test_verdicts.py"],
    "src/tdsmc/fixedtime.py": ["tests/test_fixedtime.py"],
    "src/tdsmc/plant.py": [
        "tests/test_pinned_tree_plant.py",  # the tree's RK4 against Pinocchio's ABA (fast)
        "tests/test_robot.py",
        "tests/test_sim.py",
        "tests/test_crosscheck.py",
        "tests/test_jit_equivalence.py",  # the 3-DOF tuple kernels vs the public functions
    ],
    # friction and disturbance of eq. (25), moved out of plant.py (both plants use them)
    "src/tdsmc/forces.py": [
        "tests/test_pinned_forces.py",
        "tests/test_sim.py",
        "tests/test_crosscheck.py",
        "tests/test_scenario.py",
    ],
    "src/tdsmc/controllers/ntsmc.py": _CTRL_TESTS + [
        "tests/test_pinned_controllers.py::test_ntsmc_conditions_both_sides",
        "tests/test_pinned_controllers.py::test_search_spaces_are_the_documented_ranges",
    ],
    "src/tdsmc/controllers/nftsmc.py": _CTRL_TESTS + [
        "tests/test_pinned_controllers.py::test_nftsmc_conditions_both_sides",
        "tests/test_pinned_controllers.py::test_search_spaces_are_the_documented_ranges",
    ],
    "src/tdsmc/controllers/__init__.py": [
        "tests/test_pinned_controllers.py", "-k", "register or spaces or resolve",
    ],
    # robots/ (issue 19): pinned against scipy.spatial.transform and Pinocchio on small arms;
    # the fast tests only (the kernels run in pure Python here)
    "src/tdsmc/robots/urdf.py": ["tests/test_pinned_urdf.py"],
    "src/tdsmc/robots/_linalg.py": ["tests/test_pinned_urdf.py", "tests/test_pinned_ik.py"],
    "src/tdsmc/robots/loader.py": _ROBOT_TESTS,
    "src/tdsmc/robots/checks.py": ["tests/test_pinned_robots.py"],
    "src/tdsmc/robots/ik.py": [
        "tests/test_pinned_ik.py",
        "tests/test_pinned_robots.py::test_bundled_home_postures_are_the_upstream_srdf_default",
    ],
    "src/tdsmc/robots/rbd.py": ["tests/test_pinned_rbd.py", "tests/test_pinned_robots.py"],
    # issue 19, item 9: sensors, the scenario checks, the resolve stage, the reference (a file
    # whose functions few tests reach gets those tests only: its mutants run faster)
    "src/tdsmc/sensors.py": ["tests/test_pinned_sensors.py"],
    "src/tdsmc/scenario/fields.py": ["tests/test_pinned_scenario.py"],
    "src/tdsmc/scenario/sections.py": ["tests/test_pinned_scenario.py"],
    "src/tdsmc/scenario/schema.py": [
        "tests/test_pinned_scenario.py",
        "tests/test_pinned_scenario_robot.py",
        "tests/test_pinned_scenario_files.py",
    ],
    "src/tdsmc/scenario/cross.py": [
        "tests/test_pinned_scenario.py",
        "tests/test_pinned_scenario_files.py",
        "tests/test_pinned_scenario_robot.py",
    ],
    "src/tdsmc/scenario/robot.py": ["tests/test_pinned_scenario_robot.py"],
    "src/tdsmc/scenario/toml.py": [
        "tests/test_pinned_scenario.py::test_set_path_indices_both_ends",
        "tests/test_pinned_scenario.py::test_limit_nesting_at_the_bound",
        "tests/test_pinned_scenario.py::test_deep_data_is_reported_not_recursed",
        "tests/test_pinned_scenario.py::test_robot_paths_relative_to_the_file",
        "tests/test_pinned_scenario.py::test_toml_round_trip_and_parse_errors",
        "tests/test_pinned_scenario.py::test_names_and_descriptions_of_changed_scenarios",
    ],
    "src/tdsmc/resolve/feasibility.py": [
        "tests/test_pinned_resolve.py::test_feasibility_against_the_closed_form_inverse_dynamics",
        "tests/test_pinned_resolve.py::test_infeasible_joints_both_sides_of_the_limit",
        "tests/test_pinned_resolve.py::test_feasibility_problem_message",
        "tests/test_pinned_resolve.py::test_tde_warning_threshold_both_sides",
        "tests/test_pinned_resolve.py::test_check_report_lines",
        "tests/test_pinned_resolve.py::test_mjcf_file_hints",
        "tests/test_pinned_resolve.py::test_problem_and_feasibility_are_frozen",
        "tests/test_pinned_resolve.py::test_feasibility_of_a_file_robot_is_recomputed_when_the_file_changes",
        "tests/test_pinned_resolve.py::test_mujoco_plant_agrees_with_the_compiled_one_on_the_paper_and_with_a_payload",
    ],
    "src/tdsmc/resolve/tables.py": [
        "tests/test_pinned_resolve.py::test_loop_tables_of_the_paper_and_of_a_changed_plant",
    ],
    "src/tdsmc/reference/build.py": ["tests/test_pinned_reference.py"],
    "src/tdsmc/reference/paths.py": ["tests/test_pinned_reference.py"],
    # issue 19, item 9: the studies, tuning and io modules (pinned tests: tests/test_pinned_*.py)
    "src/tdsmc/studies/spec.py": ["tests/test_pinned_studies.py"],
    "src/tdsmc/studies/plan.py": ["tests/test_pinned_studies.py"],
    "src/tdsmc/studies/store.py": [
        "tests/test_pinned_study_store_files.py",  # round 4: the header, the funnel column
        "tests/test_pinned_study_store.py",
    ],
    "src/tdsmc/studies/runner.py": [
        "tests/test_pinned_study_runs.py",  # round 4: the bookkeeping, the Dask path
        "tests/test_pinned_study_store.py",
    ],
    "src/tdsmc/studies/export.py": ["tests/test_pinned_study_store.py"],
    "src/tdsmc/tune/objective.py": ["tests/test_pinned_tune.py"],
    "src/tdsmc/tune/runner.py": ["tests/test_pinned_tune.py", "tests/test_pinned_tune_runs.py"],
    "src/tdsmc/tune/command.py": ["tests/test_pinned_tune.py", "tests/test_pinned_tune_runs.py"],
    # (test_outputs.py without its two runs of simulate/reproduce: the run-folder tests)
    "src/tdsmc/io.py": ["tests/test_pinned_io.py", "tests/test_outputs.py", "-k", "not every_json"],
    # round 4 (mutD): the study report's data (tables, bins, chosen runs, axis decisions)
    "src/tdsmc/report/study.py": ["tests/test_pinned_study_report.py"],
    # round 4 (mutE): the FARA AT2's closed form, its export and MuJoCo plant, the Robot's
    # closed-form dispatch; the resolve stage's MuJoCo check and controller stage (the entries
    # of robot.py, preflight.py, controller.py and ik_checks.py moved here, extended)
    "src/tdsmc/robots/robot.py": _ROBOT_TESTS
    + [
        "tests/test_pinned_fara.py::test_robot_closed_form_dispatch_and_the_other_frames",
        "tests/test_pinned_fara.py::test_a_payload_by_default_is_a_point_mass_at_the_tool",
        "tests/test_pinned_fara.py::test_another_ee_frame_is_not_answered_by_the_closed_form",
        "tests/test_pinned_fara.py::test_payload_inertia_symmetry_both_sides_below_unit_scale",
    ],
    "src/tdsmc/robots/fara_at2.py": ["tests/test_pinned_fara.py", "tests/test_robot.py"],
    "src/tdsmc/robots/export.py": [
        "tests/test_pinned_export.py",
        "tests/test_export.py",
        "tests/test_crosscheck.py",
        "-k",
        "not rmse_unchanged and not converges_to_closed_form and not rk4_trajectory",
    ],
    "src/tdsmc/robots/mujoco_plant.py": [
        "tests/test_pinned_export.py::test_autoreset_off_and_the_warning_counters",
        "tests/test_pinned_export.py::test_the_plants_model_and_helpers_against_the_closed_form",
        "tests/test_pinned_export.py::test_reset_and_step_against_a_hand_loop",
        "tests/test_export.py::test_mujoco_plant_builds_the_rigid_model_only",
        "tests/test_crosscheck.py::test_mujoco_dynamics_and_kinematics",
        "tests/test_crosscheck.py::test_mujoco_variant_params",
        "tests/test_crosscheck.py::test_mujoco_plant_applies_friction_and_disturbance_per_engine_step",
        "tests/test_mujoco_blowup.py::test_a_blown_up_mujoco_run_is_reported_and_not_printed",
        "tests/test_mujoco_blowup.py::test_a_normal_mujoco_run_is_unchanged_by_the_flag",
    ],
    "src/tdsmc/resolve/preflight.py": [
        "tests/test_pinned_resolve.py",
        "tests/test_pinned_resolve_plants.py",
    ],
    "src/tdsmc/resolve/controller.py": [
        "tests/test_pinned_resolve.py::test_funnel_must_contain_the_initial_error_both_sides",
        "tests/test_pinned_resolve.py::test_named_controllers_get_the_papers_gains_on_the_paper_robot",
        "tests/test_pinned_resolve.py::test_adaptive_box_from_the_robot",
        "tests/test_pinned_resolve.py::test_a_robots_default_controller",
        "tests/test_pinned_resolve.py::test_adaptive_box_is_the_robot_as_described_not_the_true_plant",
        "tests/test_pinned_resolve.py::test_adaptive_j_bar_of_the_wrong_length",
        "tests/test_pinned_resolve_plants.py",
        "tests/test_extended_inputs.py",
        "tests/test_adaptive_scheduled.py::test_a_robot_whose_interval_ends_below_beta_is_refused_not_silently_frozen",
    ],
    "src/tdsmc/resolve/__init__.py": ["tests/test_pinned_resolve_plants.py"],
    "src/tdsmc/reference/ik_checks.py": ["tests/test_pinned_reference.py"],
    # round 4 (mutF): the control laws, the extended laws, gains and params, each against the
    # fast pinning files (the laws' plain-Python kernels against transcriptions of the equations;
    # the slow closed-loop tests of tests/test_controllers.py etc. are left out)
    "src/tdsmc/controllers/common.py": [
        "tests/test_pinned_controllers.py",
        "-k",
        "scalar or signed or nominal_model or joint_vector or near_zero or surface_term or "
        "proposed_kernel or gntsmc_kernel or ctc_and_pdg",
    ],
    "src/tdsmc/controllers/base.py": [
        "tests/test_pinned_controllers.py",
        "-k",
        "validation or expected or make_step or init_and or step_ or model_free or table or "
        "checked or conditions or broken or fast_path",
    ],
    "src/tdsmc/controllers/ctc.py": ["tests/test_pinned_controllers.py", "-k", "ctc or spaces"],
    "src/tdsmc/controllers/pdg.py": ["tests/test_pinned_controllers.py", "-k", "ctc or spaces"],
    "src/tdsmc/controllers/gntsmc.py": [
        "tests/test_pinned_controllers.py", "-k", "gntsmc or spaces",
    ],
    "src/tdsmc/controllers/proposed.py": [
        "tests/test_pinned_controllers.py",
        "tests/test_pinned_adaptive.py",  # proposed_joint, the law the extended ones share
        "-k",
        "proposed or surface or near_zero or tde_acc or broken or spaces or validation or "
        "leaving_the_funnel",
    ],
    "src/tdsmc/controllers/_checked.py": ["tests/test_pinned_controllers.py", "-k", "checked"],
    "src/tdsmc/controllers/search.py": [
        "tests/test_pinned_controllers.py",
        "-k",
        "spaces or float_dim or log_uniform or choice or odd_ratios",
    ],
    "src/tdsmc/controllers/adaptive.py": ["tests/test_pinned_adaptive.py", "-k", "not scheduled"],
    "src/tdsmc/controllers/scheduled.py": [
        "tests/test_pinned_adaptive.py",
        "-k",
        "scheduled or coupled or extended_search",
    ],
    "src/tdsmc/gains.py": ["tests/test_pinned_gains.py", "-k", "not params and not dump"],
    "src/tdsmc/params.py": ["tests/test_pinned_gains.py", "-k", "params or dump"],
    # round 4 (mutG): the scenario's error text and files, the result, section 4, the loop and
    # its inputs, the C export's inputs and text (pinned tests: tests/test_pinned_*.py)
    "src/tdsmc/scenario/errors.py": ["tests/test_pinned_scenario_files.py"],
    "src/tdsmc/scenario/files.py": ["tests/test_pinned_scenario_files.py"],
    "src/tdsmc/result.py": ["tests/test_pinned_result.py"],
    "src/tdsmc/section4.py": ["tests/test_pinned_result.py"],
    # (the C export: every law compiled once into one library only for the rendering; the
    # literals and inputs are pinned without a compiler)
    "src/tdsmc/cexport/templating.py": ["tests/test_pinned_cexport.py", "-k", "not each_law"],
    "src/tdsmc/cexport/inputs.py": ["tests/test_pinned_cexport.py", "tests/test_extended_inputs.py",
                                    "-k", "not each_law"],
    "src/tdsmc/cexport/export.py": ["tests/test_pinned_cexport.py"],
    # the simulator: 0.05 s runs against a loop written out from make_step and a hand RK4
    "src/tdsmc/sim/inputs.py": ["tests/test_pinned_sim.py"],
    "src/tdsmc/sim/loop.py": [
        "tests/test_pinned_sim.py",
        "tests/test_jit_equivalence.py::test_control_sample_into_equals_control_sample",
    ],
    "src/tdsmc/sim/run.py": ["tests/test_pinned_sim.py"],
    "src/tdsmc/sim/mujoco.py": ["tests/test_pinned_sim.py", "tests/test_pinned_mujoco_loop.py"],
    # round 4 (mutH): the command line and the report helpers (pinned tests:
    # tests/test_pinned_cli.py, tests/test_pinned_report.py; a file gets the tests reaching it)
    "src/tdsmc/report/text.py": [
        "tests/test_pinned_report.py", "-k", "finite or sci or json_clean or vec3",
    ],
    "src/tdsmc/report/progress.py": ["tests/test_pinned_report.py", "-k", "progress or kernel"],
    "src/tdsmc/report/engine.py": [
        "tests/test_pinned_report.py",
        "tests/test_report_engine.py",
        "-k",
        "not (finite or sci or json_clean or vec3 or progress or kernel or limit_on or decimate"
        " or intervals or legend or log_floor or buckets or shade or overview or save_figure)",
    ],
    "src/tdsmc/report/figures.py": [
        "tests/test_pinned_report.py",
        "tests/test_adaptive_scheduled.py::test_the_overview_figure_plots_beta",
        "-k",
        "limit_on or decimate or intervals or legend or log_floor or buckets or shade or overview"
        " or save_figure or beta",
    ],
    "src/tdsmc/cli/app.py": [
        "tests/test_pinned_cli.py",
        "-k",
        "exit_codes or version or unexpected or error_block or full_disk or other_os or os_message"
        " or guard_maps or app_itself or small_helpers or names_help or apply_overrides",
    ],
    "src/tdsmc/cli/check.py": ["tests/test_pinned_cli.py", "tests/test_extended_inputs.py", "-k",
                               "check_asks or check_checks"],
    "src/tdsmc/cli/export.py": ["tests/test_pinned_cli.py", "-k", "export_ or rt_bench"],
    "src/tdsmc/cli/run.py": [
        "tests/test_pinned_cli.py",
        "-k",
        "simulate or diverged or parse_size or animate or reproduce or bounds or help",
    ],
    "src/tdsmc/cli/study.py": ["tests/test_pinned_cli.py", "-k", "tune or study or help"],
    "src/tdsmc/report/analysis.py": ["tests/test_pinned_reproduction.py"],
    "src/tdsmc/report/reproduction_tables.py": ["tests/test_pinned_reproduction.py"],
    # the remaining modules with logic, each with the tests that reach it (targets so that the
    # summary lists them; no recorded run yet where the table says "not run")
    # -k, not a node id: a mutant that breaks the import is then a collection error (a kill)
    # rather than pytest's "not found" usage error
    "src/tdsmc/_jit.py": [
        "tests/test_pinned_jit.py", "tests/test_pinned_report.py",
        "-k", "test_pinned_jit or kernel_marker",
    ],
    # a small C library of known results (the exports' C against the pure-Python step differ
    # in the last bits, so test_export_c's equality tests fail unmutated under NUMBA_DISABLE_JIT)
    "src/tdsmc/cexport/build.py": ["tests/test_pinned_cbuild.py"],
    # (the exported plant alone against tdsmc's closed-form plant and reference: the same bits
    # in pure Python too; test_export_c's closed loops differ there through the controller)
    "src/tdsmc/cexport/plant.py": ["tests/test_pinned_cplant.py"],
    "src/tdsmc/cexport/rtbench.py": ["tests/test_pinned_rtbench.py"],
    "src/tdsmc/controllers/adaptive_scheduled.py": [
        "tests/test_pinned_adaptive_scheduled.py",
        "tests/test_adaptive_scheduled.py",
        "-k",
        "test_pinned_adaptive_scheduled or projection or kernel_keeps or torque_is_at or outside_the_layer or derived or "
        "bad_parameter or registered",
    ],
    # the pinned tests first (hand-built runs, no simulation: -x stops at their first failure)
    "src/tdsmc/report/animation.py": [
        "tests/test_pinned_animation.py", "tests/test_animation.py", "-k", "not mujoco_rendered",
    ],
    "src/tdsmc/report/run_page.py": [
        "tests/test_pinned_animation.py", "tests/test_animation.py",
        "-k", "run_page or writes_the_animation or animate_command",
    ],
    # the figures' content pinned on hand-built runs (no simulation); of the robustness tests
    # only the empty time span: the others run the command line (18 s in pure Python)
    "src/tdsmc/report/paper_figures.py": [
        "tests/test_pinned_paper_figures.py",
        "tests/test_figure_robustness.py::test_empty_time_span_draws_without_a_warning",
    ],
    "src/tdsmc/report/reproduction.py": [
        "tests/test_pinned_reproduction.py",
        "tests/test_pinned_reproduction_pipeline.py",
    ],
}

#: the modules that are not targets, and why: nothing in them a mutant could change
#: (scripts/mutation_summary.py lists them; tests/test_mutation_summary.py keeps every module of
#: src/tdsmc either a target or here)
_REEXPORTS = "re-exports the package's public names (imports and __all__ only)"
NO_LOGIC: dict[str, str] = {
    "src/tdsmc/__init__.py": _REEXPORTS,
    "src/tdsmc/__main__.py": "calls the CLI app (one line)",
    "src/tdsmc/_version.py": "the version string",
    "src/tdsmc/_specialise.py": (
        "copies a function with some globals bound (no operator, number or branch to mutate)"
    ),
    "src/tdsmc/cexport/__init__.py": _REEXPORTS,
    "src/tdsmc/cli/__init__.py": "imports the command modules, which register themselves",
    "src/tdsmc/reference/__init__.py": _REEXPORTS,
    "src/tdsmc/report/__init__.py": _REEXPORTS,
    "src/tdsmc/report/paper.py": (
        "the paper's printed numbers, quoted (data only; tests/test_verdicts.py uses them)"
    ),
    "src/tdsmc/robots/__init__.py": _REEXPORTS,
    "src/tdsmc/robots/base.py": "a Protocol of method signatures (no mutation site)",
    "src/tdsmc/scenario/__init__.py": _REEXPORTS,
    "src/tdsmc/sim/__init__.py": _REEXPORTS,
    "src/tdsmc/studies/__init__.py": _REEXPORTS,
    "src/tdsmc/tune/__init__.py": _REEXPORTS,
}

_CMP = {
    ast.Lt: ast.LtE,
    ast.LtE: ast.Lt,
    ast.Gt: ast.GtE,
    ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq,
    ast.Is: ast.IsNot,
    ast.IsNot: ast.Is,
    ast.In: ast.NotIn,
    ast.NotIn: ast.In,
}
_BIN = {
    ast.Add: ast.Sub,
    ast.Sub: ast.Add,
    ast.Mult: ast.Div,
    ast.Div: ast.Mult,
    ast.Pow: ast.Mult,
    ast.FloorDiv: ast.Div,
    ast.Mod: ast.FloorDiv,
}
_SYM = {
    ast.Lt: "<",
    ast.LtE: "<=",
    ast.Gt: ">",
    ast.GtE: ">=",
    ast.Eq: "==",
    ast.NotEq: "!=",
    ast.Is: "is",
    ast.IsNot: "is not",
    ast.In: "in",
    ast.NotIn: "not in",
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.And: "and",
    ast.Or: "or",
}


def _skipped_nodes(tree: ast.AST) -> set[int]:
    """ids of nodes never mutated: docstrings, annotations, f-strings, raise arguments."""
    skip: set[int] = set()

    def mark(node):
        for sub in ast.walk(node):
            skip.add(id(sub))

    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for a in node.args.args + node.args.kwonlyargs + node.args.posonlyargs:
                if a.annotation is not None:
                    mark(a.annotation)
            if node.returns is not None:
                mark(node.returns)
        if isinstance(node, ast.AnnAssign):
            mark(node.annotation)
        if isinstance(node, (ast.JoinedStr, ast.Raise, ast.Assert)):
            mark(node)
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") in ("ValueError", "TypeError"):
            mark(node)
    return skip


def _sites(tree: ast.AST, lines: list[str]):
    """Every (node index in ast.walk order, kind, description) mutation site."""
    skip = _skipped_nodes(tree)
    out = []
    for k, node in enumerate(ast.walk(tree)):
        if id(node) in skip:
            continue
        ln = getattr(node, "lineno", None)
        if ln is not None and _NO_MUTATE.search(lines[ln - 1]):
            continue
        if isinstance(node, ast.Compare):
            for j, op in enumerate(node.ops):
                if type(op) in _CMP:
                    out.append((k, ("cmp", j), f"{_SYM[type(op)]} -> {_SYM[_CMP[type(op)]]}"))
        elif isinstance(node, (ast.BinOp, ast.AugAssign)):
            if type(node.op) in _BIN:
                out.append((k, ("bin",), f"{_SYM[type(node.op)]} -> {_SYM[_BIN[type(node.op)]]}"))
        elif isinstance(node, ast.BoolOp):
            out.append((k, ("bool",), "and -> or" if isinstance(node.op, ast.And) else "or -> and"))
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.Not)):
            out.append((k, ("unary",), "drop unary " + ("-" if isinstance(node.op, ast.USub) else "not")))
        elif isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool):
                out.append((k, ("const",), f"{v} -> {not v}"))
            elif isinstance(v, (int, float)):
                out.append((k, ("const",), f"{v!r} -> {_new_const(v)!r}"))
        elif isinstance(node, ast.If) and not node.orelse:
            out.append((k, ("if",), "branch removed (if False)"))
    return out


def _new_const(v):
    return v + 1 if isinstance(v, int) else v * 1.5 + 0.25


def _is_docstring_parent(tree):
    """Constants that are docstrings (first statement string of a module/class/function)."""
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            b = node.body
            if b and isinstance(b[0], ast.Expr) and isinstance(b[0].value, ast.Constant):
                ids.add(id(b[0].value))
    return ids


class _Apply(ast.NodeTransformer):
    def __init__(self, index, kind):
        self.index, self.kind = index, kind

    def mutate(self, tree):
        nodes = list(ast.walk(tree))
        node = nodes[self.index]
        kind = self.kind
        if kind[0] == "cmp":
            node.ops[kind[1]] = _CMP[type(node.ops[kind[1]])]()
        elif kind[0] == "bin":
            node.op = _BIN[type(node.op)]()
        elif kind[0] == "bool":
            node.op = ast.Or() if isinstance(node.op, ast.And) else ast.And()
        elif kind[0] == "unary":
            # replace the UnaryOp by its operand in its parent
            for parent in nodes:
                for fname, value in ast.iter_fields(parent):
                    if value is node:
                        setattr(parent, fname, node.operand)
                        return tree
                    if isinstance(value, list):
                        for i, item in enumerate(value):
                            if item is node:
                                value[i] = node.operand
                                return tree
        elif kind[0] == "const":
            v = node.value
            node.value = (not v) if isinstance(v, bool) else _new_const(v)
        elif kind[0] == "if":
            node.test = ast.Constant(value=False)
        return tree


def _run_tests_in_child(src_root: Path, tests: list[str], timeout: float) -> tuple[str, float]:
    """Fork; in the child import tdsmc from ``src_root`` and run pytest. (outcome, seconds)."""
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # child
        try:
            os.setpgid(0, 0)
            os.chdir(src_root.parent)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            sys.path.insert(0, str(src_root))
            os.environ["PYTHONPATH"] = str(src_root)  # for tests that start subprocesses
            import pytest

            rc = pytest.main(
                ["-x", "-q", "-p", "no:randomly", "-p", "no:cacheprovider", "-m", "not slow"]
                + tests
            )
            os._exit(int(rc))
        except BaseException:  # noqa: BLE001
            os._exit(99)
    deadline = t0 + timeout
    while True:
        wpid, status = os.waitpid(pid, os.WNOHANG)
        if wpid:
            break
        if time.perf_counter() > deadline:
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(pid, 0)
            return "timeout", time.perf_counter() - t0
        time.sleep(0.05)
    secs = time.perf_counter() - t0
    rc = os.waitstatus_to_exitcode(status)
    if rc == 0:
        return "survived", secs
    if rc in (1, 99) or rc < 0:
        return "killed", secs
    if rc == 2:  # pytest: interrupted, i.e. a collection error (the mutant breaks an import)
        return "killed", secs
    return f"error(rc={rc})", secs


def mutate_file(
    rel: str,
    tests: list[str],
    budget_end: float,
    timeout_factor: float,
    log,
    sample=None,
    seed=0,
    only=None,
):
    path = ROOT / rel
    text = path.read_text()
    lines = text.splitlines()
    tree = ast.parse(text)
    docs = _is_docstring_parent(tree)
    walk = list(ast.walk(tree))
    sites = [s for s in _sites(tree, lines) if id(walk[s[0]]) not in docs]
    sites.sort(key=lambda s: (getattr(walk[s[0]], "lineno", 0), s[0]))
    if only is not None:
        # a mutant is its change and the line it is on, matched by the line's text: the file may
        # have been edited since (lines added above move the numbers)
        keep = {(r.get("source", ""), r["change"]) for r in only if r["file"] == rel}

        def _text(x):
            ln = getattr(walk[x[0]], "lineno", 0)
            return lines[ln - 1].strip() if ln else ""

        sites = [x for x in sites if (_text(x), x[2]) in keep]
    if sample is not None and sample < len(sites):
        import random

        rng = random.Random(f"{seed}:{rel}")
        sites = sorted(rng.sample(sites, sample), key=lambda s: (getattr(walk[s[0]], "lineno", 0), s[0]))
    results = []
    with tempfile.TemporaryDirectory(prefix="tdsmc-mutate-") as tmp:
        # a snapshot of the repository (sources AND tests), so that edits made while a long
        # run goes on do not mix into it
        repo = Path(tmp) / "repo"
        shutil.copytree(
            ROOT,
            repo,
            ignore=shutil.ignore_patterns(
                ".git", "__pycache__", ".hypothesis", ".pytest_cache", ".ruff_cache", "tdsmc-reproduce*",
                "build", "site",
            ),
        )
        src_root = repo / "src"
        target = repo / rel
        # baseline: the unmutated file through the same unparse
        target.write_text(ast.unparse(tree) + "\n")
        outcome, base = _run_tests_in_child(src_root, tests, 3600)
        if outcome != "survived":
            log(f"{rel}: the unmutated file FAILS its tests ({outcome}); skipped")
            return [{"file": rel, "line": 0, "change": "baseline", "outcome": "baseline-fails"}]
        timeout = max(10.0, timeout_factor * base)
        log(f"{rel}: {len(sites)} mutants{' (a random sample)' if sample else ''}, tests {' '.join(tests)} ({base:.1f} s each)")
        for idx, kind, desc in sites:
            if time.time() > budget_end:
                results.append({"file": rel, "line": 0, "change": desc, "outcome": "not run"})
                continue
            mtree = _Apply(idx, kind).mutate(copy.deepcopy(tree))
            node = list(ast.walk(tree))[idx]
            ln = getattr(node, "lineno", 0)
            try:
                code = ast.unparse(ast.fix_missing_locations(mtree))
                compile(code, rel, "exec")
            except (SyntaxError, ValueError) as exc:
                results.append({"file": rel, "line": ln, "change": desc, "outcome": f"invalid ({exc})"})
                continue
            target.write_text(code + "\n")
            outcome, secs = _run_tests_in_child(src_root, tests, timeout)
            rec = {
                "file": rel,
                "line": ln,
                "change": desc,
                "source": lines[ln - 1].strip() if ln else "",
                "outcome": outcome,
                "seconds": round(secs, 2),
            }
            results.append(rec)
            if outcome == "survived":
                log(f"  SURVIVED {rel}:{ln}: {desc}    | {rec['source']}")
        target.write_text(text)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="*", help="source files (default: every target)")
    ap.add_argument("--tests", nargs="+", help="tests to run (default: TARGETS[file])")
    ap.add_argument("--budget", type=float, default=math_inf(), help="seconds for the whole run")
    ap.add_argument("--timeout-factor", type=float, default=5.0)
    ap.add_argument(
        "--sample", type=int, help="run a random sample of this many mutants per file (seeded)"
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of --sample")
    ap.add_argument("--json", type=Path, help="write every mutant and its outcome here")
    ap.add_argument(
        "--survivors-of",
        type=Path,
        help="run only the mutants that survived in this earlier --json file (after adding tests)",
    )
    ap.add_argument(
        "--report",
        nargs="+",
        type=Path,
        help="print a markdown table of earlier --json files (no mutants run)",
    )
    args = ap.parse_args(argv)
    if args.report:
        print(markdown_report(merge_runs([json.loads(p.read_text()) for p in args.report])))
        return 0
    os.chdir(ROOT)
    files = args.files or list(TARGETS)
    os.environ["NUMBA_DISABLE_JIT"] = "1"
    # import the heavy dependencies once; every forked child shares them
    import numba  # noqa: F401
    import numpy  # noqa: F401
    import pydantic  # noqa: F401
    import pytest  # noqa: F401
    import scipy.integrate  # noqa: F401

    def log(msg):
        print(msg, flush=True)

    budget_end = time.time() + args.budget
    only = None
    if args.survivors_of:
        only = [r for r in json.loads(args.survivors_of.read_text()) if r["outcome"] == "survived"]
    allres = []
    for f in files:
        rel = Path(f).resolve().relative_to(ROOT).as_posix() if Path(f).exists() else f
        tests = args.tests or TARGETS.get(rel)
        if not tests:
            log(f"{rel}: no tests given and not in TARGETS; skipped")
            continue
        res = mutate_file(
            rel, tests, budget_end, args.timeout_factor, log, args.sample, args.seed, only
        )
        allres += res
        _print_score(rel, res, log)
        if args.json:
            args.json.write_text(json.dumps(allres, indent=1))
    _print_score("TOTAL", allres, log)
    return 0


def _print_score(name, res, log):
    run = [r for r in res if r["outcome"] in ("killed", "survived", "timeout")]
    killed = sum(r["outcome"] in ("killed", "timeout") for r in run)
    timeouts = sum(r["outcome"] == "timeout" for r in run)
    other = len(res) - len(run)
    score = 100.0 * killed / len(run) if run else float("nan")
    log(
        f"{name}: {killed}/{len(run)} killed ({score:.1f} %; {timeouts} by timeout), "
        f"{len(run) - killed} survived, {other} not run/invalid"
    )


def merge_runs(runs):
    """Several --json files in order: a later run of the same mutant (a --survivors-of rerun)
    replaces the earlier outcome."""
    out = {}
    for res in runs:
        seen = {}
        for r in res:
            key = (r["file"], r["line"], r["change"], r.get("source", ""))
            k = seen.get(key, 0)
            seen[key] = k + 1
            out[key + (k,)] = r
    return list(out.values())


def _normalised(res):
    """Outcomes of older runs: pytest's exit code 2 (collection error) is a kill."""
    return [dict(r, outcome="killed") if r["outcome"] == "error(rc=2)" else r for r in res]


def markdown_report(res) -> str:
    """Per file: mutants run, killed (by timeout), survived, score; then every survivor."""
    res = _normalised(res)
    files = list(dict.fromkeys(r["file"] for r in res))
    out = ["| file | mutants run | killed (timeout) | survived | score |", "|---|---|---|---|---|"]
    tot = [0, 0, 0]
    for f in files + ["total"]:
        rs = res if f == "total" else [r for r in res if r["file"] == f]
        run = [r for r in rs if r["outcome"] in ("killed", "survived", "timeout")]
        k = sum(r["outcome"] != "survived" for r in run)
        t = sum(r["outcome"] == "timeout" for r in run)
        if f != "total":
            tot = [tot[0] + len(run), tot[1] + k, tot[2] + t]
        score = f"{100 * k / len(run):.1f} %" if run else "n/a"
        out.append(f"| {f} | {len(run)} | {k} ({t}) | {len(run) - k} | {score} |")
    out += ["", "| survivor | change | line |", "|---|---|---|"]
    for r in res:
        if r["outcome"] == "survived":
            src = r.get("source", "").replace("|", "\\|")
            out.append(f"| {r['file']}:{r['line']} | {r['change']} | `{src}` |")
    return "\n".join(out)


def math_inf():
    return float("inf")


if __name__ == "__main__":
    sys.exit(main())
