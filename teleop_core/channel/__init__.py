"""The channel between the master's side and the slave's, and its passivity schemes.

Owns the ``Channel`` (``link``: the messages each way, their delay, jitter and loss, and
each side's held message), the channel's checked settings (``settings``), the schemes'
registry (``schemes``) and one module per scheme: wave variables (``wave``), the
time-domain passivity approach (``tdpa``) and damping injection (``damping``). It
imports ``law`` (a scheme runs the coupling of eq 17 on its own desired pose), ``math`` and
the base.
"""

from teleop_core.channel.link import (
    COMMAND_SIZE,
    WRENCH_SIZE,
    Channel,
    ChannelFigures,
    advance,
    transmit,
)
from teleop_core.channel.schemes import SCHEMES
from teleop_core.channel.settings import channel_mapping, channel_settings

__all__ = [
    "COMMAND_SIZE",
    "SCHEMES",
    "WRENCH_SIZE",
    "Channel",
    "ChannelFigures",
    "advance",
    "channel_mapping",
    "channel_settings",
    "transmit",
]
