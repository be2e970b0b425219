"""The mathematics of the paper that needs no simulator: numpy (and the base's numba) only.

Owns Euler parameters (``euler_parameters``: eqs 1-12 and the corrected eq 21, W), the ZYX
Euler angles kept for the comparison of section XII (``euler_angles``), standard
Denavit-Hartenberg kinematics (``dh``), the manipulator Jacobians of eqs 18-20 from joint
axes and anchors (``jacobians``) and the workspace mapping from the master's base frame
into the slave's (``mapping``). It imports only the base (``teleop_core.compiled``); no
MuJoCo, no other layer.
"""
