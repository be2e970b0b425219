"""Trajectories recorded before the centre was rebuilt (issue 12), to hold it to them.

``python tests/golden.py`` records every scenario below through the public API into
``tests/data/golden.npz``; ``tests/test_golden.py`` replays them and asks for 1e-9
agreement. The file was written once, by the code before the rebuild (the commit is
stored in it), and must not be rewritten to make a test pass: a change of behaviour
that is meant shows as a failure here, and is then argued for in its commit.

Each scenario is a list of steps: ``("ticks", n)`` runs n ticks, recording every
``EVERY``-th; every other step is a command (method name, args, kwargs).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from teleop_core import Teleoperator

DATA = Path(__file__).parent / "data" / "golden.npz"
EVERY = 5  # ticks between recorded rows
UP = [0.0, 0.0, 0.08]
AHEAD = [0.12, 0.0, 0.0]
PITCH = [np.cos(0.2), 0.0, np.sin(0.2), 0.0]  # 23 degrees about y


def _move(tele, offset, wxyz=None):
    s = tele.state
    tele.set_hand_target(
        s.hand_target_position + offset, s.hand_target_wxyz if wxyz is None else wxyz
    )


def _table(tele, depth=0.0, **kw):
    tool = tele.state.slave.tool_position
    return tele.add_wall(tool + [0.0, 0.0, -0.1 - 0.02 + depth], [0.6, 0.6, 0.2], **kw)


def _ahead_wall(tele, kind, covers="tool"):
    tool = tele.state.slave.tool_position
    return tele.add_wall(tool + [0.09, 0.0, 0.0], [0.05, 0.5, 0.5], kind=kind, covers=covers)


# name -> (constructor keyword arguments, steps); a callable step is called with the Teleoperator
SCENARIOS = {
    "free_motion": ({}, [(_move, AHEAD), ("ticks", 300), (_move, UP, PITCH), ("ticks", 300)]),
    "table_contact": ({}, [(_table,), ("ticks", 100), (_move, [0.0, 0.0, -0.1]), ("ticks", 500)]),
    "four_walls": (
        {},
        [
            (_table,),
            (_ahead_wall, "environment"),
            (lambda t: t.add_wall(t.state.slave.tool_position + [0, 0.4, 0], [0.1, 0.1, 0.1]),),
            (lambda t: t.add_plane(t.state.slave.tool_position + [0, 0, 0.5], [0, 0, -1]),),
            ("ticks", 50),
            (_move, [0.1, 0.0, -0.08]),
            ("ticks", 550),
        ],
    ),
    "artificial_wall": (
        {},
        [(_ahead_wall, "artificial"), ("ticks", 50), (_move, AHEAD), ("ticks", 550)],
    ),
    "artificial_arm": (
        {},
        [(_ahead_wall, "artificial", "arm"), ("ticks", 50), (_move, AHEAD), ("ticks", 550)],
    ),
    "euler_angles": ({"orientation": "euler_angles"}, [(_move, UP, PITCH), ("ticks", 600)]),
    "null_space": ({"redundancy": "null_space"}, [(_move, AHEAD, PITCH), ("ticks", 600)]),
    "redundancy_off": ({"redundancy": "off"}, [(_move, AHEAD), ("ticks", 600)]),
    "clutch": (
        {},
        [
            (_move, AHEAD),
            ("ticks", 150),
            ("clutch", True),
            (_move, UP),
            ("ticks", 300),
            ("clutch", False),
            ("ticks", 300),
        ],
    ),
    "limits_far_target": (
        {},
        [
            ("set_limits", {"reflected_force": 5.0}),
            (_table,),
            (_move, [0.5, 0.3, -0.6]),
            ("ticks", 600),
        ],
    ),
    "safe_stop_resume": (
        {},
        [
            (_move, AHEAD),
            ("ticks", 150),
            ("stop", "a test"),
            ("ticks", 300),
            ("resume",),
            ("ticks", 150),
        ],
    ),
    "period_4ms_wrist_roll": (
        {"control_period": 4e-3, "actuate_wrist_roll": True},
        [(_move, UP, PITCH), ("ticks", 250)],
    ),
    "gains_scale_walls_edit": (
        {},
        [
            ("set_gains", {"K_ps": 8000.0, "alpha": 0.7}),
            ("set_mapping", {"scale": 1.5}),
            (_table, 0.01),
            ("ticks", 100),
            ("set_wall", 0, {"stiffness": 20000.0}),
            (_move, [0.0, 0.05, -0.05]),
            ("ticks", 300),
            ("remove_wall", 0),
            ("ticks", 200),
        ],
    ),
}


def row(s) -> np.ndarray:
    """What is compared: both arms' q, qd and law and applied torques, the error, the
    reflected wrench, the contact force, the artificial walls' wrench, the command, L,
    the energy in and whether it is safe-stopped."""
    m, sl = s.master, s.slave
    return np.concatenate(
        [
            [s.time],
            m.q,
            m.qd,
            m.torque,
            m.applied_torque,
            sl.q,
            sl.qd,
            sl.torque,
            sl.applied_torque,
            s.error,
            s.reflected_wrench,
            s.contact_force,
            s.artificial_wrench,
            s.commanded_position,
            [s.lyapunov, s.energy_in, s.safe_stop is not None],
        ]
    )


def run(name: str) -> np.ndarray:
    """One scenario's recorded rows (rows, columns), through the public API."""
    kwargs, steps = SCENARIOS[name]
    # The records are of eq 15 as the paper has it, the slave's default until issue 15
    # made it "elbow_in_reach" (the same bits while the elbow's target stays 1 cm or more
    # in reach: every scenario but limits_far_target, which moves the hand's target 60 cm down).
    tele = Teleoperator(**{"redundancy": "elbow", **kwargs})
    rows = [row(tele.state)]
    for step in steps:
        head, *args = step
        if head == "ticks":
            for _ in range(args[0] // EVERY):
                tele.step(EVERY)
                rows.append(row(tele.state))
        elif callable(head):
            head(tele, *args)
        else:
            kw = args.pop() if args and isinstance(args[-1], dict) else {}
            getattr(tele, head)(*args, **kw)
    return np.array(rows)


def record() -> None:
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"],
        capture_output=True,
        text=True,
        cwd=Path(__file__).parent,
        check=True,
    ).stdout.strip()
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, commit=commit, **{name: run(name) for name in SCENARIOS})
    print(f"recorded {len(SCENARIOS)} scenarios at {commit} into {DATA}")


if __name__ == "__main__":
    if "--force" not in sys.argv and DATA.exists():
        sys.exit(
            f"{DATA} exists; it is the record of the code before issue 12 (--force to overwrite)"
        )
    record()
