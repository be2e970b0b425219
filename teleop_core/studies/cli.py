"""The studies' command lines, as console scripts: ``teleop-study NAME [options]`` and
``teleop-bench [options]`` (each also ``python -m teleop_core.studies.<module>``).

    teleop-study stability      the gain-selection table and map (section XI)
    teleop-study zwidth         which walls the loop renders stably
    teleop-study transparency   the impedance the operator feels, against the wall's
    teleop-study delay          the loop across a delay, pressing on a table
    teleop-study pairs          the paper's cases 1 and 2 on every pair of arms
    teleop-study soak           a long run with everything changing at random
    teleop-study compare        one recorded hand motion under other settings
    teleop-study runner         the runner's backends timed on one Z-width
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from teleop_core.studies import (
    bench,
    compare,
    delay,
    pairs,
    soak,
    stability,
    timing,
    transparency,
    zwidth,
)

__all__ = ["STUDIES", "bench_main", "study_main"]

STUDIES: dict[str, Callable[[list[str] | None], int | None]] = {
    "stability": stability.main,
    "zwidth": zwidth.main,
    "transparency": transparency.main,
    "delay": delay.main,
    "pairs": pairs.main,
    "soak": soak.main,
    "compare": compare.main,
    "runner": timing.main,
}


def study_main(argv: list[str] | None = None) -> int:
    """``teleop-study NAME [options]``: run the study ``NAME`` with its own options."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args or args[0] in ("-h", "--help") or args[0] not in STUDIES:
        names = ", ".join(STUDIES)
        print(
            __doc__.split("\n\n", 1)[1].rstrip() + "\n\n`teleop-study NAME --help` gives "
            "a study's options.",
            file=sys.stdout if args else sys.stderr,
        )
        if args and args[0] not in ("-h", "--help"):
            print(f"teleop-study: no study {args[0]!r}; the studies: {names}", file=sys.stderr)
            return 2
        return 0 if args else 2
    return STUDIES[args[0]](args[1:]) or 0


def bench_main(argv: list[str] | None = None) -> int:
    """``teleop-bench [options]``: the benchmark (``teleop_core.studies.bench``)."""
    return bench.main(argv) or 0
