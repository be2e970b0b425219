"""What a run of the stability and Z-width studies does, once its transient is over: the
kinds ``stability.classify_run`` tells apart (and the maps colour)."""

from __future__ import annotations

__all__ = ["DECAYING", "DIVERGENT", "KINDS", "LIMIT_CYCLE"]

DECAYING, LIMIT_CYCLE, DIVERGENT = "decaying", "limit_cycle", "divergent"
KINDS = (DECAYING, LIMIT_CYCLE, DIVERGENT)
