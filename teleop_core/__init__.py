"""Bilateral stiffness control of teleoperators with dissimilar kinematics.

After J. F. Jansen, R. Kress, S. Babcock and W. Hamel, "Stiffness control of
teleoperators with redundant, dissimilar kinematics", Oak Ridge National Laboratory,
CONF-9008103-1, 1990. Equation numbers in docstrings refer to that paper.

The package is layers that import downward only (docs/architecture.md):

    math      Euler parameters and angles, DH, Jacobians, W, the mapping   numpy only
    arms      arm tables and MJCF, the library, the plant, gravity, limits  + MuJoCo
    law       eqs 13-17, 15 and its modes, 24, 28, artificial walls, 22, gains
    channel   the Channel, one module per scheme
    kernel    the compiled tick over flat buffers
    record    recordings and scene files, replay, export
    loop      Teleoperator, a facade over the parts it owns
    studies   stability, Z-width, transparency, delay, pairs, soak, bench; runner

over a base of ``compiled`` (numba), ``errors``, ``checks`` and ``version``. This module
is the public API: what a script imports from ``teleop_core``.
"""

from teleop_core import arms, moved
from teleop_core.arms.limits import Limits
from teleop_core.errors import ConfigError, ModelError, TeleopError
from teleop_core.law.gains import Gains
from teleop_core.law.walls import Wall
from teleop_core.loop.state import State
from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.record.recording import Recording
from teleop_core.record.replay import Replayer
from teleop_core.version import __version__

moved.install()  # the old module names, for one release

__all__ = [
    "ConfigError",
    "Gains",
    "Limits",
    "ModelError",
    "Recording",
    "Replayer",
    "State",
    "TeleopError",
    "Teleoperator",
    "Wall",
    "__version__",
    "arms",
]
