"""The env server (`python -m cp_ppo_client.env_server`) against docs/ENV_PROTOCOL.md, through
the protocol module's Client and raw frames, compared with Gymnasium in process.

It needs numpy and gymnasium, not the cp-ppo binary: the servers it starts are env servers (the
`start_server` fixture of conftest.py, which starts `cp-ppo serve`, is not used here, and
nothing in conftest.py is autouse). Run it alone with

    cd clients/python && /var/tmp/cp-ppo-venv/bin/pytest -q tests/test_env_server.py
"""

from __future__ import annotations

import os
import selectors
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import env_server_envs
import gymnasium as gym
import numpy as np
import pytest

from cp_ppo_client import env_protocol as P

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent

# Every server the tests use, by name: all start at once (in parallel) when the module starts.
SERVERS: dict[str, list[str]] = {
    "cartpole": ["--env", "CartPole-v1", "--max-envs", "16"],
    "cartpole_processes": ["--env", "CartPole-v1", "--processes", "2"],
    "pendulum": ["--env", "Pendulum-v1"],
    "frozenlake": [
        "--env",
        "FrozenLake-v1",
        "--env-option",
        "is_slippery=false",
        "--env-option",
        "map_name=4x4",
    ],
    "dict": ["--make", "env_server_envs:make_dict_env"],
    "flaky": ["--make", "env_server_envs:make_flaky_env", "--env-option", "limit=20"],
    "flaky_processes": [
        "--make",
        "env_server_envs:make_flaky_env",
        "--env-option",
        "limit=20",
        "--processes",
        "2",
    ],
    "shifted": ["--make", "env_server_envs:make_shifted_env"],
    "idle": ["--env", "CartPole-v1", "--idle-timeout", "0.3"],
    **{
        f"fault_{kind}": ["--env", "CartPole-v1", "--fault", kind]
        for kind in (
            "nan_obs",
            "inf_reward",
            "wrong_shape",
            "oversize",
            "bad_version",
            "stall",
            "die",
        )
    },
}


class Servers:
    def __init__(self, folder: Path):
        self.folder = folder
        self.processes: dict[str, subprocess.Popen[bytes]] = {}
        self.addresses: dict[str, str] = {}
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            [str(PACKAGE_ROOT), str(TESTS), *filter(None, [os.environ.get("PYTHONPATH")])]
        )
        for name, args in SERVERS.items():
            with open(folder / f"{name}.err", "wb") as err:
                self.processes[name] = subprocess.Popen(
                    [sys.executable, "-m", "cp_ppo_client.env_server", "--port", "0", *args],
                    stdout=subprocess.PIPE,
                    stderr=err,
                    cwd=PACKAGE_ROOT,
                    env=env,
                )

    def log(self, name: str) -> str:
        return (self.folder / f"{name}.err").read_text(errors="replace")

    def address(self, name: str) -> str:
        """HOST:PORT from the server's "env_server: serving ENV on HOST:PORT" line."""
        if name not in self.addresses:
            process = self.processes[name]
            assert process.stdout is not None
            with selectors.DefaultSelector() as selector:
                selector.register(process.stdout, selectors.EVENT_READ)
                if not selector.select(timeout=30):
                    raise RuntimeError(f"env server {name} did not start: {self.log(name)}")
            line = process.stdout.readline().decode()
            if not line.startswith("env_server: serving "):
                raise RuntimeError(f"env server {name} said {line!r}: {self.log(name)}")
            self.addresses[name] = line.split(" on ")[-1].strip()
        return self.addresses[name]

    def client(self, name: str, timeout: float | None = 10.0) -> P.Client:
        return P.Client(timeout=timeout).connect(self.address(name))

    def stop(self) -> dict[str, int | None]:
        codes = {}
        for name, process in self.processes.items():
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for name, process in self.processes.items():
            try:
                codes[name] = process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                codes[name] = None
        return codes


@pytest.fixture(scope="module")
def servers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Servers]:
    pool = Servers(tmp_path_factory.mktemp("env_servers"))
    yield pool
    codes = pool.stop()
    # SIGTERM is a clean shutdown (exit code 0) for every server the tests did not end.
    wrong = {name: code for name, code in codes.items() if code != {"fault_die": 1}.get(name, 0)}
    assert not wrong, f"exit codes {wrong}: " + "; ".join(pool.log(name) for name in wrong)


# ---- References: Gymnasium in process ----


