"""The closed loop: ``Teleoperator``, a facade over the parts it makes and owns.

The facade (``teleoperator``) holds its parts and nothing else: the pair of arms and
their plant (``pair.Pair``, unchanged once made), the settings in force and the compiled
loop's buffers that several parts share (``data.LoopData``, public fields), the law at
this instant and the ``State`` (``snapshot.Snapshots``; the immutable ``State`` is
``state``'s), the walls (``walls.Walls``), the workspace mapping and the clutch
(``workspace.Workspace``), the settings commands (``commands.Settings``), the limits,
the safe stop and the watchdogs (``safety.Safety``), the ticks (``stepping.Stepper``),
who runs the loop (``owner.Ownership``, and ``owner.command``, which makes a facade
method a journaled command) and the journal of commands (``journal.Journal``). Each part
is given the parts it needs and reads none of their private names. It imports every
layer under it: ``record``, ``kernel``, ``channel``, ``law``, ``arms``, ``math`` and the
base.
"""
