"""Train Stable-Baselines3 PPO on a Table 2 preset, evaluated as our trainer does; print one JSON line.

The SB3 half of benches/sb3_learning.sh: the learning-results cross-check of our PPO (the speed
comparison is benches/sb3_ppo.py, whose presets and model this script imports). The evaluation
follows paper section 5.1 as src/agent/trainer.rs and src/agent/eval.rs implement it:

- n_evaluations = 20, eval_interval = total_steps // 20. After each PPO update, if
  num_timesteps // eval_interval > evaluations_done, or num_timesteps >= total_steps, evaluate,
  then evaluations_done = num_timesteps // eval_interval. In SB3 "after an update" is the next
  rollout's on_rollout_start, and after the last update on_training_end.
- An evaluation plays 10 episodes on its own gymnasium.make(env_id) (default TimeLimit), episode
  i reset with seed = 1_000_000 + seed * 2**20 + i (its own block per seed, EvalSeeds::Disjoint), actions model.predict(obs, deterministic=True) (which
  clips Box actions to the bounds); it records the mean and population std of the undiscounted
  returns.

With --out and --curves-dir the run is also appended to a runs file (without its curve, compact
JSON as our runs.jsonl) after its curve is written to <curves-dir>/<id>.jsonl.
"""

import argparse
import json
import os
import sys
import time

# Started before the heavy imports so `wall_seconds` covers the whole run, as sb3_ppo.py does.
START = time.perf_counter()

import gymnasium
import numpy
import stable_baselines3
import torch
from stable_baselines3.common.callbacks import BaseCallback
from threadpoolctl import threadpool_limits

from sb3_ppo import PRESETS, make_model

# Table 2's training lengths (TrainConfig::preset's total_steps); SB3, like our trainer, runs
# whole rollouts while num_timesteps < total_steps, so CartPole ends at 200704, Pendulum at 102400.
TOTAL_STEPS = {"CartPole-v1": 200_000, "Pendulum-v1": 100_000, "Acrobot-v1": 200_000}

N_EVALUATIONS = 20
EVAL_EPISODES = 10
# EvalSeeds::Disjoint (src/agent/config.rs): seed s evaluates on its own block of env seeds.
EVAL_SEED_OFFSET = 1_000_000
EVAL_SEED_BLOCK = 2**20


def evaluate(model, env, seed):
    """Our EvalProtocol: EVAL_EPISODES deterministic episodes, episode i on seed's block + i."""
    discrete = isinstance(env.action_space, gymnasium.spaces.Discrete)
    returns = []
    for episode in range(EVAL_EPISODES):
        obs, _ = env.reset(seed=EVAL_SEED_OFFSET + seed * EVAL_SEED_BLOCK + episode)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(int(action) if discrete else action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    # numpy's std is the population std (ddof = 0), as our Evaluation::reward_std.
    return float(numpy.mean(returns)), float(numpy.std(returns))


class TrainerSchedule(BaseCallback):
    """Evaluates when our trainer would: after an update that crossed an eval_interval boundary,
    and after the last update."""

    def __init__(self, env_id, seed, total_steps):
        super().__init__()
        self.eval_env = gymnasium.make(env_id)
        self.seed = seed
        self.total_steps = total_steps
        self.eval_interval = max(total_steps // N_EVALUATIONS, 1)
        self.evaluations_done = 0
        self.curve = []
        self.eval_seconds = 0.0

    def _maybe_evaluate(self):
        steps = self.num_timesteps
        if steps // self.eval_interval > self.evaluations_done or steps >= self.total_steps:
            t0 = time.perf_counter()
            mean, std = evaluate(self.model, self.eval_env, self.seed)
            self.eval_seconds += time.perf_counter() - t0
            self.curve.append({"step": steps, "eval_reward_mean": mean, "eval_reward_std": std})
            self.evaluations_done = steps // self.eval_interval

    def _on_rollout_start(self):
        # The first rollout starts at step 0, before any update: never due there.
        if self.num_timesteps > 0:
            self._maybe_evaluate()

    def _on_step(self):
        return True

    def _on_training_end(self):
        self._maybe_evaluate()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, choices=sorted(TOTAL_STEPS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--total-steps", type=int, help="default: the env's Table 2 length")
    parser.add_argument("--out", help="append the run (without its curve) to this JSONL file")
    parser.add_argument("--curves-dir", help="write the curve to <dir>/<id>.jsonl (with --out)")
    args = parser.parse_args()
    assert set(TOTAL_STEPS) <= set(PRESETS)
    total_steps = args.total_steps or TOTAL_STEPS[args.env]

    # One thread for torch and for numpy's BLAS, as sb3_ppo.py.
    torch.set_num_threads(1)
    threadpool_limits(1)

    model = make_model(args.env, args.seed)
    schedule = TrainerSchedule(args.env, args.seed, total_steps)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total_steps, callback=schedule)
    learn_seconds = time.perf_counter() - t0
    curve = schedule.curve
    # on_training_end sees the last update, so the last point is at the final step count.
    assert curve and curve[-1]["step"] == model.num_timesteps, "no evaluation after the last update"

    run_id = f"{args.env}.sb3-ppo.s{args.seed}"
    last3 = [p["eval_reward_mean"] for p in curve[-3:]]
    run = {
        "id": run_id,
        "variant": "sb3-ppo",
        "env": args.env,
        "seed": args.seed,
        # What SB3 ran (whole rollouts past the requested length), as our runs' total_steps.
        "total_steps": model.num_timesteps,
        "final_reward": curve[-1]["eval_reward_mean"],
        "final_reward_std": curve[-1]["eval_reward_std"],
        "final_reward_last3": sum(last3) / len(last3),
        "evaluations": len(curve),
        # Training env steps per second of training wall time (evaluation excluded), as ours.
        "steps_per_second": model.num_timesteps / (learn_seconds - schedule.eval_seconds),
        "eval_seconds": schedule.eval_seconds,
        "wall_seconds": time.perf_counter() - START,
        "sb3_version": stable_baselines3.__version__,
        "torch_version": torch.__version__,
        "gymnasium_version": gymnasium.__version__,
        "numpy_version": numpy.__version__,
        "curve": curve,
    }
    if args.out:
        if args.curves_dir:
            os.makedirs(args.curves_dir, exist_ok=True)
            with open(os.path.join(args.curves_dir, f"{run_id}.jsonl"), "w") as f:
                f.writelines(json.dumps(p, separators=(",", ":")) + "\n" for p in curve)
            line = {k: v for k, v in run.items() if k != "curve"}
        else:
            line = run
        # Last, in one write: a run listed in the runs file is complete, curve included.
        with open(args.out, "a") as f:
            f.write(json.dumps(line, separators=(",", ":")) + "\n")
    json.dump(run, sys.stdout)
    print()


if __name__ == "__main__":
    main()
