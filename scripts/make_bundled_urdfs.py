"""Regenerate the mesh-free URDFs bundled in ``src/tdsmc/robots/data`` from example-robot-data.

    python scripts/make_bundled_urdfs.py          # needs `pip install example-robot-data`

Each bundled file is the upstream URDF with its geometry (``<visual>``, ``<collision>``), its
Gazebo and ros_control elements (``<gazebo>``, ``<transmission>``) and its comments removed;
every link, joint, inertial, limit and dynamics element is kept as written upstream (the numbers
are copied as strings, so nothing is rounded). ``tests/test_robots.py`` checks that the dynamics
of each bundled file equal the upstream file's.
"""

from __future__ import annotations

import importlib.metadata
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from tdsmc.robots.loader import BUNDLED, DATA_DIR, example_robot_data_dir, strip_urdf  # noqa: E402


def main() -> int:
    erd = example_robot_data_dir()
    if erd is None:
        print("example-robot-data is not installed (pip install example-robot-data)")
        return 1
    for name, entry in BUNDLED.items():
        if entry.upstream is None:
            continue
        src = erd / entry.upstream
        header = (
            f"{name}: mesh-free copy of example-robot-data {entry.upstream_version}, "
            f"robots/{entry.upstream}\n"
            f"     (upstream: {entry.origin}; licence: {entry.licence}, see ATTRIBUTION.md).\n"
            "     Geometry, Gazebo/transmission elements and comments removed by\n"
            "     scripts/make_bundled_urdfs.py; kinematics, inertias, limits unchanged."
        )
        text = strip_urdf(src.read_text(encoding="utf-8"), header=header)
        out = DATA_DIR / entry.file
        out.write_text(text, encoding="utf-8", newline="\n")
        print(f"wrote {out.relative_to(ROOT)} ({len(text)} bytes) from {src}")
    # licence texts: the Panda description's own (Apache-2.0) and example-robot-data's
    # (BSD-2-Clause; the UR description declares "BSD" without a text of its own)
    copies = {
        "LICENSE-panda.txt": erd / "panda_description" / "LICENSE",
        "LICENSE-example-robot-data.txt": Path(
            str(importlib.metadata.distribution("example-robot-data").locate_file(""))
        )
        / "example_robot_data-6.0.0.dist-info"
        / "licenses"
        / "LICENSE",
    }
    for dst, src in copies.items():
        (DATA_DIR / dst).write_text(src.read_text(encoding="utf-8"), encoding="utf-8", newline="\n")
        print(f"copied {src} -> {dst}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
