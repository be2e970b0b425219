"""The control law: what each side computes from its own arm and the message it received.

Owns the two stiffness controllers and the hand (``controller``: eqs 13-17, 20-21, 24; and
``composed``, the same for scripts), the redundancy torques (eq 15 and its modes:
``controller``, ``reach``), the environment's contact (eq 28: ``walls``, ``contact``), the
artificial walls (``fixtures``), the Lyapunov function (eq 22: ``lyapunov``) and the gains
(``gains``). It imports ``math``, ``arms`` (the figures the gains are derived from) and the
base; never MuJoCo's data directly: what it reads of the plant is handed to it.
"""
