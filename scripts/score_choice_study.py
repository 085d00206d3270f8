#!/usr/bin/env python3
"""Which conformal score serves the narrowest certified interval, per env: trains the preset
runs (`cp-ppo train`), certifies each final checkpoint with `cp-ppo calibrate --score auto`
(the first third of the calibration episodes fits the refit and chooses, the rest calibrate)
and prints, per run, the score chosen, the refit's a and b, each score's median width on the
held-out test episodes (each calibrated on the same episodes) and the served score's test
coverage at alpha = 0.1.

    scripts/score_choice_study.py --bin target/release/cp-ppo \\
        --runs Pendulum-v1:cp-ppo,Acrobot-v1:cp-ppo,CartPole-v1:cp-ppo --seeds 0,1,2

Standard library only.
"""

import argparse
import json
import subprocess
import tempfile
from pathlib import Path


def study(args, env, algorithm, seed, workdir):
    run = Path(workdir) / f"{env}.{algorithm}.{seed}"
    subprocess.run(
        [args.bin, "train", "--env", env, "--algo", algorithm, "--seed", str(seed),
         "--out", str(run), "--json"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    answer = subprocess.run(
        [args.bin, "calibrate", "--checkpoint", str(run / "checkpoint.cppo"),
         "--episodes", str(args.episodes), "--test-episodes", str(args.test_episodes),
         "--score", "auto", "--alpha", "0.1", "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    summary = json.loads(answer.stdout)
    report, level = summary["score"], summary["level"]
    widths = {k: report[f"{k}_width"] for k in ("sigma", "constant", "refit")}
    served = widths[report["chosen"]]
    return {
        "env": env, "algorithm": algorithm, "seed": seed, "chosen": report["chosen"],
        "scale": report.get("scale"), **{f"{k}_width": v for k, v in widths.items()},
        "served_over_best": served / min(v for v in widths.values() if v is not None),
        "coverage": level["test_coverage"], "coverage_low": level["test_coverage_low"],
        "coverage_high": level["test_coverage_high"],
    }


def markdown(rows):
    lines = [
        "| env | algorithm | seed | chosen | refit a, b | sigma width | constant width | "
        "refit width | served / narrowest | test coverage [95% CI] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        scale = r["scale"]
        ab = f"{scale['intercept']:.3g}, {scale['slope']:.3g}" if scale else "-"
        lines.append(
            f"| {r['env']} | {r['algorithm']} | {r['seed']} | {r['chosen']} | {ab} | "
            f"{r['sigma_width']:.4g} | {r['constant_width']:.4g} | {r['refit_width']:.4g} | "
            f"{r['served_over_best']:.3f} | {r['coverage']:.3f} [{r['coverage_low']:.3f}, "
            f"{r['coverage_high']:.3f}] |"
        )
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", required=True, help="the cp-ppo binary")
    parser.add_argument("--runs", default="Pendulum-v1:cp-ppo,Acrobot-v1:cp-ppo,CartPole-v1:cp-ppo")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--test-episodes", type=int, default=5000)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        for spec in args.runs.split(","):
            env, algorithm = spec.split(":")
            for seed in (int(s) for s in args.seeds.split(",")):
                row = study(args, env, algorithm, seed, workdir)
                print(json.dumps(row), flush=True)
                rows.append(row)
    print(markdown(rows))


if __name__ == "__main__":
    main()
