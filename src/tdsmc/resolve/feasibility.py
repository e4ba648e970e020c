"""Checks of what a run asks of its plant, before it starts (called by
:func:`tdsmc.resolve.preflight`, printed by ``tdsmc check``):

* **Torque feasibility**: the inverse dynamics of the reference, ``tau_d(t) = M(q_d) qdd_d +
  C(q_d, qd_d) qd_d + G(q_d)``, on the plant as described (the nominal model) and on the true
  plant (``[uncertainty]``'s payload, link scales and armature), against ``limits.tau_max``,
  per joint with the time of the worst sample. A reference that either rigid body cannot
  follow within the torque limits is refused: no controller tracks it, and a run would only
  measure the saturation. The torque with the scenario's friction (and ``[uncertainty]``
  damping) at ``qd_d`` and its sinusoidal disturbance added is reported too, not refused: a
  disturbance beyond what the actuators can reject is a legitimate experiment (a robustness
  study, a blow-up test). Joint speeds against the velocity limits are reported (a joint
  task's and a Cartesian path's speeds are refused where they are checked, in the scenario and
  in the path checks).
* **The MuJoCo plant equals the compiled one**: on random states, MuJoCo's forward dynamics of
  the true plant (:func:`tdsmc.plant.mujoco_true_plant`: the file without its actuators,
  tendons and equality constraints) against the compiled tree's, to
  :data:`tdsmc.plant.MUJOCO_AGREEMENT`; else the run is refused with the difference and what
  differs. A file MuJoCo cannot read is refused the same way.
* **The TDE condition** (:func:`tde_warning`): its worst value near 1 gets a warning.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .. import plant as _plant
from .._jit import njit
from ..robots import RobotError
from ..robots import rbd as _rbd

__all__ = [
    "TDE_WARN",
    "Feasibility",
    "check_report",
    "feasibility",
    "mujoco_plant_problems",
    "tde_warning",
]

#: the TDE condition's worst value above which ``tdsmc check`` warns
TDE_WARN = 0.95


@dataclass(frozen=True)
class Feasibility:
    """Per joint (arrays of shape (n_dof,)): the largest ``|tau|`` the reference needs on the
    nominal and on the true plant's rigid body, and on the true plant with friction and
    disturbance (N·m or N), the times of those samples (s), the torque limits, and the largest
    ``|qd_d|`` with its time and the velocity limits."""

    joint_names: tuple[str, ...]
    tau_max: np.ndarray
    nominal_peak: np.ndarray
    nominal_t: np.ndarray
    true_peak: np.ndarray
    true_t: np.ndarray
    total_peak: np.ndarray
    total_t: np.ndarray
    speed_peak: np.ndarray
    speed_t: np.ndarray
    velocity_limit: np.ndarray

    @property
    def worst_ratio(self) -> float:
        """The largest ``|tau| / tau_max`` of the rigid bodies (nominal and true) over the
        joints: above 1 the reference is infeasible."""
        return float(np.max(np.maximum(self.nominal_peak, self.true_peak) / self.tau_max))

    def infeasible(self) -> list[int]:
        """The joints whose nominal or true rigid body needs more than their torque limit."""
        need = np.maximum(self.nominal_peak, self.true_peak)
        return [i for i in range(len(self.tau_max)) if need[i] > self.tau_max[i]]

    def lines(self) -> list[str]:
        """One line per joint, for ``tdsmc check``."""
        out = []
        for i, j in enumerate(self.joint_names):
            tm = self.tau_max[i]
            v = self.velocity_limit[i]
            speed = (f"|qd| {self.speed_peak[i]:.4g} of {v:.4g} rad/s at t = {self.speed_t[i]:.4g} s"
                     if math.isfinite(v) else
                     f"|qd| {self.speed_peak[i]:.4g} rad/s (no velocity limit)")  # fmt: skip
            out.append(
                f"{j}: nominal {self.nominal_peak[i]:.4g} ({self.nominal_peak[i] / tm:.3f} of "
                f"tau_max {tm:.4g}) at t = {self.nominal_t[i]:.4g} s; true plant "
                f"{self.true_peak[i]:.4g} ({self.true_peak[i] / tm:.3f}) at t = "
                f"{self.true_t[i]:.4g} s; with friction and disturbance {self.total_peak[i]:.4g} "
                f"({self.total_peak[i] / tm:.3f}) at t = {self.total_t[i]:.4g} s; {speed}"
            )
        return out


@njit
def _rnea_along(rb, q, qd, qdd, out, work):
    for k in range(q.shape[0]):
        _rbd.rnea_into(rb, q[k], qd[k], qdd[k], out[k], work)


def _inverse_dynamics(model, ref) -> np.ndarray:
    out = np.empty_like(ref.q)
    _rnea_along(model.arrays(), ref.q, ref.qd, ref.qdd, out, _rbd.make_work(model))
    return out


def _peak(tau: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.abs(tau)
    k = np.argmax(a, axis=0)
    return a[k, np.arange(a.shape[1])], t[k]


#: scenarios whose feasibility is kept (a study's conditions are resolved when it is planned and
#: again when they run: each is computed once for up to this many conditions)
CACHE_SIZE = 1024  # equivalent: a cache size  # pragma: no mutate


@functools.lru_cache(maxsize=CACHE_SIZE)
def _feasibility_cached(sc, stamp: int) -> Feasibility:
    # ``stamp``: the robot file's modification time, as the robot's and the reference's caches
    # are keyed (an edited file is a new robot)
    from ..reference import make_reference

    return _compute(sc, make_reference(sc))


def feasibility(sc, ref=None) -> Feasibility:
    """The :class:`Feasibility` of scenario ``sc`` along its reference (``ref``, default the
    scenario's): computed once per scenario when ``ref`` is the scenario's own (cached)
    reference, as the pre-flight's is, so that the runs of one scenario pay for it once."""
    from ..reference import make_reference
    from ..scenario.robot import _file_stamp

    if ref is None or ref is make_reference(sc):
        return _feasibility_cached(sc, _file_stamp(sc.robot.urdf or sc.robot.mjcf))
    return _compute(sc, ref)


def _compute(sc, ref) -> Feasibility:
    robot = sc.robot_info()
    unc = sc.uncertainty
    tau_nom = _inverse_dynamics(robot.rbd, ref)
    tau_true = _inverse_dynamics(_plant.true_plant(robot, unc), ref)
    viscous, coulomb = sc.friction_arrays()
    viscous = viscous + np.asarray(unc.damping, dtype=np.float64)
    tau_total = tau_true + viscous * ref.qd + coulomb * np.sign(ref.qd)
    dj, amp, om, ph = sc.disturbance_arrays()
    with np.errstate(over="ignore", invalid="ignore"):
        for j, a, w, p in zip(dj, amp, om, ph, strict=True):  # the plant sees tau - tau_d
            tau_total[:, j] += a * np.sin(w * ref.t + p)
    nom_peak, nom_t = _peak(tau_nom, ref.t)
    true_peak, true_t = _peak(tau_true, ref.t)
    total_peak, total_t = _peak(tau_total, ref.t)
    v_peak, v_t = _peak(ref.qd, ref.t)
    return Feasibility(tuple(robot.joint_names), sc.tau_max_array(), nom_peak, nom_t, true_peak,
                       true_t, total_peak, total_t, v_peak, v_t,
                       np.asarray(robot.velocity_limit, dtype=np.float64))  # fmt: skip


def feasibility_problems(sc, ref) -> list[str]:
    """One problem per joint whose torque limit the reference exceeds on the true plant."""
    f = feasibility(sc, ref)
    out = []
    for i in f.infeasible():
        which = "true plant" if f.true_peak[i] >= f.nominal_peak[i] else "plant as described"
        peak, t = ((f.true_peak[i], f.true_t[i]) if which == "true plant"
                   else (f.nominal_peak[i], f.nominal_t[i]))  # fmt: skip
        both = ("" if sc.uncertainty.plant_is_nominal else
                f"; {f.nominal_peak[i]:.4g} as described, {f.true_peak[i]:.4g} on the true plant")  # fmt: skip
        where = "" if sc.uncertainty.plant_is_nominal else f" on the {which}"
        out.append(
            f"limits.tau_max.{i}: got {f.tau_max[i]:g}; the reference needs |tau| = {peak:.4g} "
            f"on joint {f.joint_names[i]} ({peak / f.tau_max[i]:.3g} x its limit) at t = "
            f"{t:.4g} s{where} (inverse dynamics M qdd + C qd + G of the reference{both}): no "
            "controller can follow it; expected a task within the torque limits (a smaller or "
            "slower [joint_reference] or [reference], a centre where gravity pulls less) or "
            "higher limits"
        )
    return out


def tde_warning(worst: float, t_worst: float) -> str | None:
    """A warning when the TDE condition's worst value is at least :data:`TDE_WARN`, saying what
    it means and what to do; None below."""
    if not worst >= TDE_WARN:
        return None
    return (
        f"warning: the TDE condition's worst value {worst:.4f} (at t = {t_worst:.4g} s) is close "
        f"to 1: there the proposed law's estimate of the unknown dynamics corrects only "
        f"{100 * (1 - worst):.2g} % of its error per sample, so it tracks poorly where the arm's "
        "inertia varies most; use a task along which M(q) varies less (a smaller "
        "[joint_reference] amplitude_rad, a centre_rad away from aligned joint axes), or give "
        "the proposed controller a J_bar of your own"
    )


# ------------------------------------------------------------------------------ MuJoCo plant


@functools.lru_cache(maxsize=32)  # equivalent: a cache size  # pragma: no mutate
def _mujoco_problem_cached(section, uncertainty, source_stamp) -> str | None:
    from ..scenario.robot import load_robot_cached

    robot = load_robot_cached(section)
    try:
        m = _plant.mujoco_true_plant(robot, uncertainty, 1e-3)
    except RobotError as exc:
        return f"plant: got 'mujoco'; {exc}; expected a file MuJoCo reads, or plant 'closed-form'"
    tree = _plant.true_plant(robot, uncertainty)
    diff, reason = _plant.mujoco_plant_difference(m, tree, robot)
    if diff <= _plant.MUJOCO_AGREEMENT:
        return None
    hint = _file_hint(robot, not uncertainty.plant_is_nominal)
    return (
        f"plant: got 'mujoco'; MuJoCo's forward dynamics of {robot.source!r} differ from the "
        f"compiled plant's by {diff:.3g} relative on {_plant.MUJOCO_CHECK_STATES} random states "
        f"(at most {_plant.MUJOCO_AGREEMENT:g} allowed): {reason}{hint}; expected the two plants "
        "to be one model: run plant 'closed-form', or make the file's bodies and joints agree"
    )


def _file_hint(robot, changed: bool) -> str:
    """What in an MJCF file makes MuJoCo's model differ from Pinocchio's, where it can be
    seen in the file: a joint with a ``ref`` (MuJoCo's ``qpos0``), a body without
    ``<inertial>`` (MuJoCo derives it from the geoms), a joint away from its body's origin."""
    if robot.format != "mjcf":
        return ""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(robot._mjcf_path).getroot()
    except (OSError, ET.ParseError):  # pragma: no cover - it was read when loaded
        return ""
    notes = []
    comp = root.find("compiler")
    for key, what in (("settotalmass", "rescales the masses"), ("boundmass", "raises small masses"),
                      ("boundinertia", "raises small inertias"),
                      ("inertiafromgeom", "sets inertias from the geoms")):  # fmt: skip
        if comp is not None and comp.get(key) not in (None, "false", "auto", "0"):
            notes.append(f"<compiler {key}=\"{comp.get(key)}\"> {what} in MuJoCo only "
                         "(Pinocchio reads the <inertial> elements as written)")  # fmt: skip
    refs = [j.get("name") for j in root.iter("joint") if float(j.get("ref", "0") or 0) != 0.0]
    if refs:
        notes.append(f"joints {refs} have a ref (MuJoCo's qpos0)")
    no_inertial = [b.get("name") for b in root.iter("body")
                   if b.find("joint") is not None and b.find("inertial") is None]  # fmt: skip
    if no_inertial:
        notes.append(f"bodies {no_inertial} have no <inertial> (MuJoCo derives it from the geoms)")
    off = [j.get("name") for j in root.iter("joint")
           if any(abs(float(x)) > 0 for x in (j.get("pos") or "0 0 0").split())]  # fmt: skip
    if off and changed:  # the [uncertainty] bodies are written in the joints' frames
        notes.append(f"joints {off} are away from their body's origin, where [uncertainty] "
                     "writes the changed bodies")  # fmt: skip
    return f" (in the file: {'; '.join(notes)})" if notes else ""


@functools.lru_cache(maxsize=4)  # equivalent: a cache size  # pragma: no mutate
def _fara_mujoco_problem(section) -> str | None:
    from ..robots.fara_at2 import FaraAT2Params
    from ..robots.mujoco_plant import MujocoPlant
    from ..scenario.robot import load_robot_cached

    robot = load_robot_cached(section)
    diff, reason = _plant.mujoco_plant_difference(MujocoPlant(FaraAT2Params()).model, robot.rbd,
                                                  robot)  # fmt: skip
    if diff <= _plant.MUJOCO_AGREEMENT:
        return None
    return (f"plant: got 'mujoco'; the FARA AT2's MuJoCo plant differs from its closed form by "
            f"{diff:.3g} relative: {reason}; please report this as a bug")  # pragma: no cover


def mujoco_plant_problems(sc) -> list[str]:
    """The problem of running scenario ``sc`` on MuJoCo, if any (module docstring): the FARA
    AT2's own plant (:class:`tdsmc.robots.mujoco_plant.MujocoPlant`, from the closed form's
    parameters) against its compiled tree, any other robot's (and the FARA AT2's with
    ``[uncertainty]``) :func:`tdsmc.plant.mujoco_true_plant` against :func:`tdsmc.plant.true_plant`."""
    if sc.robot.model == "fara_at2" and not sc.robot.locked_joints and sc.uncertainty.plant_is_nominal:
        p = _fara_mujoco_problem(sc.robot)
        return [] if p is None else [p]
    from ..scenario.robot import _file_stamp

    stamp = _file_stamp(sc.robot.urdf or sc.robot.mjcf)
    p = _mujoco_problem_cached(sc.robot, sc.uncertainty, stamp)
    return [] if p is None else [p]


def check_report(pf) -> tuple[list[str], str | None]:
    """What ``tdsmc check`` prints for a problem that passed the pre-flight (``pf``):
    ``(lines, warning)``: the Cartesian path's worst points, the torque the reference needs per
    joint, what the MuJoCo plant removed from the file (when checked for it), the TDE condition
    of the proposed controller's J_bar with its worst point; the warning near 1
    (:func:`tde_warning`) or None."""
    from ..gains import REFERENCE_STRIDE, mass_along_reference_all, tde_condition
    from ..reference import path_checks
    from ..robots.loader import mujoco_removed
    from .controller import controller_for

    sc, ref = pf.scenario, pf.reference
    ctrl = controller_for(sc, "proposed")
    t, Ms = mass_along_reference_all(sc, ref)
    lines = []
    unc = sc.uncertainty
    if unc.payload_changes:
        from .tables import change_step

        k = change_step(float(unc.payload_added_at_s), float(sc.time.sample_time_s))
        lines.append(f"Plant change: the payload of {unc.payload_kg:g} kg added at "
                     f"t = {k * sc.time.sample_time_s:.6g} s (sample {k}); the plant is without "
                     "it before. The torque below is the plant's with it, the TDE condition "
                     "is checked on both")  # fmt: skip
    checks = path_checks(sc, ref)
    if checks is not None:
        lines.append("Cartesian path, worst point of each check:")
        lines += [f"  {line}" for line in checks.lines()]
    lines.append("Torque the reference needs (inverse dynamics; the true plant also with friction "
                 "and disturbance), largest |tau| per joint (N·m, N for a prismatic joint):")  # fmt: skip
    lines += [f"  {line}" for line in feasibility(sc, ref).lines()]
    if "mujoco" in pf.plants:
        removed = mujoco_removed(sc.robot_info()) if sc.robot.model != "fara_at2" else {}
        singular = {"actuators": "actuator", "tendons": "tendon", "sensors": "sensor",
                    "equality constraints": "equality constraint", "keyframes": "keyframe",
                    "bodies with gravity compensation": "body with gravity compensation"}  # fmt: skip
        what = ", ".join(f"{v} {singular.get(k, k) if v == 1 else k}" for k, v in removed.items())
        lines.append("MuJoCo plant: " + (f"the file's {what} removed (the controller's torque is "
                                         "applied as generalised force); " if removed else "")
                     + "its forward dynamics equal the compiled plant's")  # fmt: skip
    worst, k = tde_condition(Ms, ctrl.J_bar)
    q = ref.q[(k % (len(t) // 2 if unc.payload_changes else len(t))) * REFERENCE_STRIDE]
    lines.append(
        f"TDE condition, proposed J_bar = [{', '.join(f'{x:.4g}' for x in ctrl.J_bar)}]: worst "
        f"||I - M(q)^-1 J_bar|| = {worst:.4f} (< 1 needed) at t = {t[k]:.4g} s, "
        f"q_ref = [{', '.join(f'{x:.4g}' for x in q)}] rad"
    )
    return lines, tde_warning(worst, float(t[k]))
