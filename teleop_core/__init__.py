"""Bilateral stiffness control of teleoperators with dissimilar kinematics.

After J. F. Jansen, R. Kress, S. Babcock and W. Hamel, "Stiffness control of
teleoperators with redundant, dissimilar kinematics", Oak Ridge National Laboratory,
CONF-9008103-1, 1990. Equation numbers in docstrings refer to that paper.

The math modules (``euler_parameters``, ``jacobians``, ``dh``) import numpy only;
``plant`` is the only module that imports MuJoCo.
"""

__version__ = "0.1.0"
