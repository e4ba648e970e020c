"""Remark 2: the TDE gain must satisfy ||I - M(q)^-1 J_bar|| < 1 along the task."""

import numpy as np

from tdsmc import ProposedParams, Scenario
from tdsmc.reference import make_reference


def test_tde_condition_along_path():
    sc = Scenario()
    robot = sc.robot_model()
    Jbar = np.diag(ProposedParams().J_bar)
    ref = make_reference(sc)
    norms = [
        np.linalg.norm(np.eye(3) - np.linalg.solve(robot.mass_matrix(q), Jbar), 2)
        for q in ref.q[::20]
    ]
    # docs/model.md: "about 0.91 at most"
    assert max(norms) < 1.0
    assert abs(max(norms) - 0.91) < 0.01
    # and it fails for a J_bar that is too large (so the check can fail)
    big = np.diag([4.0, 4.0, 2.0])
    assert np.linalg.norm(np.eye(3) - np.linalg.solve(robot.mass_matrix(ref.q[0]), big), 2) > 1.0
