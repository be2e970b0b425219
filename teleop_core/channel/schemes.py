"""The channel's schemes, registered: what its two ports do about the delay.

Each scheme is declared once here, with its label and the code the compiled tick and the
channel switch on (``ports[link.Z_SCHEME]``); its compiled code is its own module's
(``tdpa``, ``wave``, ``damping``). The UI, scene files, recordings, the CLI and the studies read the
names from ``SCHEMES`` (``teleop_core.registry``).
"""

from __future__ import annotations

from teleop_core.registry import Registry

__all__ = ["DAMPING", "NONE", "SCHEMES", "TDPA", "WAVE"]

SCHEMES = Registry("scheme")
NONE = SCHEMES.register("none", "None", "the paper's coupling across the channel as it is")
TDPA = SCHEMES.register(
    "tdpa", "TDPA", "the time-domain passivity approach (channel.tdpa): observers and controllers"
)
WAVE = SCHEMES.register(
    "wave", "Wave variables", "wave variables (channel.wave): a passive channel at any delay"
)
DAMPING = SCHEMES.register(
    "damping", "Damping injection", "a damper at each side on its own port (channel.damping)"
)
