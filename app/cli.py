"""``teleop-demo``: serve the interactive teleoperation demo in the browser.

teleop-demo                      # http://127.0.0.1:8080
teleop-demo --port 9000 --scene my_scene.json --control-period 0.002
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import logging
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numba
import viser

from app.guard import install as install_guard
from app.realtime import RealTimeLoop
from app.session import Session
from app.viewer import TeleopApp
from teleop_core import Teleoperator
from teleop_core.arms.library import ArmSource, available, resolve
from teleop_core.assets import DEFAULT_PAIR
from teleop_core.errors import ConfigError
from teleop_core.kernel import tick
from teleop_core.record.scene_file import apply_scene, parse_scene

LOOPBACK = ("127.0.0.1", "localhost", "::1")
COMPILING = (
    "compiling the control law with numba (a minute or two on an idle machine, more on a "
    "busy one; once: it is cached afterwards)..."
)


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port must be a whole number, got {text!r}") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in 1..65535, got {port}")
    return port


def _period(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"control period must be seconds, got {text!r}") from None
    if not 0.2e-3 <= value <= 20e-3:
        raise argparse.ArgumentTypeError(
            f"control period must be in [0.0002, 0.02] s (0.2 to 20 ms), got {value}"
        )
    return value


def _scene(text: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"scene file {text!r} does not exist")
    return path


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="teleop-demo",
        description="Bilateral stiffness-controlled teleoperation with dissimilar arms (Jansen "
        "et al., ORNL 1990), in the browser: by default a 6-DOF replica master and a 7-DOF "
        "redundant slave, or any pair of the arm library (--master, --slave).",
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1, this machine only; anything "
        "else lets others on the network drive the arms)",
    )
    p.add_argument("--port", type=_port, default=8080, help="port to listen on (default 8080)")
    p.add_argument(
        "--scene",
        type=_scene,
        default=None,
        help="a scene file (JSON: walls, gains, mapping, modes) to start from",
    )
    p.add_argument(
        "--master",
        type=_arm,
        default=None,
        metavar="NAME_OR_PATH",
        help=f"the master arm: one of {', '.join(_arm_names())}, or a .json table "
        f"or an MJCF .xml file (default {_default_pair()[0]})",
    )
    p.add_argument(
        "--slave",
        type=_arm,
        default=None,
        metavar="NAME_OR_PATH",
        help=f"the slave arm, likewise (default {_default_pair()[1]})",
    )
    p.add_argument(
        "--control-period",
        type=_period,
        default=1e-3,
        metavar="SECONDS",
        help="control period T in seconds, 0.0002 to 0.02 (default 0.001, 1 kHz)",
    )
    return p


def _arm_names() -> tuple[str, ...]:
    return available()


def _default_pair() -> tuple[str, str]:
    return DEFAULT_PAIR


def _arm(text: str) -> ArmSource:
    """A library name or a file, checked now so that a bad one is refused before the server."""
    try:
        return resolve(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def build(
    host: str,
    port: int,
    scene: Path | None = None,
    control_period: float = 1e-3,
    master: str | Path | None = None,
    slave: str | Path | None = None,
) -> tuple[Teleoperator, viser.ViserServer, RealTimeLoop, TeleopApp]:
    """Make the Teleoperator, its real-time loop, the viser server and the app (not
    started; ``app.session`` starts, stops and switches them). A scene file that names its
    arms (``scene_file``) gives them, unless ``master`` or ``slave`` disagree.

    Raises ValueError for a bad scene file or arm, before any server is started.
    """
    parsed = parse_scene(scene.read_bytes()) if scene is not None else None
    if parsed is not None and parsed.arms is not None:  # the file's arms, unless told others
        for role, given, recorded in zip(
            ("master", "slave"), (master, slave), parsed.arms, strict=True
        ):
            if given is not None and resolve(given).key != recorded:
                raise ConfigError(
                    f"the scene file is for the {role} {recorded}, but --{role} "
                    f"says {resolve(given).key}"
                )
        master, slave = parsed.arms
    # Run the demo ahead of a browser on the same machine, where the OS allows it: every
    # thread started from here on inherits this (a simulator's usual privilege).
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, 0, -5)
    # The first start compiles the kernels: say so at once, or if a stale cache makes it slow.
    with _said_if_slow(COMPILING, after=5.0 if _kernels_cached() else 0.0):
        tele = Teleoperator(control_period=control_period, master=master, slave=slave)
    if parsed is not None:
        apply_scene(tele, parsed)
    server = viser.ViserServer(
        host=host, port=port, label="Teleoperation (Jansen et al. 1990)", verbose=False
    )
    server.gui.configure_theme(show_share_button=False, control_width="large")
    # share links would expose the arms to the internet; viser has no switch to refuse them
    server.request_share_url = _refuse_share  # type: ignore[method-assign]
    guard = install_guard(server)  # refuse what browsers never send (see app/guard.py)
    # Hand the interpreter between threads every 0.5 ms (Python's default is 5 ms), so the
    # simulation thread is never kept waiting long by viser's or the renderer's work.
    sys.setswitchinterval(0.0005)
    session = Session(server, guard, tele)
    # Everything made so far lives as long as the server: keep the collector from walking
    # it again (a full collection of it held every thread for up to 0.1 s).
    gc.collect()
    gc.freeze()
    return tele, server, session.loop, session.app


@contextlib.contextmanager
def running_locally(
    scene: Path | None = None,
) -> Iterator[tuple[Teleoperator, viser.ViserServer, RealTimeLoop, TeleopApp, int]]:
    """The demo (``build``) on a free port of 127.0.0.1, its loop and renderer started:
    ``(tele, server, loop, app, port)``; all stopped on leaving. For scripts and tests
    that drive it (``app.screenshot``, ``app.load``)."""

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    tele, server, loop, app = build("127.0.0.1", port, scene)
    app.session.start()
    try:
        yield tele, server, loop, app, port
    finally:
        app.session.stop()
        server.stop()


def _kernels_cached() -> bool:
    """Whether numba's cache holds the compiled tick (``@njit(cache=True)`` writes it next to
    the source, or under ``NUMBA_CACHE_DIR``); it may still be stale."""
    beside = Path(tick.__file__).parent / "__pycache__"
    if beside.is_dir() and next(beside.glob("tick.*.nbi"), None):
        return True
    cache_dir = getattr(numba.config, "CACHE_DIR", "")  # (set from NUMBA_CACHE_DIR at import)
    chosen = Path(cache_dir) if cache_dir else None
    return bool(chosen and chosen.is_dir() and next(chosen.rglob("tick.*.nbi"), None))


@contextlib.contextmanager
def _said_if_slow(message: str, after: float, every: float = 30.0) -> Iterator[None]:
    """Print ``message`` if the block is still running ``after`` seconds on, then every
    ``every`` seconds how long so far, then how long it took: no one waits in silence."""
    start = time.perf_counter()
    done, said = threading.Event(), threading.Event()

    def say() -> None:
        if done.wait(after):
            return
        said.set()
        print(message, flush=True)
        while not done.wait(every):
            print(f"  still compiling ({time.perf_counter() - start:.0f} s)...", flush=True)

    threading.Thread(target=say, name="compiling-notice", daemon=True).start()
    try:
        yield
    finally:
        done.set()
        if said.is_set():
            print(f"  compiled in {time.perf_counter() - start:.0f} s", flush=True)


def _refuse_share(*_args: Any, **_kwargs: Any) -> None:
    logging.getLogger(__name__).warning("refused a request for a share link")
    return None


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.host not in LOOPBACK:
        print(
            f"WARNING: listening on {args.host}: anyone who can reach this machine on port "
            f"{args.port} can drive the arms.",
            file=sys.stderr,
        )
    try:
        tele, server, loop, app = build(
            args.host, args.port, args.scene, args.control_period, args.master, args.slave
        )
    except ValueError as err:
        print(f"teleop-demo: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"teleop-demo: cannot listen on {args.host}:{args.port}: {err}", file=sys.stderr)
        return 2
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):  # before the URL: a stop may follow at once
        signal.signal(sig, lambda *_: done.set())
    app.session.start()
    url_host = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    print(
        f"Teleoperation demo at http://{url_host}:{server.get_port()}  (Ctrl-C to stop)", flush=True
    )
    while not done.wait(0.2):  # a timed wait lets the signal handlers run
        pass
    print("stopping...", flush=True)
    app.session.stop()
    server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
