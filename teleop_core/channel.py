"""The link between the master's side and the slave's: the only way the two sides talk.

Each tick the master's side sends its command, ``COMMAND`` (the mapped tool's pose and
velocity, and whether the clutch holds), and the slave's side sends back the
coupling's wrench on that command, ``WRENCH``. Each side computes its torque from its
own arm and the last message it received (``controller``: ``slave_coupling`` and
``master_torque``). A ``Channel`` carries each message through a ring of
``delay + 1`` slots: what is received is what was sent ``delay`` ticks before. Today the
delay is 0, the identity, and the loop is the paper's.
"""

from __future__ import annotations

import numpy as np

from teleop_core.compiled import jit

__all__ = ["COMMAND_SIZE", "WRENCH_SIZE", "Channel", "advance", "transmit"]

# A command: x_c (3) m, q_c (4) wxyz, v_c (3) m/s, w_c (3) rad/s, hold (1); slave base frame
C_X, C_Q, C_V, C_W, C_HOLD = 0, 3, 7, 10, 13
COMMAND_SIZE = 14
WRENCH_SIZE = 6  # [F_pos (N); W^T F_rot (N m)] on the command, slave base frame


class Channel:
    """Both directions of the link, each a ring of ``delay + 1`` messages.

    ``to_slave`` carries commands, ``to_master`` wrenches; ``heads`` (2,) are the slots
    written next. ``reset`` fills every slot with the given messages, so that a delayed
    channel starts as if it had carried them for ever.
    """

    def __init__(self, delay: int = 0):
        if delay != 0:
            raise ValueError(f"channel delay must be 0 ticks for now, got {delay!r}")
        self.delay = delay
        self.to_slave = np.zeros((delay + 1, COMMAND_SIZE))
        self.to_master = np.zeros((delay + 1, WRENCH_SIZE))
        self.heads = np.zeros(2, dtype=np.int64)

    def reset(self, command=None, wrench=None) -> None:
        self.to_slave[:] = 0.0 if command is None else command
        self.to_master[:] = 0.0 if wrench is None else wrench
        self.heads[:] = 0


@jit
def transmit(ring, heads, direction, message):
    """Send this tick's ``message`` into ``ring`` (direction 0: to the slave, 1: to the
    master) and return what arrives now: the message sent ``len(ring) - 1`` ticks ago (a
    view of its slot). The law evaluated again at the same instant (after a command)
    sends again into the same slot, so each tick sends exactly one message; the slots
    move on once per tick (``advance``), after its physics."""
    slots = ring.shape[0]
    head = heads[direction]
    ring[head] = message
    return ring[(head + 1) % slots]


@jit
def advance(to_slave, heads):
    """The end of a tick: both directions' next messages go into their next slots (both
    rings have ``len(to_slave)`` slots, ``Channel``'s ``delay + 1``)."""
    slots = to_slave.shape[0]
    for direction in range(2):
        heads[direction] = (heads[direction] + 1) % slots