def reference_env(env_id: str, **options) -> gym.Env:
    """gymnasium.make's env without its TimeLimit, as the server serves it."""
    return gym.make(env_id, **options).unwrapped


def flat(obs) -> np.ndarray:
    return np.asarray(obs, dtype=np.float32).reshape(-1)


def run_reference(
    make: Callable[[], gym.Env], seeds: list[int], actions: list, modes: list
) -> list:
    """What the server should answer: the OBS of a seeded RESET of every env, then one
    STEPPED per (actions, modes)."""
    envs = [make() for _ in seeds]
    results: list = [np.stack([flat(env.reset(seed=seed)[0]) for env, seed in zip(envs, seeds)])]
    space = envs[0].action_space
    for step_actions, step_modes in zip(actions, modes):
        obs, rewards, flags, finals = [], [], [], []
        for i, env in enumerate(envs):
            if isinstance(space, gym.spaces.Discrete):
                action = int(step_actions[i]) + int(space.start)
            else:
                action = np.asarray(step_actions[i], np.float32).reshape(space.shape)
                action = action.astype(space.dtype)
            o, r, terminated, truncated, _ = env.step(action)
            f = int(bool(terminated)) | (int(bool(truncated)) << 1)
            if step_modes[i] == 2 or (step_modes[i] == 1 and f):
                finals.append(flat(o))
                o, _ = env.reset()
                f |= 4
            obs.append(flat(o))
            rewards.append(float(r))
            flags.append(f)
        size = results[0].shape[1]
        results.append(
            P.Stepped(
                np.stack(obs),
                np.array(rewards),
                np.array(flags, dtype=np.uint8),
                np.stack(finals) if finals else np.zeros((0, size), np.float32),
            )
        )
    return results


def run_server(client: P.Client, seeds: list[int], actions: list, modes: list) -> list:
    spec = client.hello(len(seeds))
    assert spec.version == 1
    results: list = [client.reset(list(enumerate(seeds)))]
    for step_actions, step_modes in zip(actions, modes):
        results.append(client.step(step_actions, step_modes))
    client.close()
    return results


def assert_same(got: list, expected: list) -> None:
    assert len(got) == len(expected)
    np.testing.assert_array_equal(got[0], expected[0])
    for step, (a, b) in enumerate(zip(got[1:], expected[1:])):
        for field, x, y in zip(P.Stepped._fields, a, b):
            np.testing.assert_array_equal(x, y, err_msg=f"step {step}: {field}")


def scenario(
    n: int, steps: int, sample: Callable[[np.random.Generator], np.ndarray], p=(0.1, 0.8, 0.1)
) -> tuple[list, list]:
    rng = np.random.default_rng(12345)
    actions = [sample(rng) for _ in range(steps)]
    modes = [rng.choice(3, size=n, p=p).astype(np.uint8) for _ in range(steps)]
    return actions, modes


def discrete_actions(n: int, count: int) -> Callable[[np.random.Generator], np.ndarray]:
    return lambda rng: rng.integers(0, count, n)


def box_actions(n: int, size: int, bound: float) -> Callable[[np.random.Generator], np.ndarray]:
    return lambda rng: rng.uniform(-bound, bound, (n, size)).astype(np.float32)


# ---- SPEC ----


def test_spec_cartpole(servers: Servers) -> None:
    for num_envs in (8, 0):
        client = servers.client("cartpole")
        spec = client.hello(num_envs)
        client.close()
        assert spec.version == 1
        assert spec.env_name == "CartPole-v1"
        assert spec.env_version == f"gymnasium {gym.__version__}"
        assert spec.max_episode_steps == 500
        assert spec.frame_limit == P.DEFAULT_SERVER_FRAME_LIMIT
        space = gym.make("CartPole-v1").observation_space
        assert spec.observation_space == P.BoxSpace(
            "float32", (4,), space.low.astype(np.float64), space.high.astype(np.float64)
        )
        assert np.isinf(spec.observation_space.high[1])
        assert spec.action_space == P.DiscreteSpace(2)


def test_spec_pendulum(servers: Servers) -> None:
    client = servers.client("pendulum")
    spec = client.hello(0)
    client.close()
    assert spec.max_episode_steps == 200
    assert spec.action_space == P.BoxSpace("float32", (1,), np.array([-2.0]), np.array([2.0]))
    assert isinstance(spec.observation_space, P.BoxSpace)
    assert spec.observation_space.shape == (3,)


