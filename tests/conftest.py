"""Shared fixtures: the arms' DH tables (the oracle) and the loaded plant."""

from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path

import msgspec
import numpy as np
import pytest
import viser
import zstandard
from websockets.sync.client import connect

import teleop_core
from teleop_core import assets
from teleop_core.math.dh import DHTable


def pytest_report_header() -> str:
    """Which teleop_core is under test: the checkout's, or an installed one."""
    return f"teleop_core: {Path(teleop_core.__file__).parent}; models: {assets.DIR}"


def load_spec(arm: str) -> dict:
    return json.loads(assets.path(f"{arm}.json").read_text())


@pytest.fixture(scope="session")
def kraft_dh() -> DHTable:
    return DHTable.from_dict(load_spec("kraft")["dh"])


@pytest.fixture(scope="session")
def cesarm_dh() -> DHTable:
    return DHTable.from_dict(load_spec("cesarm")["dh"])


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1990)


def random_q(rng: np.random.Generator, arm: str) -> np.ndarray:
    """Joint angles drawn uniformly inside the arm's limits."""
    lim = np.asarray(load_spec(arm)["dh"]["qlim"])
    return rng.uniform(lim[:, 0], lim[:, 1])


def free_port() -> int:
    """A TCP port on loopback that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Client:
    """One websocket client: sends messages, and records everything the server sends."""

    def __init__(self, port: int, camera: bool = True):
        self.ws = connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None,
            open_timeout=30,
        )
        self.messages: list[dict] = []
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        # viser counts a client as connected once it reports its camera, as a browser does
        if camera:
            self.send(
                "ViewerCameraMessage",
                wxyz=[1.0, 0, 0, 0],
                position=[3.0, 0, 1],
                fov=1.0,
                near=0.01,
                far=100.0,
                image_height=600,
                image_width=800,
                look_at=[0.0, 0, 0],
                up_direction=[0.0, 0, 1],
            )

    def _read(self) -> None:
        unzip = zstandard.ZstdDecompressor()
        while not self._closed.is_set():
            try:
                raw = self.ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - closed
                return
            size, packed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
            inner = unzip.decompress(raw[16 : 16 + packed], max_output_size=size)
            with self._lock:
                self.messages.extend(msgspec.msgpack.decode(inner)["messages"])

    def send(self, kind: str, **fields) -> None:
        self.ws.send(msgspec.msgpack.encode({"type": kind, **fields}))

    def value(self, uid: str):
        """The latest value the server told this client for control ``uid``."""
        latest = None
        with self._lock:
            for m in self.messages:
                if m.get("uuid") != uid:
                    continue
                if m["type"] == "GuiUpdateMessage" and "value" in m["updates"]:
                    latest = m["updates"]["value"]
                elif "value" in m and m["type"] != "GuiUpdateMessage":
                    latest = m["value"]
        return latest

    def orientation(self, name: str):
        with self._lock:
            found = [
                m["wxyz"]
                for m in self.messages
                if m["type"] == "SetOrientationMessage" and m.get("name") == name
            ]
        return np.asarray(found[-1]) if found else None

    def notifications(self) -> list[str]:
        with self._lock:
            return [
                f"{m['props']['title']}: {m['props']['body']}"
                for m in self.messages
                if m["type"] == "NotificationShowMessage"
            ]

    def close(self) -> None:
        self._closed.set()
        self.ws.close()

    def control(self, label: str) -> str:
        """The uuid of the control labelled ``label`` that the server made for this client."""
        with self._lock:
            found = [
                m["uuid"]
                for m in self.messages
                if m.get("props", {}).get("label") == label and "uuid" in m
            ]
        assert found, f"this client was never sent a control {label!r}"
        return found[-1]

    def tab(self, app):
        """The app's ``TabView`` for this client (found by the uuid of its arrow slider)."""
        mine = self.control("Arrow length (mm per N)")
        return next(v for v in app.tabs.all() if v.arrow_scale._impl.uuid == mine)


@pytest.fixture
def session():
    """The demo's session (``app.session.Session``) on a free loopback port, started;
    stopped with its server afterwards."""
    from app.cli import build

    _, server, _, app = build("127.0.0.1", free_port())
    app.session.start()
    yield app.session
    app.session.stop()
    server.stop()


def wait_for(condition, seconds: float = 3.0) -> bool:
    """Whether ``condition()`` came true within ``seconds`` (polled every 50 ms)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return condition()
