"""Small custom envs that tests/test_env_server.py serves with `--make env_server_envs:...`."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces


class DictObsEnv(gymnasium.Env):
    """A Dict observation space: the protocol's Unsupported tag."""

    def __init__(self) -> None:
        self.observation_space = spaces.Dict(
            {"position": spaces.Box(-1.0, 1.0, (2,), np.float32), "count": spaces.Discrete(3)}
        )
        self.action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


def make_dict_env() -> gymnasium.Env:
    return DictObsEnv()


class FlakyEnv(gymnasium.Env):
    """float64 Box(3) observations and float32 Box(2) actions in [-1, 1], with transitions,
    terminations (probability terminate_p) and truncations by the env itself (truncate_p)
    drawn from its own np_random, so seeds matter. Its step raises for an action beyond
    +-100, its reset for the seed fail_seed."""

    def __init__(self, fail_seed: int = 13, terminate_p: float = 0.05, truncate_p: float = 0.03):
        self.observation_space = spaces.Box(-np.inf, np.inf, (3,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.fail_seed = fail_seed
        self.terminate_p = terminate_p
        self.truncate_p = truncate_p
        self.state = np.zeros(3)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None and seed == self.fail_seed:
            raise ValueError(f"cannot reset with seed {seed}")
        self.state = self.np_random.normal(size=3)
        return self.state.copy(), {}

    def step(self, action):
        action = np.asarray(action, dtype=np.float32)
        if action.shape != (2,):
            raise ValueError(f"an action of shape {action.shape}")
        if np.abs(action).max() > 100:
            raise RuntimeError(f"action out of range: {action.tolist()}")
        push = np.array([action[0], action[1], action[0] * action[1]], dtype=np.float64)
        self.state = 0.9 * self.state + push + 0.1 * self.np_random.normal(size=3)
        reward = float(self.state.sum())
        terminated = bool(self.np_random.random() < self.terminate_p)
        truncated = bool(self.np_random.random() < self.truncate_p)
        return self.state.copy(), reward, terminated, truncated, {}


def make_flaky_env(limit: int | None = None, **kwargs) -> gymnasium.Env:
    """A FlakyEnv, inside a TimeLimit of `limit` steps when given (the server strips it and
    reports the limit)."""
    env: gymnasium.Env = FlakyEnv(**kwargs)
    if limit is not None:
        env = gymnasium.wrappers.TimeLimit(env, limit)
    return env


class ShiftedEnv(gymnasium.Env):
    """Discrete spaces that do not start at 0: observations 10..14, actions -1, 0, 1 (the
    reward is the action the env received). It terminates at 14."""

    def __init__(self) -> None:
        self.observation_space = spaces.Discrete(5, start=10)
        self.action_space = spaces.Discrete(3, start=-1)
        self.position = 12

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.position = int(self.np_random.integers(10, 14))
        return self.position, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        self.position = min(max(self.position + int(action), 10), 14)
        return self.position, float(action), self.position == 14, False, {}


def make_shifted_env() -> gymnasium.Env:
    return ShiftedEnv()