def test_spec_frozenlake(servers: Servers) -> None:
    client = servers.client("frozenlake")
    spec = client.hello(0)
    client.close()
    assert spec.env_name == "FrozenLake-v1"
    assert spec.max_episode_steps == 100
    assert spec.observation_space == P.DiscreteSpace(16)
    assert spec.action_space == P.DiscreteSpace(4)


def test_spec_of_make_env(servers: Servers) -> None:
    """--make: the function's name (the env has no spec id), the stripped TimeLimit's limit
    (20, from --env-option limit=20), float64 observations named as such."""
    client = servers.client("flaky")
    spec = client.hello(0)
    client.close()
    assert spec.env_name == "env_server_envs:make_flaky_env"
    assert spec.max_episode_steps == 20
    assert spec.observation_space.dtype == "float64"
    assert spec.action_space == P.BoxSpace("float32", (2,), -np.ones(2), np.ones(2))
    client = servers.client("shifted")
    assert client.hello(0).max_episode_steps == 0
    client.close()


def test_unsupported_space(servers: Servers) -> None:
    client = servers.client("dict")
    spec = client.hello(0)
    client.close()
    assert isinstance(spec.observation_space, P.UnsupportedSpace)
    assert spec.observation_space.description.startswith("Dict(")
    assert "position" in spec.observation_space.description
    assert spec.action_space == P.DiscreteSpace(2)
    # With envs too the SPEC comes, and the envs cannot be used: ERROR unsupported.
    client = servers.client("dict")
    assert isinstance(client.hello(2).observation_space, P.UnsupportedSpace)
    client.send_raw(P.encode_reset([(0, 1)]))
    kind, payload = client.read_frame()
    assert kind == P.ERROR and P.decode_error(payload)[0] == P.UNSUPPORTED
    assert client.read_frame() is None


def test_unsupported_space_descriptions() -> None:
    for space in (
        gym.spaces.Tuple((gym.spaces.Discrete(2), gym.spaces.Discrete(3))),
        gym.spaces.MultiDiscrete([2, 3]),
        gym.spaces.MultiBinary(4),
        gym.spaces.Text(5),
    ):
        wire, _ = P.space_from_gymnasium(space)
        assert wire == P.UnsupportedSpace(str(space))
        assert P.decode_space(P.encode_space(wire)) == wire
    wire, start = P.space_from_gymnasium(gym.spaces.Discrete(3, start=-1))
    assert (wire, start) == (P.DiscreteSpace(3), -1)
    box = gym.spaces.Box(0, 255, (2, 3), np.uint8)
    wire, _ = P.space_from_gymnasium(box)
    assert wire == P.BoxSpace("uint8", (2, 3), np.zeros(6), np.full(6, 255.0))
    assert P.decode_space(P.encode_space(wire)) == wire


# ---- RESET and STEP against Gymnasium ----


def test_seeded_reset_is_deterministic(servers: Servers) -> None:
    client = servers.client("cartpole")
    client.hello(8)
    first = client.reset([(i, 42) for i in range(8)])
    second = client.reset([(i, 42) for i in range(8)])
    np.testing.assert_array_equal(first, second)
    expected = flat(gym.make("CartPole-v1").reset(seed=42)[0])
    np.testing.assert_array_equal(first, np.tile(expected, (8, 1)))
    # In RESET's order; without a seed the env continues its own random stream.
    got = client.reset([(3, 7), (0, 1)])
    np.testing.assert_array_equal(got[0], flat(gym.make("CartPole-v1").reset(seed=7)[0]))
    reference = gym.make("CartPole-v1")
    expected = [flat(reference.reset(seed=5)[0]), flat(reference.reset()[0])]
    expected.append(flat(reference.reset()[0]))
    got = [client.reset([(5, 5)])[0], client.reset([(5, None)])[0], client.reset([(5, None)])[0]]
    np.testing.assert_array_equal(np.stack(got), np.stack(expected))
    client.close()


