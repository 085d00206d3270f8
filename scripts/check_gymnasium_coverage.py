#!/usr/bin/env python3
"""Checks the certified /predict interval against the real Gymnasium, as a user would.

For each (env, algorithm): trains a job on a running `cp-ppo serve` (it certifies its final
checkpoint before it succeeds), then plays EPISODES episodes of the real Gymnasium env with
actions sampled from the `distribution` that /predict returns (Gaussian samples clipped to the
action bounds), draws one state per episode uniformly among its steps inside the time limit,
continues the episode past the limit until it terminates or gamma^k < 1e-4, and asks whether
the state's discounted return-to-go lies in the interval /predict gave for it.

Passes when every coverage is within three binomial standard errors of 1 - alpha. Seeds and
alphas are drawn at random unless given, and printed, so a run can be repeated.

    scripts/check_gymnasium_coverage.py --server http://127.0.0.1:8080 [--json]

Needs gymnasium and numpy (pip install gymnasium numpy); talks HTTP with the standard library.
"""

import argparse
import json
import math
import os
import sys
import time
import urllib.error
import urllib.request

import gymnasium as gym
import numpy as np

RETURN_TOLERANCE = 1e-4


def call(server, method, path, body=None, token=None):
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(server + path, data=data, method=method)
    request.add_header("Content-Type", "application/json")
    if token:
        request.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(request, timeout=120) as response:
            return json.loads(response.read())
    except urllib.error.HTTPError as e:
        raise SystemExit(f"{method} {path}: {e.code} {e.read().decode()}") from e


def train(args, env_id, algorithm, seed):
    body = {"env": env_id, "algorithm": algorithm, "seed": seed}
    if args.total_steps:
        body["total_steps"] = args.total_steps
    job = call(args.server, "POST", "/jobs", body, args.token)
    while job["status"] in ("queued", "running"):
        time.sleep(1.0)
        job = call(args.server, "GET", f"/jobs/{job['id']}", token=args.token)
    if job["status"] != "succeeded" or not job.get("certification"):
        raise SystemExit(f"job {job['id']} ended {job['status']}: {job.get('error')}")
    return job


def horizon(gamma):
    return int(math.floor(math.log(RETURN_TOLERANCE) / math.log(gamma))) + 1


def sample(distribution, space, rng):
    if "probabilities" in distribution:
        p = np.asarray(distribution["probabilities"], dtype=np.float64)
        return int(rng.choice(len(p), p=p / p.sum()))
    mean = np.asarray(distribution["mean"], dtype=np.float64)
    std = np.asarray(distribution["std"], dtype=np.float64)
    action = mean + std * rng.standard_normal(mean.shape)
    return np.clip(action, space.low, space.high).astype(np.float32)


def check(args, job, alpha, check_seed):
    env_id, gamma = job["env"], job["config"]["gamma"]
    k = horizon(gamma)
    rng = np.random.default_rng(check_seed)
    envs = [gym.make(env_id) for _ in range(args.episodes)]
    obs = [env.reset(seed=int(rng.integers(2**31)))[0] for env in envs]
    limit = envs[0].spec.max_episode_steps
    rewards = [[] for _ in envs]
    intervals = [[] for _ in envs]
    in_limit = [True] * len(envs)  # still playing the episode as training sees it
    drawn = [None] * len(envs)
    active = list(range(len(envs)))
    calibration = None
    while active:
        answer = call(
            args.server,
            "POST",
            "/predict",
            {"job_id": job["id"], "states": [obs[i].tolist() for i in active], "alpha": alpha},
            args.token,
        )
        calibration = answer["calibration"]
        still = []
        for i, prediction in zip(active, answer["predictions"]):
            if in_limit[i]:
                intervals[i].append((prediction["lower"], prediction["upper"]))
            action = sample(prediction["distribution"], envs[i].action_space, rng)
            obs[i], reward, terminated, _, _ = envs[i].step(action)
            rewards[i].append(float(reward))
            if in_limit[i] and (terminated or len(rewards[i]) >= limit):
                in_limit[i] = False
                drawn[i] = int(rng.integers(len(rewards[i])))
            # The time limit cut the episode, not the task: the return goes on past it.
            if not terminated and (in_limit[i] or len(rewards[i]) < drawn[i] + k):
                still.append(i)
        active = still
    covered = 0
    widths = []
    for i in range(len(envs)):
        t = drawn[i]
        g = 0.0
        for r in reversed(rewards[i][t : t + k]):
            g = r + gamma * g
        lower, upper = intervals[i][t]
        if lower is not None and lower <= g <= upper:
            covered += 1
        if lower is not None:
            widths.append(upper - lower)
    n = len(envs)
    coverage = covered / n
    se = math.sqrt(alpha * (1 - alpha) / n)
    return {
        "job": job["id"],
        "env": env_id,
        "algorithm": job["algorithm"],
        "train_seed": job["config"]["seed"],
        "check_seed": check_seed,
        "alpha": alpha,
        "kind": calibration["kind"],
        "q_hat": calibration["q_hat"],
        "episodes": n,
        "coverage": coverage,
        "target": 1 - alpha,
        "se": se,
        "z": (coverage - (1 - alpha)) / se,
        "median_width": float(np.median(widths)) if widths else None,
        "certified_test_coverage": calibration["test_coverage"],
        "passed": calibration["kind"] == "certified" and abs(coverage - (1 - alpha)) <= 3 * se,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server", default="http://127.0.0.1:8080")
    parser.add_argument("--token", default=os.environ.get("CP_PPO_API_TOKEN"))
    parser.add_argument("--envs", default="CartPole-v1,Acrobot-v1,Pendulum-v1")
    parser.add_argument("--algorithms", default="ppo,cp-ppo")
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--seed", type=int, help="seed of everything drawn here (default: random)")
    parser.add_argument("--alpha", type=float, help="one alpha for every job (default: random)")
    parser.add_argument("--total-steps", type=int, help="override the presets' training length")
    parser.add_argument("--json", action="store_true", help="one JSON line per check")
    args = parser.parse_args()
    seed = args.seed if args.seed is not None else int.from_bytes(os.urandom(4), "little")
    rng = np.random.default_rng(seed)
    print(f"check seed {seed}", file=sys.stderr)
    pairs = [(e, a) for e in args.envs.split(",") for a in args.algorithms.split(",")]
    jobs = [(env_id, algo, int(rng.integers(1000, 2**31))) for env_id, algo in pairs]
    failed = 0
    for env_id, algorithm, train_seed in jobs:
        alpha = args.alpha if args.alpha is not None else float(np.round(rng.uniform(0.05, 0.3), 3))
        job = train(args, env_id, algorithm, train_seed)
        result = check(args, job, alpha, int(rng.integers(2**31)))
        failed += not result["passed"]
        if args.json:
            print(json.dumps(result))
        else:
            print(
                f"{env_id} {algorithm} (train seed {train_seed}, alpha {alpha}): coverage "
                f"{result['coverage']:.3f} over {result['episodes']} episodes, target "
                f"{result['target']:.3f} +- 3 x {result['se']:.3f} (z = {result['z']:+.2f}), "
                f"{result['kind']} q-hat {result['q_hat']}, median width "
                f"{result['median_width']}: {'ok' if result['passed'] else 'FAILED'}"
            )
    print(f"{len(jobs) - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
