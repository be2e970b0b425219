"""The closed loop: ``Teleoperator``, a facade over the parts it owns.

Owns the facade (``teleoperator``), the pair of arms it runs (``pair``), its commands
(``commands``, ``workspace``, ``walls``), who runs it (``owner``), how it steps
(``stepping``), what it reads of itself (``snapshot``) and the immutable ``State``
(``state``), and its journal of commands (``journal``). It imports every layer under it:
``record``, ``kernel``, ``channel``, ``law``, ``arms``, ``math`` and the base.
"""