# Autoreset 0 steps a CartPole on after it terminated, as its reference does: Gymnasium warns.
@pytest.mark.filterwarnings("ignore:.*step\\(\\)' even though this environment")
def test_cartpole_matches_gymnasium(servers: Servers) -> None:
    """8 envs, 300 steps, autoreset 0, 1 and 2 mixed: observations, rewards, flags and final
    observations as Gymnasium's own envs give them."""
    seeds = list(range(8))
    actions, modes = scenario(8, 300, discrete_actions(8, 2))
    expected = run_reference(lambda: reference_env("CartPole-v1"), seeds, actions, modes)
    got = run_server(servers.client("cartpole"), seeds, actions, modes)
    assert_same(got, expected)
    flags = np.stack([r.flags for r in got[1:]])
    assert (flags & 1).any() and (flags & 4).any() and (flags == 4).any()
    assert sum(len(r.final_obs) for r in got[1:]) == np.count_nonzero(flags & 4)


def test_pendulum_has_no_time_limit(servers: Servers) -> None:
    """250 steps with autoreset 1: the server never truncates (Gymnasium's TimeLimit would at
    200), and the continuous actions act as in Gymnasium."""
    seeds = [10, 11, 12, 13]
    actions, modes = scenario(4, 250, box_actions(4, 1, 2.0), p=(0.0, 1.0, 0.0))
    expected = run_reference(lambda: reference_env("Pendulum-v1"), seeds, actions, modes)
    got = run_server(servers.client("pendulum"), seeds, actions, modes)
    assert_same(got, expected)
    assert not any(r.flags.any() for r in got[1:])


def test_frozenlake_discrete_observations(servers: Servers) -> None:
    """Discrete observations travel as one float32 index; --env-option values parse as JSON
    (is_slippery=false) or stay strings (map_name=4x4)."""
    seeds = [0, 1, 2, 3]
    actions, modes = scenario(4, 200, discrete_actions(4, 4), p=(0.0, 0.9, 0.1))
    expected = run_reference(
        lambda: reference_env("FrozenLake-v1", is_slippery=False, map_name="4x4"),
        seeds,
        actions,
        modes,
    )
    got = run_server(servers.client("frozenlake"), seeds, actions, modes)
    assert_same(got, expected)
    assert got[0].shape == (4, 1)


def test_make_env_matches_in_process(servers: Servers) -> None:
    """A --make env: float64 observations cast to float32, truncations by the env itself
    (bit 1), and its TimeLimit(20) stripped (episodes run past 20 steps)."""
    seeds = [3, 4, 5, 6]
    actions, modes = scenario(4, 300, box_actions(4, 2, 1.0), p=(0.05, 0.95, 0.0))
    expected = run_reference(env_server_envs.FlakyEnv, seeds, actions, modes)
    got = run_server(servers.client("flaky"), seeds, actions, modes)
    assert_same(got, expected)
    flags = np.stack([r.flags for r in got[1:]])
    assert (flags & 2).any()
    lengths = np.zeros(4, dtype=int)
    longest = 0
    for step_flags in flags:
        lengths += 1
        longest = max(longest, lengths.max())
        lengths[(step_flags & 4) != 0] = 0
    assert longest > 20


def test_processes_give_the_same_results(servers: Servers) -> None:
    for threaded, processes, sample, make in (
        ("cartpole", "cartpole_processes", discrete_actions(8, 2), None),
        ("flaky", "flaky_processes", box_actions(8, 2, 1.0), env_server_envs.FlakyEnv),
    ):
        seeds = list(range(100, 108))
        actions, modes = scenario(8, 200, sample)
        in_thread = run_server(servers.client(threaded), seeds, actions, modes)
        in_processes = run_server(servers.client(processes), seeds, actions, modes)
        assert_same(in_processes, in_thread)
        if make is not None:
            assert_same(in_processes, run_reference(make, seeds, actions, modes))


def test_processes_reset_order(servers: Servers) -> None:
    client = servers.client("cartpole_processes")
    client.hello(4)
    got = client.reset([(3, 1), (0, 2), (2, 3), (1, 4)])
    expected = [flat(gym.make("CartPole-v1").reset(seed=s)[0]) for s in (1, 2, 3, 4)]
    np.testing.assert_array_equal(got, np.stack(expected))
    client.close()


def test_discrete_start_is_mapped(servers: Servers) -> None:
    """Observations 10..14 travel as 0..4, wire actions 0..2 reach the env as -1..1 (its
    reward is the action it got)."""
    client = servers.client("shifted")
    spec = client.hello(2)
    assert spec.observation_space == P.DiscreteSpace(5)
    assert spec.action_space == P.DiscreteSpace(3)
    obs = client.reset([(0, 1), (1, 2)])
    reference = env_server_envs.ShiftedEnv()
    assert obs[0, 0] == reference.reset(seed=1)[0] - 10
    stepped = client.step([0, 2], 0)
    np.testing.assert_array_equal(stepped.rewards, [-1.0, 1.0])
    assert stepped.obs[0, 0] == max(obs[0, 0] - 1, 0)
    assert stepped.obs[1, 0] == min(obs[1, 0] + 1, 4)
    client.close()


