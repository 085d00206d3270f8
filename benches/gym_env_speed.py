"""Measure Gymnasium's raw env speed: environment steps per second with no agent in the loop.

The reference for the env half of a training run's cost: one process, one `gym.make` env at a time
(with its default wrappers), actions sampled before the clock starts (from the action space seeded
with 0), and the resets at episode ends timed along with the steps. Run it from the repository root
with the venv of tests/fixtures/gen_box2d.py (Gymnasium with Box2D):

    /work/venv-gym/bin/python benches/gym_env_speed.py [steps]

`steps` (default 50000) is the number of steps per env. It prints one JSON line per env.
"""

import argparse
import json
import time

import gymnasium as gym

ENV_IDS = ["CartPole-v1", "Pendulum-v1", "Acrobot-v1", "LunarLander-v3", "BipedalWalker-v3"]
SEED = 0


def steps_per_second(env_id, steps):
    env = gym.make(env_id)
    env.action_space.seed(SEED)
    actions = [env.action_space.sample() for _ in range(steps)]
    start = time.perf_counter()
    env.reset(seed=SEED)
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("steps", type=int, nargs="?", default=50_000)
    args = parser.parse_args()
    for env_id in ENV_IDS:
        rate = steps_per_second(env_id, args.steps)
        print(json.dumps({"env": env_id, "steps_per_second": rate, "steps": args.steps}), flush=True)


if __name__ == "__main__":
    main()
