"""Train Stable-Baselines3 PPO with the paper's Table 2 preset and print one JSON line.

The reference half of benches/sb3_compare.sh: `steps_per_second` times `model.learn` alone (no
evaluation callback), so it is the same quantity as the `steps_per_second` of `cp-ppo train --json`.
"""

import argparse
import json
import time

# Started before the heavy imports so `wall_seconds` covers the whole run, as ours does.
START = time.perf_counter()

import gymnasium
import numpy
import stable_baselines3
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv
from threadpoolctl import threadpool_info, threadpool_limits

# Table 2 of the paper; the keys are SB3's argument names. n_steps is per env, as in SB3 and
# RL Baselines3 Zoo, whose configurations the paper follows.
PRESETS = {
    "CartPole-v1": dict(learning_rate=2.5e-4, gamma=0.99, gae_lambda=0.95, ent_coef=0.01,
                        n_epochs=4, batch_size=64, n_envs=1, n_steps=2048),
    "Pendulum-v1": dict(learning_rate=1e-3, gamma=0.9, gae_lambda=0.95, ent_coef=0.0,
                        n_epochs=10, batch_size=64, n_envs=4, n_steps=1024),
    "Acrobot-v1": dict(learning_rate=2.5e-4, gamma=0.99, gae_lambda=0.95, ent_coef=0.01,
                       n_epochs=4, batch_size=64, n_envs=1, n_steps=2048),
}


def make_model(env_id, seed):
    """SB3 PPO on `env_id`'s Table 2 preset, with the hyperparameters shared by every env (as
    TrainConfig::preset on our side); benches/sb3_learning.py builds its models here too."""
    preset = dict(PRESETS[env_id])
    n_envs = preset.pop("n_envs")
    env = make_vec_env(env_id, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv)
    return PPO(
        "MlpPolicy",
        env,
        clip_range=0.2,
        vf_coef=0.5,
        max_grad_norm=0.5,
        normalize_advantage=True,
        # Separate 64x64 actor and critic; Tanh is SB3's default, spelled out because we match it.
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=torch.nn.Tanh),
        seed=seed,
        device="cpu",
        verbose=0,
        **preset,
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, choices=sorted(PRESETS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--total-steps", type=int, default=50_000)
    args = parser.parse_args()

    # One thread for torch and for numpy's BLAS: the comparison is per core, like our binary.
    torch.set_num_threads(1)
    threadpool_limits(1)

    model = make_model(args.env, args.seed)

    t0 = time.perf_counter()
    model.learn(total_timesteps=args.total_steps)
    learn_seconds = time.perf_counter() - t0

    # SB3 finishes the last rollout, so it may run a little past total_steps: count what it ran.
    steps = model.num_timesteps
    print(json.dumps({
        "impl": "sb3",
        "env": args.env,
        "seed": args.seed,
        "steps": steps,
        "steps_per_second": steps / learn_seconds,
        "learn_seconds": learn_seconds,
        "wall_seconds": time.perf_counter() - START,
        "versions": {"sb3": stable_baselines3.__version__, "torch": torch.__version__,
                     "gymnasium": gymnasium.__version__, "numpy": numpy.__version__},
        # Shows which OpenBLAS kernel numpy runs, to confirm the OPENBLAS_* overrides were dropped.
        "blas": [{k: p.get(k) for k in ("internal_api", "architecture", "num_threads")}
                 for p in threadpool_info() if p.get("user_api") == "blas"],
    }))


if __name__ == "__main__":
    main()
