"""Checks of a robot file when it loads, before and after Pinocchio reads it: every body's
inertia physically possible, the URDF elements Pinocchio's C++ parser would refuse (reported by
us, once, naming the element), the torque limits of an MJCF file (its actuators and joints,
which Pinocchio's reader does not see) and the limits a file leaves unknown.

A physical rigid body has mass ``m >= 0`` and a rotational inertia about its centre of mass that
is symmetric positive semi-definite with principal moments obeying the triangle inequality
``I_1 + I_2 >= I_3`` (each moment is an integral of ``r_a^2 + r_b^2``). A point mass (zero
inertia) and a thin rod (one zero moment) are the limits of that set and are accepted; a
negative moment or a broken triangle inequality is refused, for every body the arm's moving
joints carry (a body fixed to the base moves nothing and is not checked).
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping

import numpy as np

from .robot import RobotError

#: relative tolerance of the inertia checks (of the largest principal moment)
INERTIA_RTOL = 1e-9


def inertia_problem(what: str, mass: float, inertia) -> str | None:
    """The problem of one body's ``mass`` (kg) and rotational inertia about its centre (3x3,
    kg m^2), or None when it is physically possible (module docstring). ``what`` names the
    body in the message."""
    I = np.asarray(inertia, dtype=np.float64)
    if not (math.isfinite(mass) and mass >= 0.0):
        return f"{what}: mass = {mass!r}: expected a finite number >= 0 (kg)"
    if I.shape != (3, 3) or not np.all(np.isfinite(I)):
        return f"{what}: inertia {I.tolist()}: expected finite numbers (kg m^2)"
    w = np.linalg.eigvalsh(0.5 * (I + I.T))
    tol = INERTIA_RTOL * max(float(np.max(np.abs(w))), 1e-300)
    moments = ", ".join(f"{x:.6g}" for x in w)
    if w[0] < -tol:
        return (
            f"{what}: inertia has principal moments [{moments}] kg m^2 (mass {mass:.6g} kg): "
            "a negative moment, expected a positive (semi-)definite inertia"
        )
    if w[0] + w[1] < w[2] - tol:
        return (
            f"{what}: inertia has principal moments [{moments}] kg m^2 (mass {mass:.6g} kg): "
            f"{w[0]:.6g} + {w[1]:.6g} < {w[2]:.6g} breaks the triangle inequality "
            "I1 + I2 >= I3 that every rigid body obeys"
        )
    if mass == 0.0 and w[2] > 0.0:
        return (
            f"{what}: mass 0 with inertia moments [{moments}] kg m^2: expected a mass > 0 for a "
            "body with inertia"
        )
    return None


def _floats(text: str | None, n: int, what: str, problems: list[str]) -> list[float] | None:
    try:
        vals = [float(x) for x in (text or "").split()]
    except ValueError:
        vals = []
    if len(vals) != n:
        problems.append(f"{what}: got {text!r}; expected {n} numbers")
        return None
    return vals


def _attr_float(el: ET.Element, key: str, what: str, problems: list[str]) -> float | None:
    raw = el.get(key, "0")
    try:
        return float(raw)
    except ValueError:
        problems.append(f"{what} {key} = {raw!r}: expected a number")
        return None


def urdf_inertia_problems(root: ET.Element, where: str, moving_links: Iterable[str]) -> list[str]:
    """The inertia problems of the URDF links in ``moving_links`` (links some moving joint
    carries)."""
    return [p for _, p in _urdf_inertia_problems(root, where, moving_links)]


def urdf_bad_inertia_links(root: ET.Element, links: Iterable[str]) -> set[str]:
    """The links among ``links`` whose inertial is not physically possible."""
    return {name for name, _ in _urdf_inertia_problems(root, "", links)}


def _urdf_inertia_problems(root, where, moving_links):
    problems: list[tuple[str, str]] = []
    links = {ln.get("name"): ln for ln in root.findall("link")}
    for name in moving_links:
        el = links[name].find("inertial")
        if el is None:
            continue
        what = f"{where}: link {name!r} <inertial>"
        errs: list[str] = []
        m_el = el.find("mass")
        mass = 0.0 if m_el is None else _attr_float(m_el, "value", f"{what} <mass>", errs)
        i_el = el.find("inertia")
        if mass is None:
            problems.extend((name, e) for e in errs)
            continue
        vals = {}
        for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
            vals[k] = 0.0 if i_el is None else _attr_float(i_el, k, f"{what} <inertia>", errs)
        problems.extend((name, e) for e in errs)
        if any(v is None for v in vals.values()):
            continue
        I = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]],
                      [vals["ixy"], vals["iyy"], vals["iyz"]],
                      [vals["ixz"], vals["iyz"], vals["izz"]]])  # fmt: skip
        p = inertia_problem(what, mass, I)
        if p is not None:
            written = " ".join(f'{k}="{v:.6g}"' for k, v in vals.items())
            problems.append((name, p.replace(" kg m^2 (mass", f" kg m^2 ({written}; mass", 1)))
    return problems


def urdf_moving_links(root: ET.Element, locked: Iterable[str]) -> list[str]:
    """Links with at least one moving (revolute, continuous, prismatic), unlocked joint between
    them and the root: the links whose inertia enters the arm's dynamics."""
    locked = set(locked)
    parent_joint = {}
    for j in root.findall("joint"):
        c = j.find("child")
        if c is not None:
            parent_joint[c.get("link")] = j
    out = []
    for ln in root.findall("link"):
        name, cur, seen = ln.get("name"), ln.get("name"), set()
        while cur in parent_joint and cur not in seen:
            seen.add(cur)
            j = parent_joint[cur]
            if j.get("type") != "fixed" and j.get("name") not in locked:
                out.append(name)
                break
            cur = j.find("parent").get("link")
    return out


