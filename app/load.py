"""``python -m app.load``: the demo with many clients connected, and its real-time factor.

Starts the app on a free port, then a separate process that opens ``--clients``
(default 20) websocket connections speaking viser's protocol (its versioned
subprotocol) and reads everything the server sends, as browsers would. Over
``--seconds`` (default 60) it prints the simulation's real-time factor, its worst lag,
the scene publish rate, and how many messages each client received.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from typing import TYPE_CHECKING

from app.cli import running_locally

if TYPE_CHECKING:
    from app.realtime import RealTimeLoop
    from app.viewer import TeleopApp
    from teleop_core import Teleoperator

_CLIENTS = """
import sys, threading, time
import viser
from websockets.sync.client import connect
port, n, seconds = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
counts = [0] * n
def client(i):
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                 max_size=None, open_timeout=30) as ws:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                ws.recv(timeout=1.0)
                counts[i] += 1
            except TimeoutError:
                pass
threads = [threading.Thread(target=client, args=(i,)) for i in range(n)]
for t in threads: t.start()
for t in threads: t.join()
print(" ".join(map(str, counts)))
"""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.load", description=__doc__.split("\n")[0])
    p.add_argument("--clients", type=int, default=20)
    p.add_argument("--seconds", type=float, default=60.0)
    args = p.parse_args(argv)

    with running_locally() as (tele, _, loop, app, port):
        result = _measure(args, tele, loop, app, port)
    print(json.dumps(result, indent=2))  # after the server has stopped (and said so)
    return 0 if result["connected"] == args.clients and result["messages_per_client_min"] > 0 else 1


def _measure(
    args: argparse.Namespace, tele: Teleoperator, loop: RealTimeLoop, app: TeleopApp, port: int
) -> dict:
    clients = subprocess.Popen(
        [sys.executable, "-c", _CLIENTS, str(port), str(args.clients), str(args.seconds + 5.0)],
        stdout=subprocess.PIPE,
        text=True,
    )
    time.sleep(5.0)  # every client has connected and had the scene
    loop.reset_counters()
    frames0, sim0, wall0 = app.frames, tele.time, time.perf_counter()
    time.sleep(args.seconds)
    frames, sim, wall = app.frames - frames0, tele.time - sim0, time.perf_counter() - wall0
    status = loop.status()
    counts = [int(c) for c in clients.communicate(timeout=60)[0].split()]
    connected = sum(c > 0 for c in counts)  # clients that received the scene's messages
    result = {
        "clients": args.clients,
        "connected": connected,
        "seconds": wall,
        "real_time_factor": sim / wall,
        "max_lag_ms": status.max_lag * 1e3,
        "publish_hz": frames / wall,
        "messages_per_client_min": min(counts, default=0),
        "messages_per_client_max": max(counts, default=0),
    }
    return result


if __name__ == "__main__":
    sys.exit(main())
