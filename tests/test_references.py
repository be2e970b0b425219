"""The library's MJCF models against reference tables that nobody tunes.

``tests/data/references/<arm>.json`` holds the tool pose, the gravity torques and the
links' mass matrix at 20 seeded random configurations inside the source's limits,
computed by ``tools/references.py`` (run by hand, with the ``reference`` extra) from an
implementation independent of the project: Corke's toolbox for the PUMA 560, Pinocchio
from Franka's and Menagerie's published numbers for the Panda and from Drake's
description for the iiwa 14, and, for the arms with no outside source, Pinocchio from a
URDF written from the project's own table. Here only MuJoCo runs (``arm_references``).
"""

from __future__ import annotations

import numpy as np
import pytest
from arm_references import ARMS, TOLERANCE, residuals, table

from teleop_core.arms import library


def test_every_arm_of_the_library_has_a_reference_table():
    assert sorted(ARMS) == sorted(library.available())
    for arm in ARMS:
        ref = table(arm)
        n = len(ref["joints"])
        assert np.shape(ref["q"]) == (20, n) and ref["seed"] == 33
        lim = np.array(ref["qlim"])
        assert np.all((lim[:, 0] <= np.array(ref["q"])) & (np.array(ref["q"]) <= lim[:, 1]))
        assert ref["reference"] and "packages" in ref


@pytest.mark.parametrize("arm", ARMS)
def test_the_model_equals_its_reference(arm):
    """Tool pose to 1e-9 m (and its rotation matrix to 1e-9), gravity to 1e-6 N m, the mass
    matrix to 1e-6 of its largest entry; the PUMA's armature and damping (Jm G^2, B G^2)
    to 1e-9, relative."""
    r = residuals(arm)
    for name, worst in r.items():
        if name.endswith("_as_published"):
            continue
        assert worst <= TOLERANCE[name], f"{arm}: {name} off by {worst:.3g}"


def test_the_puma_differs_from_corkes_model_only_by_link_3s_izz():
    """Against Corke's model unchanged, the gravity torques still agree (link 3's Izz, the
    one change that MuJoCo asks for, weighs nothing) and the mass matrix does not."""
    r = residuals("puma560")
    assert r["gravity_as_published"] <= TOLERANCE["gravity"]
    assert 1e-3 < r["mass_matrix_as_published"] < 1e-2


def test_the_pumas_joint_limits_are_wang_and_chens():
    """q2 in [-45, 225] deg and q3 in [-225, 45] deg (not mirrored), and home inside them."""
    spec = library.resolve("puma560").spec
    assert spec is not None
    lim = np.degrees(np.array(spec["dh"]["qlim"]))
    np.testing.assert_allclose(lim, np.degrees(np.array(table("puma560")["qlim"])), atol=1e-12)
    np.testing.assert_allclose(lim[1:3], [[-45, 225], [-225, 45]], atol=1e-12)
    home = np.degrees(spec["model"]["home"])
    assert np.all((lim[:, 0] < home) & (home < lim[:, 1]))