@pytest.mark.filterwarnings("ignore:.*step\\(\\)' even though this environment")
def test_two_connections_are_independent(servers: Servers) -> None:
    a, b = servers.client("cartpole"), servers.client("cartpole")
    seeds_a, seeds_b = [1, 2, 3], [50, 51]
    actions_a, modes_a = scenario(3, 100, discrete_actions(3, 2))
    actions_b, modes_b = scenario(2, 100, discrete_actions(2, 2), p=(0.0, 0.5, 0.5))
    a.hello(3)
    b.hello(2)
    got_a = [a.reset(list(enumerate(seeds_a)))]
    got_b = [b.reset(list(enumerate(seeds_b)))]
    for step in range(100):
        got_a.append(a.step(actions_a[step], modes_a[step]))
        got_b.append(b.step(actions_b[step], modes_b[step]))
    a.close()
    b.close()
    make = lambda: reference_env("CartPole-v1")
    assert_same(got_a, run_reference(make, seeds_a, actions_a, modes_a))
    assert_same(got_b, run_reference(make, seeds_b, actions_b, modes_b))


# ---- Errors ----

H1 = P.encode_hello(1)
H2 = P.encode_hello(2)
CARTPOLE_ACTIONS = P.DiscreteSpace(2)
RESET2 = P.encode_reset([(0, 1), (1, 2)])

BAD_FRAMES: dict[str, list[bytes]] = {
    "wrong magic": [P.frame(P.HELLO, b"CPPOENW\x00" + struct.pack("<HI", 1, 1))],
    "RESET before HELLO": [RESET2],
    "STEP before HELLO": [P.encode_step(CARTPOLE_ACTIONS, 1, [0], 1)],
    "unknown kind before HELLO": [P.frame(0x42)],
    "unknown kind": [H1, P.frame(0x42)],
    "a server's kind from the client": [H1, P.frame(P.SPEC)],
    "HELLO cut short": [P.frame(P.HELLO, P.MAGIC + b"\x01")],
    "HELLO too long": [P.frame(P.HELLO, P.MAGIC + struct.pack("<HIB", 1, 1, 0))],
    "HELLO twice": [H1, H1],
    "length 0": [b"\x00\x00\x00\x00"],
    "oversize": [struct.pack("<IB", 1 << 31, P.STEP)],
    "just over the frame limit": [struct.pack("<IB", P.DEFAULT_SERVER_FRAME_LIMIT + 1, P.STEP)],
    "RESET of 0 envs": [H2, P.frame(P.RESET, struct.pack("<I", 0))],
    "RESET of more than num_envs": [H2, P.encode_reset([(0, 1), (1, 1), (0, 2)])],
    "RESET beyond num_envs": [H2, P.encode_reset([(2, None)])],
    "RESET of an env twice": [H2, P.encode_reset([(0, 1), (0, 2)])],
    "RESET cut short": [H2, P.frame(P.RESET, struct.pack("<IIBQ", 2, 0, 1, 5))],
    "RESET has_seed 2": [H2, P.frame(P.RESET, struct.pack("<IIBQ", 1, 0, 2, 5))],
    "RESET without envs": [P.encode_hello(0), P.encode_reset([(0, 1)])],
    "STEP before the first RESET": [H2, P.encode_step(CARTPOLE_ACTIONS, 2, [0, 1], 1)],
    "STEP before an env's first RESET": [
        H2,
        P.encode_reset([(1, 1)]),
        P.encode_step(CARTPOLE_ACTIONS, 2, [0, 1], 1),
    ],
    "STEP payload too short": [H2, RESET2, P.frame(P.STEP, bytes(17))],
    "STEP payload too long": [H2, RESET2, P.frame(P.STEP, bytes(19))],
    "STEP autoreset 3": [H2, RESET2, P.encode_step(CARTPOLE_ACTIONS, 2, [0, 1], [1, 3])],
    "STEP action beyond n": [H2, RESET2, P.encode_step(CARTPOLE_ACTIONS, 2, [0, 2], 1)],
    "STEP negative action": [H2, RESET2, P.encode_step(CARTPOLE_ACTIONS, 2, [-1, 0], 1)],
    "PING of 4 bytes": [H1, P.frame(P.PING, bytes(4))],
    "CLOSE with a payload": [H1, P.frame(P.CLOSE, b"x")],
}


