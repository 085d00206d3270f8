"""The service with the real Python env server (Gymnasium): register, train, certify and
predict on an env the service does not ship; an env server killed mid-job, one that sends bad
frames and one with spaces the service does not support, each met with a clean error."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

CLIENT_DIR = Path(__file__).resolve().parents[1]
TESTS_DIR = Path(__file__).resolve().parent

# A few seconds of training: 4 rollouts of 2 envs x 128 steps, a short certification.
SHORT = {
    "total_steps": 1024,
    "n_envs": 2,
    "n_steps": 128,
    "n_epochs": 1,
    "n_min": 50,
    "n_update": 2,
    "n_evaluations": 2,
    "eval_episodes": 2,
    "certify_episodes": 30,
    "certify_test_episodes": 20,
    "seed": 3,
}


@pytest.fixture(scope="module")
def start_env_server() -> Iterator[Callable[..., tuple[str, subprocess.Popen[str]]]]:
    """Starts env servers (arguments of `python -m cp_ppo_client.env_server`) on free ports;
    returns each one's address and process. All are stopped at the end."""
    processes: list[subprocess.Popen[str]] = []

    def start(*args: str) -> tuple[str, subprocess.Popen[str]]:
        process = subprocess.Popen(
            [sys.executable, "-m", "cp_ppo_client.env_server", "--port", "0", *args],
            cwd=CLIENT_DIR,
            env={**os.environ, "PYTHONPATH": f"{CLIENT_DIR}{os.pathsep}{TESTS_DIR}"},
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        processes.append(process)
        assert process.stdout is not None
        # Warnings (an unsupported space) may come before the line that says it listens.
        for line in process.stdout:
            if line.startswith("env_server: serving"):
                return line.rsplit(" ", 1)[1].strip(), process
        raise AssertionError(f"the env server exited: {process.wait()}")

    yield start
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()


@pytest.fixture(scope="module")
def server(start_server: Callable[..., str]) -> httpx.Client:
    with httpx.Client(base_url=start_server(), timeout=60) as client:
        yield client


def register(server: httpx.Client, name: str, address: str, **extra) -> httpx.Response:
    return server.post("/envs", json={"name": name, "address": address, **extra})


def wait_until_ended(server: httpx.Client, job_id: int, timeout: float = 180) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = server.get(f"/jobs/{job_id}").json()
        if job["status"] not in ("queued", "running"):
            return job
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} did not end: {job}")


@pytest.mark.parametrize(
    ("env_id", "state"),
    [("CartPole-v1", [0.0, 0.1, -0.02, 0.0]), ("Pendulum-v1", [1.0, 0.0, 0.5])],
)
def test_a_gymnasium_env_trains_certifies_and_predicts_through_the_env_server(
    server, start_env_server, env_id, state
) -> None:
    address, _ = start_env_server("--env", env_id)
    name = f"gym-{env_id}"
    registered = register(server, name, address)
    assert registered.status_code == 201, registered.text
    env = registered.json()
    assert env["kind"] == "remote"
    assert env["remote"]["env_name"] == env_id
    assert env["remote"]["env_version"].startswith("gymnasium")
    assert name in [e["id"] for e in server.get("/envs").json()]

    created = server.post("/jobs", json={"env": name, **SHORT})
    assert created.status_code == 201, created.text
    job = wait_until_ended(server, created.json()["id"])
    assert job["status"] == "succeeded", job
    assert job["episode_resume"] == "fresh"
    certification = job["certification"]["certification"]
    assert (certification["n"], certification["test_n"]) == (30, 20)
    assert certification["env_steps"] > 50

    answer = server.post("/predict", json={"job_id": job["id"], "states": [state]})
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert body["calibration"]["kind"] == "certified"
    prediction = body["predictions"][0]
    assert prediction["lower"] < prediction["value"] < prediction["upper"]


def test_an_env_server_killed_mid_job_fails_the_job_cleanly(server, start_env_server) -> None:
    address, process = start_env_server("--env", "CartPole-v1")
    assert register(server, "killed-cartpole", address).status_code == 201
    long_job = {**SHORT, "total_steps": 2_000_000, "n_evaluations": 200}
    job_id = server.post("/jobs", json={"env": "killed-cartpole", **long_job}).json()["id"]
    deadline = time.monotonic() + 60
    while server.get(f"/jobs/{job_id}").json()["progress"]["steps_done"] < 512:
        assert time.monotonic() < deadline, "the job never made progress"
        time.sleep(0.1)
    process.kill()
    job = wait_until_ended(server, job_id, timeout=60)
    assert job["status"] == "failed", job
    assert job["error"].startswith("remote env killed-cartpole: "), job["error"]
    # What it trained before is kept, and the service goes on serving.
    assert server.get(f"/jobs/{job_id}/metrics").json()["points"]
    assert server.get("/health").json()["status"] == "ok"


