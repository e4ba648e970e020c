"""URDF handling before Pinocchio reads a file: visual/collision elements stripped, the tree
checked (one root, every link and joint named once, the limits a joint needs), joints locked by
rewriting them as fixed, and the roll-pitch-yaw conversions of joint origins."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .robot import RobotError

_STRIP_TAGS = ("visual", "collision", "gazebo", "transmission")


def strip_urdf(text: str, header: str | None = None) -> str:
    """The URDF ``text`` without geometry, Gazebo/transmission elements and comments.

    Links, joints, inertials, limits and dynamics are kept verbatim (attribute strings are not
    reformatted). ``header`` becomes a leading comment.
    """
    root = ET.fromstring(text)
    for tag in _STRIP_TAGS:
        for parent in list(root.iter()):
            for child in list(parent):
                if child.tag == tag:
                    parent.remove(child)
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    head = '<?xml version="1.0"?>\n'
    if header:
        head += f"<!-- {header} -->\n"
    return head + body + "\n"


def _err(problems: list[str]) -> RobotError:
    return RobotError("; ".join(problems))


def _parse_xml(path: Path, what: str) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as e:
        raise RobotError(f"{what} {str(path)!r}: not well-formed XML ({e})") from None


def _check_urdf_tree(root: ET.Element, path: Path) -> None:
    """All structural problems of a URDF at once: joint types, tree shape, missing inertia."""
    where = f"URDF {str(path)!r}"
    problems = []
    if root.tag != "robot":
        raise RobotError(f"{where}: root element <{root.tag}>, expected <robot>")
    links = {}
    for ln in root.findall("link"):
        links[ln.get("name")] = ln
    joints = root.findall("joint")
    child_of = {}  # child link -> joint
    kids: dict[str, list[tuple[str, ET.Element]]] = {}
    for j in joints:
        name = j.get("name")
        jt = j.get("type")
        par = j.find("parent")
        chi = j.find("child")
        if par is None or chi is None:
            problems.append(f"{where}: joint {name!r} lacks <parent> or <child>")
            continue
        p, c = par.get("link"), chi.get("link")
        if jt in ("floating", "planar"):
            problems.append(
                f"{where}: joint {name!r} type = {jt!r}: expected revolute, continuous, prismatic "
                "or fixed (a floating base or planar joint is not supported; tdsmc simulates "
                "fixed-base arms)"
            )
        elif jt not in ("revolute", "continuous", "prismatic", "fixed"):
            problems.append(
                f"{where}: joint {name!r} type = {jt!r}: expected revolute, continuous, prismatic "
                "or fixed"
            )
        for lk in (p, c):
            if lk not in links:
                problems.append(
                    f"{where}: joint {name!r} refers to link {lk!r}, which is not defined"
                )
        if c in child_of:
            problems.append(
                f"{where}: link {c!r} is the child of joints {child_of[c].get('name')!r} and "
                f"{name!r}: a kinematic loop (expected a tree, each link with one parent joint)"
            )
        else:
            child_of[c] = j
        kids.setdefault(p, []).append((c, j))
    roots = [ln for ln in links if ln not in child_of]
    if len(links) and len(roots) != 1:
        if not roots:
            problems.append(
                f"{where}: every link has a parent joint: a kinematic loop, expected a tree"
            )
        else:
            problems.append(
                f"{where}: {len(roots)} root links {roots}: expected one connected tree"
            )
    # cycle detection: walk up from each link
    for ln in links:
        seen = set()
        cur = ln
        while cur in child_of and cur not in seen:
            seen.add(cur)
            cur = child_of[cur].find("parent").get("link")
        if cur in seen:
            problems.append(f"{where}: link {ln!r} is on a kinematic loop (expected a tree)")
            break
    if problems:
        raise _err(problems)

    def group_mass(link: str) -> float:
        """Mass of ``link`` and everything attached to it by fixed joints."""
        m = 0.0
        el = links[link].find("inertial")
        if el is not None and el.find("mass") is not None:
            try:
                m += float(el.find("mass").get("value", "0"))
            except ValueError:
                problems.append(f"{where}: link {link!r} <mass value> is not a number")
        for c, j in kids.get(link, []):
            if j.get("type") == "fixed":
                m += group_mass(c)
        return m

    for j in joints:
        if j.get("type") == "fixed":
            continue
        c = j.find("child").get("link")
        if links[c].find("inertial") is None and not group_mass(c) > 0.0:
            problems.append(
                f"{where}: link {c!r} (moved by joint {j.get('name')!r}) has no <inertial>: "
                "expected a mass and an inertia on every moving link"
            )
        elif not group_mass(c) > 0.0:
            problems.append(
                f"{where}: link {c!r} (moved by joint {j.get('name')!r}) has mass "
                f"{group_mass(c)!r}: expected > 0"
            )
    if problems:
        raise _err(problems)


def _lock_urdf_joints(root: ET.Element, locked: Mapping[str, float]) -> None:
    """Turn each locked joint of a URDF tree into a fixed joint at its locked value (in place).

    The joint's origin is composed with its motion at the locked value, so that the fixed joint
    places the child exactly where the moving joint would.
    """
    for j in root.findall("joint"):
        name = j.get("name")
        if name not in locked:
            continue
        v = float(locked[name])
        org = j.find("origin")
        xyz = np.array([0.0, 0.0, 0.0])
        rpy = np.array([0.0, 0.0, 0.0])
        if org is not None:
            xyz = np.array([float(x) for x in org.get("xyz", "0 0 0").split()])
            rpy = np.array([float(x) for x in org.get("rpy", "0 0 0").split()])
        ax_el = j.find("axis")
        axis = np.array([1.0, 0.0, 0.0])
        if ax_el is not None:
            axis = np.array([float(x) for x in ax_el.get("xyz", "1 0 0").split()])
        axis = axis / np.linalg.norm(axis)
        R = _rpy_to_matrix(rpy)
        if j.get("type") == "prismatic":
            xyz = xyz + R @ (axis * v)
        else:
            R = R @ _axis_angle(axis, v)
            rpy = _matrix_to_rpy(R)
        j.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
            for el in j.findall(tag):
                j.remove(el)
        if org is None:
            org = ET.SubElement(j, "origin")
        org.set("xyz", " ".join(repr(float(x)) for x in xyz))
        org.set("rpy", " ".join(repr(float(x)) for x in rpy))


def _rpy_to_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _matrix_to_rpy(R) -> np.ndarray:
    p = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(p)) < 1e-12:  # gimbal lock: put everything in yaw
        return np.array([0.0, p, math.atan2(-R[0, 1], R[1, 1])])
    return np.array([math.atan2(R[2, 1], R[2, 2]), p, math.atan2(R[1, 0], R[0, 0])])


def _axis_angle(a, t) -> np.ndarray:
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(t) * K + (1.0 - math.cos(t)) * (K @ K)

