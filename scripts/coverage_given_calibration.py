#!/usr/bin/env python3
"""Is a certified run's measured coverage the calibration draw's luck, its test episodes' luck,
or a fault? For each training seed: trains the preset run (`cp-ppo train`), then certifies its
final checkpoint with many calibration draws, each read on many test episodes.

Per run it prints the coverage given the run's own calibration (seeded like the run, as
`reproduce certified` certifies it) over --test-episodes test episodes, and its distance from
1 - alpha in the spread that the coverage given one calibration has (Beta(k, n + 1 - k), about
sqrt(alpha (1 - alpha) / n)); the coverage of the run's first --block test episodes (the ones
`reproduce certified` measures) and its distance from the coverage given that calibration in
binomial SEs; where that block ranks among the --test-episodes / --block blocks of the same
calibration; and over --draws fresh calibration seeds the mean coverage (marginal over the
calibration draw: at least 1 - alpha by the guarantee), the spread of the coverage across
draws beside the Beta spread, and the mean rank of the first block (if test episodes were not
exchangeable the first block would rank apart).

    scripts/coverage_given_calibration.py --bin target/release/cp-ppo --env Pendulum-v1 \\
        --algorithm ppo --seeds 0,1,2 --alpha 0.1

Standard library only.
"""

import argparse
import json
import math
import statistics
import subprocess
import tempfile
from pathlib import Path


def scores(states):
    def score(s):
        if s["value"] is None or s["target"] is None or s["sigma"] is None:
            return math.inf
        return abs(s["target"] - s["value"]) / max(s["sigma"], 1e-6)

    return [score(s) for s in states]


def certify(args, checkpoint, seed, out):
    """The covered flags of the test states of one certification, at args.alpha."""
    subprocess.run(
        [
            args.bin, "calibrate", "--checkpoint", str(checkpoint),
            "--episodes", str(args.episodes), "--test-episodes", str(args.test_episodes),
            "--seed", str(seed), "--policy", args.policy, "--out", str(out), "--json",
        ],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    certification = json.loads(Path(out).read_text())
    calibration = sorted(scores(certification["calibration"]))
    n = len(calibration)
    k = math.ceil((1 - args.alpha) * (n + 1))
    q = calibration[k - 1] if k <= n else math.inf
    return [s <= q for s in scores(certification["test"])]


def blocks(covered, size):
    return [sum(covered[i : i + size]) / size for i in range(0, len(covered) - size + 1, size)]


def rank_of_first(values):
    """The first value's rank among all (0 = lowest), ties at their mean rank."""
    below = sum(v < values[0] for v in values)
    ties = sum(v == values[0] for v in values) - 1
    return below + ties / 2


def study(args, seed, workdir):
    run = Path(workdir) / f"run{seed}"
    subprocess.run(
        [args.bin, "train", "--env", args.env, "--algo", args.algorithm, "--seed", str(seed),
         "--out", str(run), "--json"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    checkpoint = run / "checkpoint.cppo"
    out = Path(workdir) / "certification.json"
    target = 1 - args.alpha
    beta_sd = math.sqrt(args.alpha * (1 - args.alpha) / args.episodes)
    block_se = math.sqrt(args.alpha * (1 - args.alpha) / args.block)
    own = certify(args, checkpoint, seed, out)
    own_coverage = sum(own) / len(own)
    own_blocks = blocks(own, args.block)
    draws, first_ranks = [], []
    for draw in range(args.draws):
        covered = certify(args, checkpoint, args.first_draw_seed + draw, out)
        draws.append(sum(covered) / len(covered))
        first_ranks.append(rank_of_first(blocks(covered, args.block)))
    return {
        "env": args.env,
        "algorithm": args.algorithm,
        "policy": args.policy,
        "seed": seed,
        "alpha": args.alpha,
        "own_coverage": own_coverage,
        "own_calibration_z": (own_coverage - target) / beta_sd,
        "first_block": own_blocks[0],
        "first_block_z": (own_blocks[0] - own_coverage) / block_se,
        "first_block_rank": rank_of_first(own_blocks),
        "blocks": len(own_blocks),
        "draws": len(draws),
        "marginal_coverage": statistics.mean(draws),
        "marginal_coverage_se": statistics.stdev(draws) / math.sqrt(len(draws)),
        "spread_across_draws": statistics.stdev(draws),
        "beta_spread": beta_sd,
        "first_block_mean_rank": statistics.mean(first_ranks),
        "first_block_mean_rank_se": statistics.stdev(first_ranks) / math.sqrt(len(first_ranks)),
    }


def markdown(rows, args):
    lines = [
        f"| seed | coverage given its calibration ({args.test_episodes} test episodes) | "
        f"in calibration SEs | its first {args.block} test episodes | in binomial SEs | "
        f"their rank among the {rows[0]['blocks']} blocks | mean coverage over "
        f"{rows[0]['draws']} other calibrations | spread across them (Beta spread) | "
        f"first block's mean rank (expected {(rows[0]['blocks'] - 1) / 2}) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['seed']} | {r['own_coverage']:.4f} | {r['own_calibration_z']:+.2f} | "
            f"{r['first_block']:.3f} | {r['first_block_z']:+.2f} | {r['first_block_rank']:.0f} | "
            f"{r['marginal_coverage']:.4f} ± {r['marginal_coverage_se']:.4f} | "
            f"{r['spread_across_draws']:.4f} ({r['beta_spread']:.4f}) | "
            f"{r['first_block_mean_rank']:.1f} ± {r['first_block_mean_rank_se']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", required=True, help="the cp-ppo binary")
    parser.add_argument("--env", required=True)
    parser.add_argument("--algorithm", default="ppo")
    parser.add_argument("--seeds", default="0,1,2", help="training seeds, comma-separated")
    parser.add_argument("--alpha", type=float, default=0.1)
    parser.add_argument("--policy", default="sampled", help="the policy certified: sampled or greedy")
    parser.add_argument("--episodes", type=int, default=1000, help="calibration episodes")
    parser.add_argument("--test-episodes", type=int, default=20000)
    parser.add_argument("--block", type=int, default=500, help="the run's own test episodes")
    parser.add_argument("--draws", type=int, default=20, help="fresh calibration draws per run")
    parser.add_argument("--first-draw-seed", type=int, default=100)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        for seed in (int(s) for s in args.seeds.split(",")):
            row = study(args, seed, workdir)
            print(json.dumps(row), flush=True)
            rows.append(row)
    print(markdown(rows, args))


if __name__ == "__main__":
    main()
