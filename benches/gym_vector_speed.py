"""Measure Gymnasium's own vector env speed: env steps per second of a `SyncVectorEnv`, in process.

The in-process reference for the env-server protocol's cost (benches/env_protocol_client.py steps
the same env through `python -m cp_ppo_client.env_server`): `gym.make_vec(env, n_envs,
vectorization_mode="sync")` with its default wrappers and autoreset, random actions sampled from
the vector action space (seeded with --seed) before the clock starts, the resets timed along
with the steps. Run it from the repository root with a venv that has Gymnasium:

    /var/tmp/cp-ppo-venv/bin/python benches/gym_vector_speed.py --env CartPole-v1 --n-envs 8 --seconds 10

It prints one JSON line: {"env": ..., "n_envs": ..., "env_steps_per_second": ...}, counting
n_envs env steps per vector step.
"""

import argparse
import json
import time

import gymnasium as gym

# Batches of actions sampled before the clock starts, used round robin.
ACTION_POOL = 10_000


def env_steps_per_second(env_id, n_envs, seconds, seed):
    envs = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="sync")
    envs.action_space.seed(seed)
    actions = [envs.action_space.sample() for _ in range(ACTION_POOL)]
    steps = 0
    start = time.perf_counter()
    envs.reset(seed=seed)
    while True:
        for action in actions:
            envs.step(action)
            steps += 1
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                envs.close()
                return steps * n_envs / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rate = env_steps_per_second(args.env, args.n_envs, args.seconds, args.seed)
    print(
        json.dumps(
            {"env": args.env, "n_envs": args.n_envs, "env_steps_per_second": rate}
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
