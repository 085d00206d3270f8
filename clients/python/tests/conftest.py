"""A real `cp-ppo serve` on a free port with a fresh SQLite file, per test module."""

from __future__ import annotations

import os
import socket
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

REPO = Path(__file__).resolve().parents[3]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def start_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Callable[..., str]]:
    """Starts servers (extra CLI arguments allowed) and returns each one's base URL; all are
    stopped when the module's tests are done."""
    binary = Path(os.environ.get("CP_PPO_BIN", REPO / "target/release/cp-ppo"))
    processes: list[subprocess.Popen[bytes]] = []

    def start(*args: str) -> str:
        folder = tmp_path_factory.mktemp("server")
        base_url = f"http://127.0.0.1:{free_port()}"
        # The server keeps its own descriptor of the log; ours can close at once.
        with open(folder / "server.log", "wb") as log:
            process = subprocess.Popen(
                [
                    binary,
                    "serve",
                    "--addr",
                    base_url.removeprefix("http://"),
                    "--database",
                    f"sqlite://{folder / 'cp-ppo.db'}",
                    "--workers",
                    "1",
                    *args,
                ],
                stdout=log,
                stderr=subprocess.STDOUT,
                # The flags alone configure it: no CP_PPO_API_TOKEN and the like from outside.
                env={k: v for k, v in os.environ.items() if not k.startswith("CP_PPO_")},
            )
        processes.append(process)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if process.poll() is not None:
                raise RuntimeError(f"cp-ppo serve exited: {(folder / 'server.log').read_text()}")
            try:
                if httpx.get(f"{base_url}/health").status_code == 200:
                    return base_url
            except httpx.TransportError:
                time.sleep(0.05)
        raise RuntimeError(f"cp-ppo serve did not answer /health at {base_url}")

    yield start
    for process in processes:
        process.terminate()
        process.wait(timeout=30)
