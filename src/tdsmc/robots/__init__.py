"""Robot models: the FARA AT2's closed form, URDF / MJCF robots through Pinocchio, and the
compiled rigid-body dynamics (:mod:`tdsmc.robots.rbd`) the simulator uses for any arm.

``load_robot("panda")``, ``load_robot("ur5")``, ``load_robot("fara_at2")`` or
``load_robot("path/to/arm.urdf")``: see :mod:`tdsmc.robots.loader`.
"""

from .loader import BUNDLED, Robot, RobotError, load_robot, mujoco_model

__all__ = ["BUNDLED", "Robot", "RobotError", "load_robot", "mujoco_model"]
