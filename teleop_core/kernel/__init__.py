"""The compiled tick: one control period of the whole loop over flat buffers.

Owns where the tick keeps its numbers (``layout``: the offsets of its parameters, state
and outputs), the tick itself (``tick.evaluate``), a stretch of ticks with the physics
(``run``), MuJoCo's C functions called from compiled code (``mjc``), what each side reads
of the plant (``sensing``), the parameters packed per command (``parameters``), the named
views of one evaluation (``evaluation``), the snapshot's world-frame numbers (``world``)
and the limits enforced on every tick and the watchdogs (``safety``). It imports
``channel``, ``law``, ``arms``, ``math`` and the base.
"""