def urdf_element_problems(root: ET.Element, where: str) -> list[str]:
    """What urdfdom (Pinocchio's C++ URDF parser) would refuse and print on its own: a robot
    without a name, a revolute or prismatic joint without ``<limit>``, a ``<limit>`` without
    ``effort`` or ``velocity``, limits that are not numbers or ``lower > upper``."""
    problems = []
    if not root.get("name"):
        problems.append(f'{where}: <robot> has no name attribute; expected <robot name="...">')
    for j in root.findall("joint"):
        name, jt = j.get("name"), j.get("type")
        lim = j.find("limit")
        if jt in ("revolute", "prismatic") and lim is None:
            problems.append(
                f"{where}: joint {name!r} (type {jt}) has no <limit>: expected "
                '<limit lower="..." upper="..." effort="..." velocity="..."/> (URDF requires it '
                'for a revolute or prismatic joint; an unbounded revolute joint is type="continuous")'
            )
            continue
        if lim is None or jt not in ("revolute", "prismatic", "continuous"):
            continue
        missing = [k for k in ("effort", "velocity") if lim.get(k) is None]
        if missing:
            problems.append(
                f"{where}: joint {name!r} <limit> has no {' or '.join(missing)} attribute: "
                "expected both effort (N·m or N) and velocity (rad/s or m/s); URDF requires them "
                '(write effort="0" if the torque limit is unknown: tdsmc then asks for it)'
            )
        vals = {}
        for k in ("lower", "upper", "effort", "velocity"):
            if lim.get(k) is None:
                continue
            try:
                vals[k] = float(lim.get(k))
            except ValueError:
                problems.append(f"{where}: joint {name!r} <limit {k}={lim.get(k)!r}>: expected a number")
        if jt != "continuous" and vals.get("lower", 0.0) > vals.get("upper", 0.0):
            problems.append(
                f"{where}: joint {name!r} <limit lower={vals.get('lower', 0.0)!r} "
                f"upper={vals.get('upper', 0.0)!r}>: expected lower <= upper"
            )
    return problems


def urdf_effort_notes(root: ET.Element) -> dict[str, str]:
    """``{joint: why its torque limit is unknown}`` for the joints of a URDF whose ``<limit>``
    gives none (absent, ``effort="0"``, or a negative effort)."""
    notes = {}
    for j in root.findall("joint"):
        jt = j.get("type")
        if jt not in ("revolute", "prismatic", "continuous"):
            continue
        lim = j.find("limit")
        if lim is None:
            notes[j.get("name")] = f"no <limit> (type {jt})"
            continue
        try:
            eff = float(lim.get("effort", "0"))
        except ValueError:
            eff = 0.0
        if not (math.isfinite(eff) and eff > 0.0):
            notes[j.get("name")] = f'<limit effort="{lim.get("effort")}">'
    return notes


def mjcf_inertia_problems(root: ET.Element, where: str) -> list[str]:
    """The inertia problems of every ``<inertial>`` of an MJCF file (``diaginertia``, or
    ``fullinertia`` = ``ixx iyy izz ixy ixz iyz``; a body without one gets its inertia from
    its geoms, which MuJoCo checks itself)."""
    problems: list[str] = []
    for body in root.iter("body"):
        el = body.find("inertial")
        if el is None:
            continue
        what = f"{where}: body {body.get('name') or '(unnamed)'!r} <inertial>"
        mass = _attr_float(el, "mass", what, problems)
        if mass is None:
            continue
        if el.get("fullinertia") is not None:
            v = _floats(el.get("fullinertia"), 6, f"{what} fullinertia", problems)
            if v is None:
                continue
            I = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
            written = f'fullinertia="{el.get("fullinertia")}"'
        elif el.get("diaginertia") is not None:
            v = _floats(el.get("diaginertia"), 3, f"{what} diaginertia", problems)
            if v is None:
                continue
            I = np.diag(v)
            written = f'diaginertia="{el.get("diaginertia")}"'
        else:
            continue
        p = inertia_problem(what, mass, I)
        if p is not None:
            problems.append(p.replace(" kg m^2 (mass", f" kg m^2 ({written}; mass", 1))
    return problems


