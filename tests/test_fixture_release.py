"""An artificial wall never makes the command jump: the soak's trip at 177 s."""

import numpy as np

from teleop_core.law.fixtures import Fixture, project


def test_a_command_held_behind_a_face_does_not_jump_when_it_passes_the_box_edge():
    """Held 41 mm behind a thin box's face, the command slid past the box's side edge:
    the face was let go, the command jumped 41 mm, the wall's spring (2.2 J) vanished and
    the coupling's grew by 3.1 J: 0.87 J made in one tick, at every control period."""
    alpha, K_pm = 0.5, 0.5 * 2500.0
    fix = Fixture(18, np.zeros(3), np.eye(3), np.array([0.0656, 0.1022, 0.2259]), 5000.0, 0.0)
    faces = {18: (1, -1.0)}  # held on the -y face
    x_s = np.array([0.06, -0.1022, 0.0])  # the slave at the surface
    X, path = [], np.linspace(0.060, 0.070, 21)  # across the side edge at x = 0.0656
    for x0 in path:
        x = np.array([x0, -0.1022 + 0.0415, 0.0])  # 41.5 mm behind the face
        p = project(x, np.zeros(3), (fix,), alpha, faces)
        faces = p.faces
        e = x_s - p.point
        X.append(0.5 * K_pm * e @ e + p.energy)
        assert abs(p.point[1] - (-0.1022)) < 1e-12  # still on the face's plane
    X = np.array(X)
    # the slave and the wall exchange no work here but through the command's slide along the
    # face, which changes the coupling's energy smoothly
    assert np.max(np.abs(np.diff(X))) < 0.05
