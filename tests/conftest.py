"""Shared fixtures: the arms' DH tables (the oracle) and the loaded plant."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import numpy as np
import pytest

import teleop_core
from teleop_core import assets
from teleop_core.dh import DHTable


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