def mjcf_effort_limits(model, joint_names: Iterable[str]) -> tuple[list[float], dict[str, str]]:
    """``(limits, notes)``: the torque (force) limit of each joint of a compiled MuJoCo
    ``model`` of an MJCF file, in the order of ``joint_names``, and why a joint has none.

    A joint's limit is the smallest of what bounds it: the joint's ``actuatorfrcrange``, and the
    sum over the actuators driving it of each one's bound: ``forcerange`` times ``gear`` when the
    actuator is force-limited, else, for a motor (force = gain x ctrl, no bias), ``ctrlrange``
    times ``gear`` times its gain. A position or affine (servo) actuator without ``forcerange``
    bounds nothing (its ``ctrlrange`` is a position range). Asymmetric ranges give the smaller
    magnitude (tdsmc's limits are symmetric). ``inf`` where nothing bounds the joint."""
    import mujoco

    names = list(joint_names)
    jid = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, k): k for k in range(model.njnt)}
    limits, notes = [], {}
    for name in names:
        k = jid.get(name)
        if k is None:
            limits.append(math.inf)
            notes[name] = "not a joint of the compiled MuJoCo model"
            continue
        bounds = []
        if model.jnt_actfrclimited[k]:
            lo, hi = model.jnt_actfrcrange[k]
            bounds.append(min(abs(lo), abs(hi)))
        act_sum, acts, unbounded = 0.0, 0, []
        for a in range(model.nu):
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[a, 0] != k:
                continue
            acts += 1
            gear = abs(float(model.actuator_gear[a, 0]))
            aname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
            if model.actuator_forcelimited[a]:
                lo, hi = model.actuator_forcerange[a]
                act_sum += gear * min(abs(lo), abs(hi))
            elif (model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
                  and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                  and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
                  and model.actuator_ctrllimited[a]):  # fmt: skip
                lo, hi = model.actuator_ctrlrange[a]
                act_sum += gear * abs(float(model.actuator_gainprm[a, 0])) * min(abs(lo), abs(hi))
            else:
                unbounded.append(aname)
        if acts and not unbounded:
            bounds.append(act_sum)
        if bounds and min(bounds) > 0.0:
            limits.append(float(min(bounds)))
            continue
        limits.append(math.inf)
        if unbounded:
            notes[name] = (f"actuator {', '.join(map(repr, unbounded))} has no forcerange and the "
                           "joint no actuatorfrcrange")  # fmt: skip
        elif acts or bounds:
            notes[name] = "its actuator or actuatorfrcrange bounds it at 0"
        else:
            notes[name] = "no actuator drives it and it has no actuatorfrcrange"
    return limits, notes


def limits_line(joint_names, effort, notes: Mapping[str, str]) -> str:
    """The ``tau_max = [...]`` line of a scenario's ``[limits]`` for a robot whose torque limits
    are partly unknown: the known ones as read, ``T_<joint>`` where the user must give one."""
    cells = [f"{e:g}" if math.isfinite(e) else f"T_{j}" for j, e in zip(joint_names, effort, strict=True)]
    return f"tau_max = [{', '.join(cells)}]"


@contextlib.contextmanager
def captured_stderr():
    """Capture what C++ code (urdfdom, MuJoCo) writes to the process's standard error during
    the block; ``holder["text"]`` has it afterwards. Our own error names the problem instead."""
    holder = {"text": ""}
    try:
        fd = os.dup(2)
    except OSError:  # pragma: no cover - no stderr to capture
        yield holder
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            os.dup2(tmp.fileno(), 2)
            yield holder
        finally:
            with contextlib.suppress(Exception):  # C stdio's buffer into the captured file
                import ctypes

                ctypes.CDLL(None).fflush(None)
            os.dup2(fd, 2)
            os.close(fd)
            tmp.seek(0)
            holder["text"] = tmp.read().decode("utf-8", "replace")


def stderr_reason(text: str) -> str:
    """The C++ parser's own error lines, joined (its ``at line N in file.cpp`` lines dropped)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    keep = [ln.removeprefix("Error:").strip() for ln in lines if not ln.startswith("at line")]
    return "; ".join(dict.fromkeys(keep))


def check_problems(problems: list[str]) -> None:
    if problems:
        raise RobotError("; ".join(problems))
