#!/usr/bin/env python3
"""The remote-env round's evidence: CP-PPO on envs served over the env-server protocol.

Against a running `cp-ppo serve` (at least two workers make it quicker), this script starts one
env server per env (`python -m cp_ppo_client.env_server --env ID --port 0`, with this script's
Python), registers each with POST /envs as `remote-<ID>` and trains certified CP-PPO jobs:

a. InvertedPendulum-v5 (MuJoCo, continuous actions) and FrozenLake-v1 (Discrete observations
   and actions, slippery as Gymnasium's default), each with the remote preset (Stable-Baselines3's
   PPO defaults: 8 envs x 256 steps, 200000 steps) and seeds 1..--seeds-a. Per run: the learning
   curve (mean eval reward vs steps), the final reward, the certified test coverage at alpha 0.1
   with its 95% Clopper-Pearson interval; for the first seed of each env the coverage of the
   certified interval on the real env made here (gymnasium.make), measured with
   scripts/check_gymnasium_coverage.py's check() (--check-episodes episodes, alpha 0.1).
b. CartPole-v1 served by the env server against the built-in CartPole-v1, seeds 1..--seeds-b,
   both posted with every field of the built-in CartPole preset of GET /envs (the paper's
   Table 2) but env: the final reward, the mean of the last three evaluations, the mean over all
   evaluations (learning speed) and the certified test coverage, paired by seed: the mean
   difference (remote - built-in) with its 95% t interval and the paired t-test's p-value.
   The two are not bit-identical (Gymnasium's CartPole draws its initial states with numpy, the
   built-in one with ChaCha), so the comparison is statistical. The first remote seed's interval
   is checked on the real env too.

Writes to --out (default results/remote_envs/): runs/<env>.<served>.s<seed>.json per job (its
config, result, certification, learning curve, real-env check), summary.json, summary.md and
learning_curves_*.png (needs matplotlib; without it the figures are skipped).

Deterministic given --seed (the train seeds are seed, seed + 1, ...; the check seeds derive from
it): two runs gave the same numbers, all but wall times and job and calibration ids. Run it with
the repository's Python venv, e.g. (about 25 minutes on 2 cores with the defaults; InvertedPendulum's
certifications, 2.1M env steps each through the protocol, take most of it)

    cp-ppo serve --addr 127.0.0.1:8080 --database sqlite:///tmp/remote.db --workers 2 &
    /var/tmp/cp-ppo-venv/bin/python scripts/remote_env_results.py --server http://127.0.0.1:8080

`--summarize-only` rewrites summary.json, summary.md and the figures from --out's runs/*.json,
without a server.

Needs gymnasium (with mujoco for InvertedPendulum) and numpy; no scipy (the t and beta
distributions are computed here).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time
from argparse import Namespace
from datetime import UTC, datetime
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_gymnasium_coverage as cov

REPO = Path(__file__).resolve().parents[1]
ALPHA = 0.1
PART_A_ENVS = ("InvertedPendulum-v5", "FrozenLake-v1")
PART_B_ENV = "CartPole-v1"
# Index of each checked env in the check seeds' derivation (stable across --seeds-*).
CHECK_STREAM = {"InvertedPendulum-v5": 1, "FrozenLake-v1": 2, "CartPole-v1": 3}


def log(message):
    stamp = datetime.now(UTC).strftime("%H:%M:%S")
    print(f"[{stamp}] {message}", file=sys.stderr, flush=True)


# ---- distributions (no scipy) ----


def betainc(a, b, x):
    """The regularized incomplete beta function I_x(a, b) (Lentz's continued fraction)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):
        return 1.0 - betainc(b, a, 1.0 - x)
    log_front = (
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    )
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 10_000):
        for numerator in (
            m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)),
        ):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + numerator / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return math.exp(log_front) * h / a


