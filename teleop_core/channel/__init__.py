"""The channel between the master's side and the slave's, and its passivity schemes.

Owns the ``Channel`` (``link``: the messages each way, their delay, jitter and loss, and
each side's held message), the channel's checked settings (``settings``), and one module per
scheme: wave variables (``wave``) and the time-domain passivity approach (``tdpa``). It
imports ``law`` (a scheme runs the coupling of eq 17 on its own desired pose), ``math`` and
the base.
"""

from teleop_core.channel.link import Channel

__all__ = ["Channel"]
