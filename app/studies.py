"""Background studies (the stability map): one at a time, on their own thread.

Each press of "Compute stability map" used to start another heavy thread; twenty
presses took the real-time factor to 0.1 and the memory from 322 to 927 MB. Now a
press while a study runs is answered "one is running" and starts nothing.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

log = logging.getLogger(__name__)


class OneAtATime:
    """Runs ``work`` on a daemon thread unless an earlier one is still running."""

    def __init__(self, name: str):
        self.name = name
        self._busy = threading.Lock()

    @property
    def running(self) -> bool:
        return self._busy.locked()

    def start(self, work: Callable[[], None], on_error: Callable[[Exception], None]) -> bool:
        """Start ``work``; False (and nothing started) if one is running. An exception in
        ``work`` goes to ``on_error``, and the next press may start again."""
        if not self._busy.acquire(blocking=False):
            return False

        def run() -> None:
            try:
                work()
            except Exception as err:  # noqa: BLE001 - reported to the user, not raised
                log.exception("%s failed", self.name)
                on_error(err)
            finally:
                self._busy.release()

        try:
            threading.Thread(target=run, name=self.name, daemon=True).start()
        except BaseException:
            self._busy.release()
            raise
        return True


__all__ = ["OneAtATime"]