def _bisect(f, target, lo, hi, iterations=200):
    """x in [lo, hi] with f(x) = target, f increasing."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if f(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def beta_quantile(p, a, b):
    return _bisect(lambda x: betainc(a, b, x), p, 0.0, 1.0)


def clopper_pearson(k, n, level=0.05):
    """The exact 1 - level interval of a binomial proportion k / n."""
    low = 0.0 if k == 0 else beta_quantile(level / 2, k, n - k + 1)
    high = 1.0 if k == n else beta_quantile(1 - level / 2, k + 1, n - k)
    return low, high


def t_cdf(t, df):
    tail = 0.5 * betainc(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p, df):
    return _bisect(lambda t: t_cdf(t, df), p, -1e6, 1e6)


def paired(remote, native):
    """remote - native by seed: mean, sd, 95% t interval and the two-sided p-value of the
    paired t-test."""
    d = np.asarray(remote, dtype=np.float64) - np.asarray(native, dtype=np.float64)
    n = len(d)
    mean = float(d.mean())
    sd = float(d.std(ddof=1)) if n > 1 else float("nan")
    se = sd / math.sqrt(n) if n > 1 else float("nan")
    q = t_quantile(0.975, n - 1) if n > 1 else float("nan")
    if n > 1 and se > 0:
        t = mean / se
        p = 2.0 * (1.0 - t_cdf(abs(t), n - 1))
    else:  # every difference equal: no spread to test against
        t = float("nan") if mean else 0.0
        p = float("nan") if mean else 1.0
    return {
        "n": n,
        "differences": d.tolist(),
        "mean_difference": mean,
        "sd": sd,
        "ci95": [mean - q * se, mean + q * se] if n > 1 and math.isfinite(se) else [mean, mean],
        "t": t,
        "df": n - 1,
        "p_value": p,
        "remote_mean": float(np.mean(remote)),
        "native_mean": float(np.mean(native)),
    }


def mean_sd(xs):
    xs = np.asarray(xs, dtype=np.float64)
    return float(xs.mean()), float(xs.std(ddof=1)) if len(xs) > 1 else 0.0


# Part b's paired measures: key -> label.
PAIRED_MEASURES = {
    "final_reward": "final reward",
    "final_reward_last3": "mean of last 3 evals",
    "mean_eval_reward": "mean eval reward over all evals (learning speed)",
    "certified_test_coverage": "certified test coverage (alpha 0.1)",
}


def measure(run, key):
    if key == "certified_test_coverage":
        return run["certified"]["test_coverage"]
    return run[key]


# ---- the service ----


def metric_points(args, job_id):
    points, since = [], 0
    while True:
        page = cov.call(
            args.server,
            "GET",
            f"/jobs/{job_id}/metrics?since={since}&limit=10000",
            token=args.token,
        )
        points += page["points"]
        since = page["next_since"]
        if since is None:
            return points


def first_observation(env_id, options=None):
    """An observation as the agent sees it, to ask /predict for the certification."""
    env = gym.make(env_id, **(options or {}))
    obs = env.reset(seed=0)[0]
    encoded = cov.observation_encoder(env.observation_space)(obs)
    env.close()
    return encoded


def certified_at(args, job_id, state, alpha=ALPHA):
    """The certified calibration /predict serves at alpha (q-hat, test coverage, its 95%
    Clopper-Pearson interval)."""
    answer = cov.call(
        args.server,
        "POST",
        "/predict",
        {"job_id": job_id, "states": [state], "alpha": alpha},
        args.token,
    )
    return answer["calibration"]


def run_record(args, spec, job, state):
    points = metric_points(args, job["id"])
    curve = [
        {
            "step": p["step"],
            "eval_reward_mean": p["eval_reward_mean"],
            "eval_reward_std": p["eval_reward_std"],
        }
        for p in points
        if p.get("eval_reward_mean") is not None
    ]
    evals = [p["eval_reward_mean"] for p in curve]
    certification = job["certification"]
    return {
        "part": spec["part"],
        "env": spec["env"],
        "served": spec["served"],
        "registered_as": job["env"],
        "seed": spec["seed"],
        "job_id": job["id"],
        "config": job["config"],
        "result": job["result"],
        "final_reward": job["result"]["final_reward"],
        "final_reward_std": job["result"]["final_reward_std"],
        "final_reward_last3": float(np.mean(evals[-3:])) if evals else None,
        "mean_eval_reward": float(np.mean(evals)) if evals else None,
        "certified": certified_at(args, job["id"], state),
        "certification_record": certification,
        "episode_resume": job.get("episode_resume"),
        "attempts": job.get("attempts"),
        "train_seconds": job["result"].get("wall_seconds"),
        "certify_seconds": (certification.get("certification") or {}).get("seconds"),
        "started_at": job.get("started_at"),
        "finished_at": job.get("finished_at"),
        "curve": curve,
    }


def real_env_check(args, remote, job, check_seed, episodes):
    started = time.monotonic()
    check_args = Namespace(server=args.server, token=args.token, episodes=episodes)
    result = remote.check(check_args, job, ALPHA, check_seed)
    low, high = clopper_pearson(result["covered"], result["episodes"])
    result.update(coverage_ci95=[low, high], seconds=time.monotonic() - started)
    return result


# ---- figures and summary ----


def plot_curves(out, runs):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log("matplotlib is missing: no figures (pip install matplotlib)")
        return []
    written = []
    groups = {}
    for run in runs:
        groups.setdefault(run["env"], []).append(run)
    for env, env_runs in groups.items():
        fig, ax = plt.subplots(figsize=(7, 4.2))
        served = sorted({r["served"] for r in env_runs}, reverse=True)
        colors = {"remote": "tab:orange", "built-in": "tab:blue"}
        for kind in served:
            kind_runs = sorted(
                (r for r in env_runs if r["served"] == kind), key=lambda r: r["seed"]
            )
            for r in kind_runs:
                steps = [p["step"] for p in r["curve"]]
                rewards = [p["eval_reward_mean"] for p in r["curve"]]
                label = f"{kind} seed {r['seed']}" if len(served) == 1 else None
                ax.plot(
                    steps,
                    rewards,
                    lw=1.0,
                    alpha=0.45 if len(served) > 1 else 0.9,
                    color=colors[kind] if len(served) > 1 else None,
                    label=label,
                )
            if len(served) > 1:
                length = min(len(r["curve"]) for r in kind_runs)
                steps = [p["step"] for p in kind_runs[0]["curve"][:length]]
                mean = np.mean(
                    [[p["eval_reward_mean"] for p in r["curve"][:length]] for r in kind_runs],
                    axis=0,
                )
                ax.plot(
                    steps,
                    mean,
                    lw=2.4,
                    color=colors[kind],
                    label=f"{kind}: mean of {len(kind_runs)} seeds",
                )
        ax.set_xlabel("env steps")
        ax.set_ylabel("mean eval reward (10 episodes)")
        title = (
            "served by the env server vs built-in"
            if len(served) > 1
            else "served by the env server"
        )
        ax.set_title(f"{env}, CP-PPO: {title}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        name = f"learning_curves_{env}.png"
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)
    return written


def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.{digits}f}"


def certification_counts(runs):
    """The calibration + test episodes the jobs certified with, per env when they differ."""
    envs = {}
    for r in runs:
        config = r["config"]
        envs.setdefault((config["certify_episodes"], config["certify_test_episodes"]), set()).add(r["env"])
    counts = sorted(envs, reverse=True)
    phrase = "{} calibration + {} test episodes".format
    if len(counts) == 1:
        return phrase(*counts[0])
    return "; ".join(f"{phrase(*c)} on {', '.join(sorted(envs[c]))}" for c in counts)


def summary_markdown(meta, runs, checks, comparison, figures):
    lines = [
        "# CP-PPO on remote envs (the env-server protocol)",
        "",
        (
            f"Generated by `scripts/remote_env_results.py --seed {meta['seed']} --seeds-a {meta['seeds_a']} "
            f"--seeds-b {meta['seeds_b']} --check-episodes {meta['check_episodes']}` on {meta['date']} against "
            f"cp-ppo {meta['server_version']} (git {meta['git']}), {meta['workers_note']}; "
            f"gymnasium {gym.__version__}, numpy {np.__version__}, mujoco {meta['mujoco']}. "
            f"Wall time {meta['wall_seconds'] / 60:.1f} min. Every env below (but the built-in "
            "CartPole-v1) was stepped by `python -m cp_ppo_client.env_server` over TCP loopback; every "
            f"job certified its final checkpoint ({certification_counts(runs)}) before it succeeded."
        ),
        "",
        "## a. InvertedPendulum-v5 and FrozenLake-v1, the remote preset",
        "",
        (
            "CP-PPO, Stable-Baselines3's PPO defaults (8 envs x 256 steps, lr 3e-4, 10 epochs, batch "
            "64), 200000 steps. Final reward: the last evaluation's mean over 10 episodes (± their sd). "
            f"Certified: the test coverage at alpha {ALPHA} (target {1 - ALPHA:.2f}) on 500 held-out "
            "episodes with its 95% Clopper-Pearson interval."
        ),
        "",
        "| env | seed | job | final reward | mean of last 3 evals | certified test coverage [95% CI] | q-hat | train s | certify s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in runs:
        if r["part"] != "a":
            continue
        c = r["certified"]
        lines.append(
            f"| {r['env']} | {r['seed']} | {r['job_id']} | {fmt(r['final_reward'], 2)} ± {fmt(r['final_reward_std'], 2)} "
            f"| {fmt(r['final_reward_last3'], 2)} | {fmt(c['test_coverage'])} [{fmt(c['test_coverage_low'])}, "
            f"{fmt(c['test_coverage_high'])}] | {fmt(c['q_hat'])} | {fmt(r['train_seconds'], 1)} | {fmt(r['certify_seconds'], 1)} |"
        )
    lines += [
        "",
        "Across seeds (mean ± sd):",
        "",
        "| env | seeds | final reward | certified test coverage | runs whose CI lies above 0.90 | below 0.90 |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    tied, above_of = [], {}
    for env in PART_A_ENVS:
        env_runs = [r for r in runs if r["part"] == "a" and r["env"] == env]
        if not env_runs:
            continue
        fr = mean_sd([r["final_reward"] for r in env_runs])
        tc = mean_sd([r["certified"]["test_coverage"] for r in env_runs])
        above = sum(r["certified"]["test_coverage_low"] > 1 - ALPHA for r in env_runs)
        below = sum(r["certified"]["test_coverage_high"] < 1 - ALPHA for r in env_runs)
        if above > len(env_runs) / 4:
            tied.append(env)
            above_of[env] = above
        lines.append(
            f"| {env} | {len(env_runs)} | {fr[0]:.2f} ± {fr[1]:.2f} | {tc[0]:.3f} ± {tc[1]:.3f} | {above} | {below} |"
        )
    for env in tied:
        lines += [
            "",
            (
                f"{env}'s certified coverage lies above 1 - alpha for most seeds (the CI of {above_of[env]} "
                f"of {len([r for r in runs if r['part'] == 'a' and r['env'] == env])} runs above 0.90), beyond the "
                "1 - alpha + 1/(n + 1) bound. Its scores have atoms (few states, so few values of V(s) and "
                "sigma(s); returns exactly 0 or gamma^m), so the k-th smallest calibration score is tied "
                "with many others and every tied test state is covered: P(G in interval) >= 1 - alpha "
                "holds, the upper bound, which assumes no ties, does not. Where q-hat sits on an atom it "
                "stays the same over a range of alpha (the certification at several alphas, "
                "`GET /jobs/{id}/calibrations?alpha=A`, shows it)."
            ),
        ]
    lines += [
        "",
        "## The certified interval on the real env",
        "",
        (
            f"`scripts/check_gymnasium_coverage.py`'s `check()`: episodes of `gymnasium.make(ID)` in this "
            f"process, actions sampled from /predict's distribution, one uniformly drawn state per "
            f"episode within the time limit, its return-to-go continued past the limit until "
            f"termination or gamma^k < 1e-4; alpha {ALPHA}. Passes when the coverage is within 3 "
            'binomial standard errors of 0.90. "Counting ties" also counts a return within 1e-6 of '
            "the interval's width of an endpoint as covered: where returns have atoms (FrozenLake's "
            "G = 0) and q-hat sits on one, float32 rounding of V(s), which differs in its last bits "
            "with /predict's batch size, can move an endpoint across a whole atom."
        ),
        "",
        "| env | served as | seed | job | episodes | coverage [95% Clopper-Pearson] | z | coverage counting ties | median width | certified test coverage | check seed | passed |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in checks:
        lo, hi = c["coverage_ci95"]
        lines.append(
            f"| {c['env']} | {c['served_as']} | {c['train_seed']} | {c['job']} | {c['episodes']} | {c['coverage']:.3f} "
            f"[{lo:.3f}, {hi:.3f}] | {c['z']:+.2f} | {fmt(c['coverage_loose'])} | {fmt(c['median_width'])} | {fmt(c['certified_test_coverage'])} "
            f"| {c['check_seed']} | {'yes' if c['passed'] else 'NO'} |"
        )
    lines += [
        "",
        "## b. CartPole-v1: the env server against the built-in env",
        "",
        (
            "CP-PPO with the built-in CartPole-v1 preset (Table 2: 1 env x 2048 steps, lr 2.5e-4, 4 "
            "epochs, 200000 steps) for both; the remote job was posted with every preset field but "
            f"env (configs equal but env: {'yes' if comparison['configs_equal'] else 'NO'})."
        ),
        "",
        "| seed | built-in final | remote final | built-in last 3 | remote last 3 | built-in mean of evals | remote mean of evals | built-in certified coverage | remote certified coverage | built-in s | remote s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for seed, native, remote in comparison["pairs"]:
        lines.append(
            f"| {seed} | {fmt(native['final_reward'], 1)} | {fmt(remote['final_reward'], 1)} | "
            f"{fmt(native['final_reward_last3'], 1)} | {fmt(remote['final_reward_last3'], 1)} | "
            f"{fmt(native['mean_eval_reward'], 1)} | {fmt(remote['mean_eval_reward'], 1)} | "
            f"{fmt(native['certified']['test_coverage'])} | {fmt(remote['certified']['test_coverage'])} | "
            f"{fmt((native['train_seconds'] or 0) + (native['certify_seconds'] or 0), 1)} | "
            f"{fmt((remote['train_seconds'] or 0) + (remote['certify_seconds'] or 0), 1)} |"
        )
    lines += [
        "",
        "Paired by seed, remote - built-in (95% t interval, two-sided paired t-test):",
        "",
        "| measure | built-in mean | remote mean | mean difference | 95% CI | t | df | p |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key, label in PAIRED_MEASURES.items():
        s = comparison[key]
        d = 3 if key == "certified_test_coverage" else 2
        lines.append(
            f"| {label} | {s['native_mean']:.{d}f} | {s['remote_mean']:.{d}f} | {s['mean_difference']:+.{d}f} | "
            f"[{s['ci95'][0]:+.{d}f}, {s['ci95'][1]:+.{d}f}] | {fmt(s['t'], 2)} | {s['df']} | {fmt(s['p_value'])} |"
        )
    lines += [
        "",
        (
            "Train and certify seconds are wall times with two workers sharing two cores (and the "
            "real-env checks running beside them), so they measure the protocol's cost only roughly."
        ),
        "",
        "## Figures",
        "",
    ]
    lines += [f"- `{name}`" for name in figures] or ["- (none: matplotlib was missing)"]
    return "\n".join(lines) + "\n"


def git_describe():
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=REPO,
            check=False,
            capture_output=True,
            text=True,
        ).stdout.strip()
        return head + ("+uncommitted changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server", default="http://127.0.0.1:8080")
    parser.add_argument("--token", default=os.environ.get("CP_PPO_API_TOKEN"))
    parser.add_argument("--out", default=str(REPO / "results" / "remote_envs"))
    parser.add_argument("--seed", type=int, default=1, help="the first train seed (default 1)")
    parser.add_argument("--seeds-a", type=int, default=10, help="seeds per env in part a (10)")
    parser.add_argument("--seeds-b", type=int, default=5, help="CartPole seed pairs in part b (5)")
    parser.add_argument(
        "--check-episodes", type=int, default=1000, help="real-env check episodes (1000)"
    )
    parser.add_argument("--total-steps", type=int, default=200_000, help="part a's training length")
    parser.add_argument(
        "--workers-note", default="2 workers", help="how the server runs, for summary.md"
    )
    parser.add_argument(
        "--summarize-only",
        action="store_true",
        help="rewrite the summary and figures from --out's runs/*.json, without a server",
    )
    args = parser.parse_args()
    if args.summarize_only:
        summarize_only(Path(args.out))
    started = time.monotonic()
    cov._exit_on_sigterm()
    out = Path(args.out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    for stale in (out / "runs").glob("*.json"):
        stale.unlink()
    health = cov.call(args.server, "GET", "/health", token=args.token)
    envs = {e["id"]: e for e in cov.call(args.server, "GET", "/envs", token=args.token)}
    native_preset = dict(envs[PART_B_ENV]["preset"])
    remotes = {}
    for env_id in PART_A_ENVS + (PART_B_ENV,):
        remotes[env_id] = cov.RemoteEnv(args, env_id)
        log(f"serving {env_id} at {remotes[env_id].server.address} as {remotes[env_id].name}")

    # Every job is queued at once (the longest first), so that the workers never idle.
    specs = []
    for i in range(args.seeds_a):
        for env_id in PART_A_ENVS:
            body = {
                "env": remotes[env_id].name,
                "algorithm": "cp-ppo",
                "seed": args.seed + i,
                "total_steps": args.total_steps,
            }
            specs.append(
                {
                    "part": "a",
                    "env": env_id,
                    "served": "remote",
                    "seed": args.seed + i,
                    "body": body,
                }
            )
    for i in range(args.seeds_b):
        for served in ("remote", "built-in"):
            body = dict(native_preset, seed=args.seed + i)
            body["env"] = remotes[PART_B_ENV].name if served == "remote" else PART_B_ENV
            specs.append(
                {
                    "part": "b",
                    "env": PART_B_ENV,
                    "served": served,
                    "seed": args.seed + i,
                    "body": body,
                }
            )
    specs.sort(key=lambda s: (s["env"] != "InvertedPendulum-v5", s["seed"], s["env"], s["served"]))
    submitted = []
    for spec in specs:
        job = cov.submit(args, spec["body"])
        submitted.append((spec, job))
    log(
        f"queued {len(submitted)} jobs ({args.seeds_a} seeds x {len(PART_A_ENVS)} envs, {args.seeds_b} CartPole pairs)"
    )

    states = {env_id: first_observation(env_id) for env_id in PART_A_ENVS + (PART_B_ENV,)}
    runs = []
    checked = set()
    for spec, job in submitted:
        job = cov.wait(args, job)
        run = run_record(args, spec, job, states[spec["env"]])
        log(
            f"job {job['id']} {spec['env']} {spec['served']} seed {spec['seed']}: final reward "
            f"{run['final_reward']}, certified coverage {run['certified']['test_coverage']} "
            f"(train {fmt(run['train_seconds'], 1)} s, certify {fmt(run['certify_seconds'], 1)} s)"
        )
        if spec["served"] == "remote" and spec["env"] not in checked:
            checked.add(spec["env"])
            check_seed = int(
                np.random.default_rng([args.seed, CHECK_STREAM[spec["env"]]]).integers(2**31)
            )
            log(
                f"checking job {job['id']} on the real {spec['env']}: {args.check_episodes} episodes"
            )
            result = real_env_check(
                args, remotes[spec["env"]], job, check_seed, args.check_episodes
            )
            run["real_env_check"] = result
            log(
                f"  coverage {result['coverage']:.3f} [{result['coverage_ci95'][0]:.3f}, "
                f"{result['coverage_ci95'][1]:.3f}] z {result['z']:+.2f} in {result['seconds']:.0f} s: "
                f"{'ok' if result['passed'] else 'FAILED'}"
            )
        runs.append(run)
        name = f"{spec['env']}.{spec['served']}.s{spec['seed']}.json"
        (out / "runs" / name).write_text(json.dumps(run, indent=1) + "\n")

    try:
        from importlib import metadata

        mujoco_version = metadata.version("mujoco")
    except Exception:  # noqa: BLE001
        mujoco_version = "-"
    meta = {
        "seed": args.seed,
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "server_version": health.get("version"),
        "git": git_describe(),
        "workers_note": args.workers_note,
        "mujoco": mujoco_version,
        "wall_seconds": time.monotonic() - started,
        "seeds_a": args.seeds_a,
        "seeds_b": args.seeds_b,
        "check_episodes": args.check_episodes,
    }
    checks = write_summary(out, meta, runs)
    for remote in remotes.values():
        remote.stop()
    log(f"wrote {out} in {meta['wall_seconds'] / 60:.1f} min")
    sys.exit(1 if any(not c["passed"] for c in checks) else 0)


def write_summary(out, meta, runs):
    """summary.json, summary.md and the figures from the runs; returns the real-env checks."""
    order = {"InvertedPendulum-v5": 0, "FrozenLake-v1": 1, "CartPole-v1": 2}
    runs = sorted(runs, key=lambda r: (order[r["env"]], r["served"], r["seed"]))
    checks = [r["real_env_check"] for r in runs if r.get("real_env_check")]
    by = {(r["seed"], r["served"]): r for r in runs if r["part"] == "b"}
    pairs = [
        (s, by[(s, "built-in")], by[(s, "remote")])
        for s in sorted({r["seed"] for r in runs if r["part"] == "b"})
    ]
    strip = lambda c: {k: v for k, v in c.items() if k != "env"}
    comparison = {
        "configs_equal": all(strip(n["config"]) == strip(r["config"]) for _, n, r in pairs),
        "pairs": pairs,
    }
    for key in PAIRED_MEASURES:
        comparison[key] = paired(
            [measure(r, key) for _, _, r in pairs], [measure(n, key) for _, n, _ in pairs]
        )
    figures = plot_curves(out, runs)
    summary = {
        "meta": meta,
        "part_a": {
            env: {
                "seeds": [r["seed"] for r in runs if r["part"] == "a" and r["env"] == env],
                "final_reward": [
                    r["final_reward"] for r in runs if r["part"] == "a" and r["env"] == env
                ],
                "certified_test_coverage": [
                    r["certified"]["test_coverage"]
                    for r in runs
                    if r["part"] == "a" and r["env"] == env
                ],
                "certified_test_coverage_ci95": [
                    [r["certified"]["test_coverage_low"], r["certified"]["test_coverage_high"]]
                    for r in runs
                    if r["part"] == "a" and r["env"] == env
                ],
            }
            for env in PART_A_ENVS
        },
        "real_env_checks": checks,
        "part_b": {
            "configs_equal": comparison["configs_equal"],
            "seeds": [s for s, _, _ in pairs],
            "native_final_reward": [n["final_reward"] for _, n, _ in pairs],
            "remote_final_reward": [r["final_reward"] for _, _, r in pairs],
            "native_final_reward_last3": [n["final_reward_last3"] for _, n, _ in pairs],
            "remote_final_reward_last3": [r["final_reward_last3"] for _, _, r in pairs],
            **{key: comparison[key] for key in PAIRED_MEASURES},
        },
        "figures": figures,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "summary.md").write_text(summary_markdown(meta, runs, checks, comparison, figures))
    return checks


def summarize_only(out):
    """Rewrites summary.json, summary.md and the figures from runs/*.json (and the meta of the
    summary.json there): no server needed."""
    runs = [json.loads(p.read_text()) for p in sorted((out / "runs").glob("*.json"))]
    if not runs:
        raise SystemExit(f"no runs in {out / 'runs'}")
    meta = json.loads((out / "summary.json").read_text())["meta"]
    checks = write_summary(out, meta, runs)
    log(f"rewrote the summary of {len(runs)} runs in {out}")
    sys.exit(1 if any(not c["passed"] for c in checks) else 0)


if __name__ == "__main__":
    main()