@pytest.mark.parametrize(
    ("fault", "expected"),
    [
        ("nan_obs", "non-finite value nan"),
        ("inf_reward", "non-finite reward inf"),
        ("wrong_shape", "STEPPED is cut short"),
        ("oversize", "oversize frame"),
        ("stall", "no reply within 1 s"),
        ("die", "closed the connection"),
    ],
)
def test_bad_data_from_an_env_server_fails_its_job_with_the_reason(
    server, start_env_server, fault, expected
) -> None:
    address, _ = start_env_server("--env", "CartPole-v1", "--fault", fault)
    name = f"faulty-{fault.replace('_', '-')}"
    assert register(server, name, address, timeout_seconds=1).status_code == 201
    job_id = server.post("/jobs", json={"env": name, **SHORT}).json()["id"]
    job = wait_until_ended(server, job_id, timeout=60)
    assert job["status"] == "failed", job
    assert job["error"].startswith(f"remote env {name}: "), job["error"]
    assert expected.lower() in job["error"].lower(), job["error"]


def test_registration_refuses_another_version_and_unsupported_spaces(
    server, start_env_server
) -> None:
    address, _ = start_env_server("--env", "CartPole-v1", "--fault", "bad_version")
    refused = register(server, "old-protocol", address)
    assert refused.status_code == 422
    assert refused.headers["content-type"] == "application/problem+json"
    assert "protocol version 99" in refused.json()["detail"]

    address, _ = start_env_server("--make", "env_server_envs:make_dict_env")
    refused = register(server, "dict-obs", address)
    assert refused.status_code == 422
    detail = refused.json()["detail"]
    assert "Dict(" in detail and "supported: Box or Discrete observations" in detail, detail

    names = [e["id"] for e in server.get("/envs").json()]
    assert "old-protocol" not in names and "dict-obs" not in names


def test_a_discrete_observation_is_posted_as_its_index_or_one_hot(server, start_env_server) -> None:
    address, _ = start_env_server("--env", "FrozenLake-v1")
    assert register(server, "lake", address).status_code == 201
    job = wait_until_ended(server, server.post("/jobs", json={"env": "lake", **SHORT}).json()["id"])
    assert job["status"] == "succeeded", job
    one_hot = [0.0] * 16
    one_hot[5] = 1.0
    answer = server.post("/predict", json={"job_id": job["id"], "states": [[5], one_hot]})
    assert answer.status_code == 200, answer.text
    by_index, by_one_hot = answer.json()["predictions"]
    # The same state's prediction, each with an id of its own (for its feedback).
    assert by_index.pop("prediction_id") != by_one_hot.pop("prediction_id")
    assert by_index == by_one_hot
    for bad in ([0.5] * 16, [0.0] * 16, [16], [2.5]):
        refused = server.post("/predict", json={"job_id": job["id"], "states": [bad]})
        assert refused.status_code == 422, (bad, refused.text)
        assert "one-hot encoding (16 values" in refused.json()["detail"]


def conformance(address: str) -> subprocess.CompletedProcess[str]:
    binary = os.environ.get("CP_PPO_BIN", str(CLIENT_DIR.parents[1] / "target/release/cp-ppo"))
    return subprocess.run(
        [binary, "env", "check", address],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1", "FrozenLake-v1"])
def test_the_env_server_passes_the_conformance_check(start_env_server, env_id) -> None:
    address, _ = start_env_server("--env", env_id)
    checked = conformance(address)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "8 passed, 0 failed" in checked.stdout


def test_the_conformance_check_fails_a_server_that_breaks_the_protocol(start_env_server) -> None:
    address, _ = start_env_server("--env", "CartPole-v1", "--fault", "wrong_shape")
    checked = conformance(address)
    assert checked.returncode != 0
    assert "FAIL  stepping" in checked.stdout, checked.stdout
    assert "does not follow the env-server protocol" in checked.stderr