def expect_error(client: P.Client, code: int) -> str:
    """Skips the replies before the ERROR; the ERROR has `code` and the server closes."""
    while True:
        got = client.read_frame()
        assert got is not None, "the server closed without an ERROR"
        kind, payload = got
        if kind == P.ERROR:
            break
        assert kind in (P.SPEC, P.OBS), f"kind 0x{kind:02x}"
    got_code, message = P.decode_error(payload)
    assert got_code == code, message
    assert client.read_frame() is None, "the server did not close after its ERROR"
    client.disconnect()
    return message


def assert_serving(servers: Servers, name: str) -> None:
    client = servers.client(name)
    client.hello(1)
    client.reset([(0, 0)])
    assert client.ping(12345) == 12345
    client.close()


@pytest.mark.parametrize("case", list(BAD_FRAMES))
def test_bad_frame(servers: Servers, case: str) -> None:
    client = servers.client("cartpole")
    client.send_raw(b"".join(BAD_FRAMES[case]))
    assert expect_error(client, P.BAD_FRAME)
    assert_serving(servers, "cartpole")


def test_wrong_version(servers: Servers) -> None:
    for version, extra in ((2, b""), (0, b""), (2, b"a field of a later version")):
        client = servers.client("cartpole")
        client.send_raw(P.frame(P.HELLO, P.MAGIC + struct.pack("<HI", version, 1) + extra))
        message = expect_error(client, P.VERSION)
        assert str(version) in message and "1" in message.split("speaks")[-1]
    assert_serving(servers, "cartpole")


def test_env_error(servers: Servers) -> None:
    for name in ("flaky", "flaky_processes"):
        # In step.
        client = servers.client(name)
        client.hello(2)
        client.reset([(0, 1), (1, 2)])
        client.step(np.zeros((2, 2)))
        client.send_raw(
            P.encode_step(P.BoxSpace("float32", (2,), None, None), 2, [0, 0, 1000, 0], 1)
        )
        message = expect_error(client, P.ENV_ERROR)
        assert "RuntimeError" in message and "action out of range" in message
        # In reset (the seed the env refuses).
        client = servers.client(name)
        client.hello(2)
        client.send_raw(P.encode_reset([(0, 1), (1, 13)]))
        message = expect_error(client, P.ENV_ERROR)
        assert message == "ValueError: cannot reset with seed 13"
        assert_serving(servers, name)


def test_num_envs_beyond_max_envs(servers: Servers) -> None:
    client = servers.client("cartpole")
    client.send_raw(P.encode_hello(17))
    assert "16" in expect_error(client, P.UNSUPPORTED)
    client = servers.client("cartpole")
    assert client.hello(16).action_space == P.DiscreteSpace(2)
    client.close()


def test_ping_pong_and_close(servers: Servers) -> None:
    # PING and CLOSE need no envs: they are in order before HELLO too.
    client = servers.client("cartpole")
    assert client.ping(3) == 3
    client.close()
    client = servers.client("cartpole")
    assert client.ping(4) == 4
    client.hello(2)
    for nonce in (0, 1, 2**64 - 1):
        assert client.ping(nonce) == nonce
    client.reset([(0, 1), (1, 2)])
    assert client.ping(7) == 7
    client.send_raw(P.encode_close())
    assert client.read_frame() == (P.CLOSED, b"")
    assert client.read_frame() is None
    client.disconnect()


def test_idle_timeout(servers: Servers) -> None:
    """--idle-timeout 0.3: a silent connection is closed, a busy one is not."""
    idle = servers.client("idle")
    idle.hello(1)
    before_hello = servers.client("idle")
    busy = servers.client("idle")
    busy.hello(1)
    busy.reset([(0, 0)])
    deadline = time.monotonic() + 0.8
    while time.monotonic() < deadline:
        busy.ping(1)
        time.sleep(0.05)
    assert idle.read_frame() is None
    assert before_hello.read_frame() is None
    busy.step([0])
    busy.close()
    assert_serving(servers, "idle")


