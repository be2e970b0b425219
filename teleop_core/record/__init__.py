"""Recordings and scene files: a session as data, and the run made again from it.

Owns a recording's file format (``format``), the ``Recording`` (``recording``), its replay,
exact or under other settings (``replay.Replayer``), its signals as CSV or Parquet
(``export``) and scene files (``scene_file``). It sits under the loop that writes a
recording: it imports ``kernel`` and the layers under it, never ``loop``. What here makes a
loop (a replay, a scene file's ``build``) makes it through ``loop_factory.LOOP``, where the
loop layer registers ``Teleoperator``.
"""
