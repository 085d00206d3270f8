#!/usr/bin/env python3
"""Why a job's coverage against the real Gymnasium sits where it does: its scores on the real
env against its scores on ours, with thousands of episodes.

For each job spec (env, algorithm, train seed, alpha, check seed), on a running `cp-ppo serve`:
trains the job (the same spec gives the same job on the same machine), plays --episodes
episodes of the real Gymnasium env as `check_gymnasium_coverage.py` does, and certifies the
job's final checkpoint again with `cp-ppo calibrate` on our env: the job's own calibration
episodes (seeded like the run, so the same q-hat) and --test-episodes fresh test episodes.
Then it prints, per job, the coverage of the job's interval on both envs with their 95%
Clopper-Pearson intervals, the z of their difference, the coverage that the job's q-hat would
have over infinitely many episodes (estimated from our env's test episodes) beside the
target, and a two-sample Kolmogorov-Smirnov test of the real env's scores against ours: if the
env is faithful they are draws of one law.

    scripts/real_env_score_study.py --server URL --bin target/release/cp-ppo \\
        --job Acrobot-v1,ppo,1878697078,0.124,503146910 [--job ...] [--markdown FILE]

Needs gymnasium, numpy and scipy.
"""

import argparse
import json
import math
import subprocess
import sys
import tempfile
import urllib.request
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_gymnasium_coverage as gymcheck  # noqa: E402
from coverage_given_calibration import scores  # noqa: E402


def clopper_pearson(k, n, level=0.05):
    low = 0.0 if k == 0 else stats.beta.ppf(level / 2, k, n - k + 1)
    high = 1.0 if k == n else stats.beta.ppf(1 - level / 2, k + 1, n - k)
    return float(low), float(high)


def ours(args, job, workdir):
    """The job's final checkpoint certified again on our env: its own calibration episodes
    and --test-episodes test episodes; the test states' scores and the q-hat at the job's
    alpha."""
    checkpoints = gymcheck.call(args.server, "GET", f"/jobs/{job['id']}/checkpoints")
    last = max(c["n"] for c in checkpoints)
    path = Path(workdir) / f"job{job['id']}.cppo"
    url = f"{args.server}/jobs/{job['id']}/checkpoints/{last}"
    with urllib.request.urlopen(url) as response:
        path.write_bytes(response.read())
    out = Path(workdir) / f"job{job['id']}.certification.json"
    subprocess.run(
        [
            args.bin, "calibrate", "--checkpoint", str(path),
            "--episodes", str(job["config"]["certify_episodes"]),
            "--test-episodes", str(args.test_episodes),
            "--seed", str(job["config"]["seed"]), "--out", str(out), "--json",
        ],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return scores(json.loads(out.read_text())["test"])


def study(args, spec, workdir):
    env_id, algorithm, train_seed, alpha, check_seed = spec
    job = gymcheck.train(args, env_id, algorithm, train_seed)
    real = gymcheck.check(args, job, alpha, check_seed, scores=True)
    q_hat = real["q_hat"]
    own = np.asarray(ours(args, job, workdir))
    theirs = np.asarray(real["scores"])
    covered_own = int((own <= q_hat).sum())
    covered_real = int((theirs <= q_hat).sum())
    p_own, p_real = covered_own / len(own), covered_real / len(theirs)
    pooled = (covered_own + covered_real) / (len(own) + len(theirs))
    se_diff = math.sqrt(pooled * (1 - pooled) * (1 / len(own) + 1 / len(theirs)))
    ks = stats.ks_2samp(theirs, own)
    n = job["config"]["certify_episodes"]
    return {
        "job": job["id"],
        "env": env_id,
        "algorithm": algorithm,
        "train_seed": train_seed,
        "alpha": alpha,
        "check_seed": check_seed,
        "q_hat": q_hat,
        "calibration_episodes": n,
        "real_episodes": len(theirs),
        "real_coverage": p_real,
        "real_coverage_ci": clopper_pearson(covered_real, len(theirs)),
        "our_episodes": len(own),
        "our_coverage": p_own,
        "our_coverage_ci": clopper_pearson(covered_own, len(own)),
        "z_real_minus_ours": (p_real - p_own) / se_diff if se_diff > 0 else 0.0,
        # How far the calibration draw put this q-hat from the target, in the spread that the
        # coverage given one calibration has (Beta(k, n + 1 - k)).
        "calibration_z": (p_own - (1 - alpha)) / math.sqrt(alpha * (1 - alpha) / n),
        "ks_statistic": float(ks.statistic),
        "ks_p": float(ks.pvalue),
    }


def markdown(rows):
    lines = [
        "| env | algorithm | train seed | alpha | q-hat | coverage on the real Gymnasium | "
        "coverage on our env | z (real - ours) | our coverage - target, in calibration SEs | "
        "KS statistic | KS p |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['algorithm']} | {r['train_seed']} | {r['alpha']} | "
            f"{r['q_hat']:.4g} | {r['real_coverage']:.4f} [{r['real_coverage_ci'][0]:.4f}, "
            f"{r['real_coverage_ci'][1]:.4f}] ({r['real_episodes']}) | {r['our_coverage']:.4f} "
            f"[{r['our_coverage_ci'][0]:.4f}, {r['our_coverage_ci'][1]:.4f}] "
            f"({r['our_episodes']}) | {r['z_real_minus_ours']:+.2f} | "
            f"{r['calibration_z']:+.2f} | {r['ks_statistic']:.4f} | {r['ks_p']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def parse_job(text):
    env_id, algorithm, train_seed, alpha, check_seed = text.split(",")
    return env_id, algorithm, int(train_seed), float(alpha), int(check_seed)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server", default="http://127.0.0.1:8080")
    parser.add_argument("--token", default=None)
    parser.add_argument("--bin", required=True, help="the cp-ppo binary, for `calibrate`")
    parser.add_argument("--job", action="append", type=parse_job, required=True,
                        metavar="ENV,ALGORITHM,TRAIN_SEED,ALPHA,CHECK_SEED")
    parser.add_argument("--episodes", type=int, default=4000, help="real-env episodes per job")
    parser.add_argument("--test-episodes", type=int, default=8000,
                        help="our env's test episodes per job")
    parser.add_argument("--markdown", help="also write the table to this file")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        for spec in args.job:
            row = study(args, spec, workdir)
            print(json.dumps(row), flush=True)
            rows.append(row)
    table = markdown(rows)
    print(table)
    if args.markdown:
        Path(args.markdown).write_text(table)


if __name__ == "__main__":
    main()
