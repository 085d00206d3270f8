"""Measure an env server through the Python client of the env-server protocol: env steps per
second.

The counterpart of benches/gym_vector_speed.py (Gymnasium's `SyncVectorEnv` in process) over
the protocol (docs/ENV_PROTOCOL.md): one connection of --n-envs envs, reset with seeds seed,
seed + 1, ..., random actions sampled from the SPEC's action space (seeded with --seed) before
the clock starts, and every STEP with autoreset 1, or 2 for an env whose episode reached the
SPEC's max_episode_steps (the client's time limit, as the service applies it). Its number
includes the Python client's own cost; the Rust client's comes from the Rust side. Start a
server, then run it from the repository root:

    /var/tmp/cp-ppo-venv/bin/python -m cp_ppo_client.env_server --env CartPole-v1 --port 7000 &
    /var/tmp/cp-ppo-venv/bin/python benches/env_protocol_client.py --address 127.0.0.1:7000 --n-envs 8 --seconds 10

(with clients/python installed, or run from anywhere: it falls back to the working copy). It
prints one JSON line: {"env": ..., "n_envs": ..., "env_steps_per_second": ...}.
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

try:
    from cp_ppo_client import env_protocol
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "clients" / "python"))
    from cp_ppo_client import env_protocol

# Batches of actions sampled before the clock starts, used round robin.
ACTION_POOL = 10_000


def action_space_of(space):
    """The gymnasium space of a SPEC's action space, to sample from."""
    if isinstance(space, env_protocol.DiscreteSpace):
        return gym.spaces.Discrete(space.n)
    if isinstance(space, env_protocol.BoxSpace):
        shape = tuple(space.shape)
        return gym.spaces.Box(
            space.low.reshape(shape), space.high.reshape(shape), shape, np.float32
        )
    raise SystemExit(f"the env's action space is not supported: {space.description}")


def env_steps_per_second(address, n_envs, seconds, seed):
    client = env_protocol.Client().connect(address)
    spec = client.hello(n_envs)
    space = gym.vector.utils.batch_space(action_space_of(spec.action_space), n_envs)
    space.seed(seed)
    actions = [space.sample() for _ in range(ACTION_POOL)]
    limit = spec.max_episode_steps or None
    # starts[i]: the step count at env i's last reset; its episode has t - starts[i] steps
    # after step t. No env needs autoreset 2 before step `due`, so most steps send a plain 1.
    starts = np.zeros(n_envs, dtype=np.int64)
    due = limit if limit else math.inf
    t = 0
    start = time.perf_counter()
    client.reset_all(seed)
    while True:
        for action in actions:
            t += 1
            modes = 1 + (t - starts >= limit) if t >= due else 1
            stepped = client.step(action, modes)
            if len(stepped.final_obs):
                starts[stepped.flags >= env_protocol.FLAG_RESET] = t
                if limit:
                    due = int(starts.min()) + limit
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                client.close()
                return spec.env_name, t * n_envs / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--address", default="127.0.0.1:7000", help="the env server's HOST:PORT"
    )
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env, rate = env_steps_per_second(args.address, args.n_envs, args.seconds, args.seed)
    print(
        json.dumps({"env": env, "n_envs": args.n_envs, "env_steps_per_second": rate}),
        flush=True,
    )


if __name__ == "__main__":
    main()