def test_sigint_shuts_down_cleanly(servers: Servers) -> None:
    """SIGINT (here to the idle-timeout server, whose tests are done): exit code 0, and the open
    connections are closed."""
    client = servers.client("idle")
    client.hello(2)
    client.reset([(0, 1), (1, 2)])
    process = servers.processes["idle"]
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=10) == 0
    assert client.read_frame() is None


# ---- --fault ----


def faulty_first_step(servers: Servers, kind: str, timeout: float = 10.0) -> P.Client:
    client = servers.client(f"fault_{kind}", timeout=timeout)
    client.hello(2)
    client.reset([(0, 1), (1, 2)])
    return client


def test_fault_nan_obs_and_inf_reward(servers: Servers) -> None:
    client = faulty_first_step(servers, "nan_obs")
    stepped = client.step([0, 1])
    assert np.isnan(stepped.obs[0, 0]) and np.isfinite(stepped.obs.reshape(-1)[1:]).all()
    assert np.isfinite(client.step([0, 1]).obs).all()  # the first STEP only
    client.close()
    client = faulty_first_step(servers, "inf_reward")
    stepped = client.step([0, 1])
    assert stepped.rewards[0] == np.inf and stepped.rewards[1] == 1.0
    client.close()


def test_fault_wrong_shape(servers: Servers) -> None:
    client = faulty_first_step(servers, "wrong_shape")
    client.send_raw(P.encode_step(CARTPOLE_ACTIONS, 2, [0, 1], 0))
    kind, payload = client.read_frame()
    assert kind == P.STEPPED and len(payload) == 4 * 2 * 4 + 9 * 2 - 4
    with pytest.raises(P.ProtocolError, match="wrong shape"):
        P.decode_stepped(payload, 2, 4)
    client.disconnect()


def test_fault_oversize(servers: Servers) -> None:
    client = faulty_first_step(servers, "oversize")
    with pytest.raises(P.ProtocolError, match="oversize frame: 1073741824 bytes"):
        client.step([0, 1])
    client.disconnect()


def test_fault_bad_version(servers: Servers) -> None:
    client = servers.client("fault_bad_version")
    spec = client.hello(1)
    assert spec.version == 99 and spec.env_name == "CartPole-v1"
    client.close()


def test_fault_stall(servers: Servers) -> None:
    client = faulty_first_step(servers, "stall", timeout=0.5)
    with pytest.raises(TimeoutError):
        client.step([0, 1])
    client.disconnect()
    assert_serving(servers, "fault_stall")  # the server itself still answers


def test_fault_die(servers: Servers) -> None:
    client = faulty_first_step(servers, "die")
    with pytest.raises(ConnectionError):
        client.step([0, 1])
    assert servers.processes["fault_die"].wait(timeout=10) == 1


# ---- The codec ----


def test_codec_round_trips() -> None:
    spec = P.Spec(
        1,
        "Env-v0 ü",
        "1.2",
        1000,
        P.BoxSpace("float64", (2, 3), np.arange(6.0), np.full(6, np.inf)),
        P.DiscreteSpace(7),
        1 << 26,
    )
    frame = P.encode_spec(spec)
    assert struct.unpack_from("<IB", frame) == (len(frame) - 4, P.SPEC)
    assert P.decode_spec(frame[5:]) == spec
    assert P.decode_hello(P.encode_hello(9)[5:]) == (1, 9)
    assert P.decode_reset(P.encode_reset([(2, None), (0, 2**64 - 1)])[5:], 3) == [
        (2, None),
        (0, 2**64 - 1),
    ]
    actions, modes = P.decode_step(
        P.encode_step(spec.action_space, 3, [1, 2, 6], [0, 1, 2])[5:], spec.action_space, 3
    )
    assert actions.tolist() == [1, 2, 6] and modes == b"\x00\x01\x02"
    assert P.decode_ping(P.encode_ping(5)[5:]) == 5
    assert P.decode_pong(P.encode_pong(2**64 - 1)[5:]) == 2**64 - 1
    assert P.decode_error(P.encode_error(3, "x" * 70000)[5:]) == (3, "x" * 65535)
    stepped = P.decode_stepped(
        P.encode_stepped(np.ones((2, 3)), [0.5, -1.0], [4, 1], np.zeros((1, 3)))[5:], 2, 3
    )
    assert stepped.flags.tolist() == [4, 1] and stepped.final_obs.shape == (1, 3)
    with pytest.raises(P.ProtocolError):
        P.decode_spec(frame[5:-1])
