"""Bilateral stiffness control of teleoperators with dissimilar kinematics.

After J. F. Jansen, R. Kress, S. Babcock and W. Hamel, "Stiffness control of
teleoperators with redundant, dissimilar kinematics", Oak Ridge National Laboratory,
CONF-9008103-1, 1990. Equation numbers in docstrings refer to that paper.

The math modules (``euler_parameters``, ``jacobians``, ``dh``, ``controller``,
``gains``, ``mapping``, ``walls``, ``lyapunov``) import numpy only; ``plant`` is the
only module that imports MuJoCo. ``Teleoperator``, the closed loop, is imported on
first use so that ``import teleop_core`` stays light.
"""

__version__ = "0.1.0"
__all__ = ["Gains", "Teleoperator", "Wall"]


def __getattr__(name: str):
    if name == "Teleoperator":
        from teleop_core.teleoperator import Teleoperator

        return Teleoperator
    if name == "Gains":
        from teleop_core.gains import Gains

        return Gains
    if name == "Wall":
        from teleop_core.walls import Wall

        return Wall
    raise AttributeError(f"module 'teleop_core' has no attribute {name!r}")
