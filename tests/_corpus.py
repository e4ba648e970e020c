"""The robot corpus: every serial arm example-robot-data ships (the test extra), the arms of its
larger robots (the other joints locked) and the MJCF arms of tests/data/mjcf/
(scripts/make_mjcf_arms.py), each taken as a user would: ``Scenario.for_robot(file or name)``
with nothing else, on a short default task, ``ctc`` and ``proposed`` on both plants.

:func:`measure` gives one :class:`Outcome` per arm; tests/test_corpus.py checks each and that
docs/robots.md's table is :func:`table_lines` of them (scripts/robots_corpus.py writes it).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MJCF_DIR = Path(__file__).resolve().parent / "data" / "mjcf"
DURATION_S = 2.0
WINDOW_S = (1.0, 2.0)
CONTROLLERS = ("ctc", "proposed")
PLANTS = ("closed-form", "mujoco")
#: the two plants agree when their RMSE differ by at most this (relative) or this (rad)
AGREE_RTOL, AGREE_ATOL = 0.05, 1e-6


@dataclass(frozen=True)
class Arm:
    """One arm: ``source`` (a name of example-robot-data or an MJCF file), the joints to keep
    (a regular expression; every other moving joint is locked), what the file is."""

    name: str
    source: str
    keep: str | None = None
    what: str = ""


ERD = [
    Arm("ur3_robot", "ur3_robot", what="UR3"),
    Arm("ur3_joint_limited_robot", "ur3_joint_limited_robot", what="UR3, joint-limited"),
    Arm("ur3_gripper", "ur3_gripper", what="UR3 with gripper links"),
    Arm("ur5_robot", "ur5_robot", what="UR5"),
    Arm("ur5_joint_limited_robot", "ur5_joint_limited_robot", what="UR5, joint-limited"),
    Arm("ur5_gripper", "ur5_gripper", what="UR5 with gripper links"),
    Arm("ur10_robot", "ur10_robot", what="UR10"),
    Arm("ur10_joint_limited_robot", "ur10_joint_limited_robot", what="UR10, joint-limited"),
    Arm("panda", "panda", what="Franka Panda (bundled; fingers locked)"),
    Arm("panda_collision", "panda_collision", keep=r"panda_joint\d", what="Franka Panda (collision file; fingers locked)"),
    Arm("kinova", "kinova", what="Kinova Jaco (6 joints)"),
    Arm("xarm7", "xarm7", what="UFactory xArm7"),
    Arm("z1", "z1", keep=r"joint[1-6]", what="Unitree Z1 (gripper locked)"),
    Arm("so100", "so100", keep=r"(?!gripper$).*", what="SO-100 (gripper locked)"),
    Arm("so101", "so101", keep=r"(?!gripper$).*", what="SO-101 (gripper locked)"),
    Arm("talos_left_arm", "talos_left_arm", keep=r"arm_left_\d_joint", what="TALOS left arm (gripper locked)"),
    Arm("baxter_left_arm", "baxter", keep=r"left_[sew]\d", what="Baxter, left arm"),
    Arm("pr2_right_arm", "pr2", keep=r"r_(shoulder_pan|shoulder_lift|upper_arm_roll|elbow_flex|forearm_roll|wrist_flex|wrist_roll)_joint", what="PR2, right arm"),
    Arm("tiago_arm", "tiago", keep=r"arm_[1-7]_joint", what="TIAGo, arm"),
    Arm("finger_edu", "finger_edu", what="TriFinger-edu finger (3 joints)"),
    Arm("TwoDofs", "TwoDofs", what="2-joint planar arm"),
    Arm("double_pendulum", "double_pendulum", what="double pendulum"),
    Arm("double_pendulum_continuous", "double_pendulum_continuous", what="double pendulum, continuous joints"),
    Arm("double_pendulum_simple", "double_pendulum_simple", what="double pendulum, simple"),
    Arm("borinot_flying_arm_2", "borinot_flying_arm_2", what="Borinot's 2-joint arm (base fixed)"),
    Arm("hextilt_flying_arm_5", "hextilt_flying_arm_5", what="Hextilt's 5-joint arm (base fixed)"),
]
def _mjcf_what(path: Path) -> str:
    return "MJCF: " + re.search(r"<!-- (.*?)\. ", path.read_text()).group(1)


MJCF = [Arm(p.stem, str(p), what=_mjcf_what(p)) for p in sorted(MJCF_DIR.glob("*.xml"))]
ARMS = ERD + MJCF


@dataclass
class Outcome:
    """What an arm gives: ``status`` ("runs", "refused: <stage>"), the first line of the error,
    the joints, the dynamics differences (rbd against Pinocchio, MuJoCo against rbd), the
    feasibility ratio, the TDE worst value, and RMSE per (controller, plant)."""

    arm: Arm
    status: str = ""
    error: str = ""
    mujoco_error: str = ""
    n_dof: int = 0
    rbd_vs_pin: float = math.nan
    mujoco_vs_rbd: float = math.nan
    feasibility: float = math.nan
    tde_worst: float = math.nan
    runs: dict = field(default_factory=dict)  # (controller, plant) -> (status, rmse)

    @property
    def plants_agree(self) -> bool:
        for c in CONTROLLERS:
            a, b = self.runs.get((c, "closed-form")), self.runs.get((c, "mujoco"))
            if a is None or b is None:
                continue
            if a[0] != b[0]:
                return False
            if a[0] == "ok" and not abs(a[1] - b[1]) <= max(AGREE_ATOL, AGREE_RTOL * abs(a[1])):
                return False
        return True


def _locks(source: str, keep: str | None):
    """Every moving joint of the file whose name ``keep`` does not match (read from the XML:
    the whole robot need not load)."""
    if keep is None:
        return ()
    import xml.etree.ElementTree as ET

    from tdsmc.robots.loader import example_robot_data_urdfs

    root = ET.parse(example_robot_data_urdfs()[source]).getroot()
    moving = [j.get("name") for j in root.findall("joint")
              if j.get("type") in ("revolute", "continuous", "prismatic")]  # fmt: skip
    return tuple(j for j in moving if not re.fullmatch(keep, j))


def _dynamics(robot) -> tuple[float, float]:
    """Largest relative difference of the compiled ABA from Pinocchio's and of MuJoCo's
    forward dynamics from the compiled one, on 20 random states inside the limits."""
    import pinocchio as pin

    from tdsmc import plant
    from tdsmc.robots import rbd
    from tdsmc.robots.loader import sample_states

    rb, work, out = robot.rbd.arrays(), rbd.make_work(robot.rbd), np.empty(robot.n_dof)
    worst = 0.0
    for q, qd, _, tau in sample_states(robot, 20, 1):
        rbd.aba_into(rb, q, qd, tau, out, work)
        ref = pin.aba(robot.pin_model, robot.pin_model.createData(), robot.pin_q(q), qd, tau)
        worst = max(worst, float(np.abs(out - ref).max() / max(1.0, np.abs(ref).max())))
    try:
        m = plant.mujoco_true_plant(robot, _Nominal(), 1e-3)
    except ValueError:
        return worst, math.nan
    diff, _ = plant.mujoco_plant_difference(m, robot.rbd, robot)
    return worst, diff


class _Nominal:
    plant_is_nominal = True


def measure(arm: Arm) -> Outcome:
    """Everything a user gets from ``arm`` (module docstring); errors are recorded, a
    traceback-worthy exception (anything but our RobotError / ScenarioError / ControllerError)
    propagates."""
    import tdsmc
    from tdsmc import gains
    from tdsmc.controllers import ControllerError
    from tdsmc.resolve import controller_for, preflight
    from tdsmc.resolve.feasibility import feasibility
    from tdsmc.robots import RobotError
    from tdsmc.scenario import Scenario, ScenarioError

    o = Outcome(arm)
    stage = "load"
    try:
        locks = _locks(arm.source, arm.keep)
        robot = tdsmc.load_robot(arm.source, locks)
        o.n_dof = robot.n_dof
        o.rbd_vs_pin, o.mujoco_vs_rbd = _dynamics(robot)
        stage = "scenario"
        sc = Scenario.for_robot(arm.source, locked_joints=locks, time__duration_s=DURATION_S,
                                metrics__rmse_window_s=list(WINDOW_S))  # fmt: skip
        stage = "pre-flight"
        try:
            o.feasibility = feasibility(sc).worst_ratio
        except Exception:  # noqa: BLE001 - the pre-flight below reports it
            pass
        pb = preflight(sc, plant="closed-form")
        plants = list(PLANTS)
        try:
            preflight(sc, plant="mujoco")
        except ScenarioError as exc:  # MuJoCo's plant refused: the closed form still runs
            plants.remove("mujoco")
            o.mujoco_error = str(exc).splitlines()[0]
        stage = "gains"
        ctrl = controller_for(sc, "proposed")
        t, Ms = gains.mass_along_reference(sc, pb.reference)
        o.tde_worst = gains.tde_condition(Ms, ctrl.J_bar)[0]
        stage = "run"
        for c in CONTROLLERS:
            for p in plants:
                r = tdsmc.simulate(sc, c, plant=p)
                o.runs[(c, p)] = (r.status, float(max(r.rmse)) if r.ok else math.nan)
        failed = sorted({f"{c} {s}" for (c, _), (s, _) in o.runs.items() if s != "ok"})
        o.status = "runs" if not failed else f"runs; {', '.join(failed)}"
        if o.mujoco_error:
            o.status += "; MuJoCo plant refused"
    except (RobotError, ScenarioError, ControllerError) as exc:
        o.status = f"refused: {stage}"
        o.error = str(exc).splitlines()[0]
    return o


def _g(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"


def _short(text: str, n: int = 160) -> str:
    text = re.sub(r"/\S*/(example-robot-data|tests/data)/", r"…/\1/", text)
    return text if len(text) <= n else text[: n - 1] + "…"


TABLE_HEADER = [
    "| arm | joints | status | ABA vs Pinocchio | MuJoCo vs compiled | peak torque / limit | "
    "TDE worst | RMSE ctc (closed-form / MuJoCo) | RMSE proposed (closed-form / MuJoCo) |",
    "|---|---:|---|---:|---:|---:|---:|---|---|",
]


def table_lines(outcomes) -> list[str]:
    """docs/robots.md's corpus table: one row per arm, then the refusals' reasons."""
    rows = list(TABLE_HEADER)
    notes = []
    for o in outcomes:
        cells = []
        for c in CONTROLLERS:
            runs = [o.runs.get((c, p)) for p in PLANTS]
            cells.append("" if runs[0] is None else " / ".join(
                "refused" if r is None else (_g(r[1]) if r[0] == "ok" else r[0]) for r in runs))  # fmt: skip
        status = o.status + ("" if o.plants_agree else " (plants differ)")
        rows.append(f"| `{o.arm.name}` ({o.arm.what}) | {o.n_dof or ''} | {status} | "
                    f"{_g(o.rbd_vs_pin)} | {_g(o.mujoco_vs_rbd)} | {_g(o.feasibility)} | "
                    f"{_g(o.tde_worst)} | {cells[0]} | {cells[1]} |")  # fmt: skip
        for err in (o.error, o.mujoco_error):
            if err:
                notes.append(f"* `{o.arm.name}`: {_short(err, 400)}")
    return rows + [""] + notes
