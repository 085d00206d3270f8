#!/usr/bin/env bash
# Learning-results cross-check: Stable-Baselines3 PPO on the Table 2 presets, evaluated with our protocol (not CI).
# Usage: benches/sb3_learning.sh [--seeds "0 1 2 3 4"] [--envs "CartPole-v1 Pendulum-v1 Acrobot-v1"]
#        [--out DIR] [--summary-only]
# Writes DIR (default results/sb3)/runs.jsonl, one line per run, its curve in DIR/curves/<id>.jsonl, and
# DIR/summary.md + DIR/summary.json (per env: mean ± sample std over seeds). Runs already in runs.jsonl are
# skipped, so an interrupted sweep resumes. SB3 venv: ${SB3_VENV:-/work/venv-sb3} (benches/sb3_compare.sh --setup-only).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${SB3_VENV:-/work/venv-sb3}"
PY="$VENV/bin/python"
SEEDS="0 1 2 3 4"
ENVS="CartPole-v1 Pendulum-v1 Acrobot-v1"
OUT="$ROOT/results/sb3"
SUMMARY_ONLY=0

while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) SEEDS="$2"; shift 2 ;;
    --envs) ENVS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --summary-only) SUMMARY_ONLY=1; shift ;;
    -h|--help) sed -n '2,7p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1" >&2; exit 2 ;;
  esac
done

if ! [ -x "$PY" ] || ! "$PY" -c 'import stable_baselines3, gymnasium, threadpoolctl' 2>/dev/null; then
  echo "no usable SB3 venv at $VENV: create it with benches/sb3_compare.sh --setup-only" >&2
  exit 1
fi

RUNS="$OUT/runs.jsonl"
mkdir -p "$OUT/curves"
touch "$RUNS"

# One core, like the speed comparison (core 1 here, so it can share the machine with a build on core 0).
PIN=()
command -v taskset >/dev/null && PIN=(taskset -c 1)

if [ "$SUMMARY_ONLY" = 0 ]; then
  n_runs=0
  for env_id in $ENVS; do for seed in $SEEDS; do n_runs=$((n_runs + 1)); done; done
  i=0
  sweep_start=$SECONDS
  for env_id in $ENVS; do
    for seed in $SEEDS; do
      i=$((i + 1))
      id="$env_id.sb3-ppo.s$seed"
      if grep -qF "\"id\":\"$id\"" "$RUNS"; then
        echo "run $i/$n_runs $id: already in $RUNS, skipped" >&2
        continue
      fi
      echo "run $i/$n_runs $id ..." >&2
      # The OPENBLAS_* overrides set on some machines slow a current numpy: dropped, as in sb3_compare.sh.
      env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "${PIN[@]}" \
        "$PY" "$ROOT/benches/sb3_learning.py" --env "$env_id" --seed "$seed" \
        --out "$RUNS" --curves-dir "$OUT/curves" > /dev/null
      line="$(grep -F "\"id\":\"$id\"" "$RUNS" | tail -n 1)"
      "$PY" - "$i/$n_runs" "$line" <<'PROGRESS'
import json, sys
r = json.loads(sys.argv[2])
print(f"run {sys.argv[1]} {r['id']}: final_reward {r['final_reward']:.1f} ± {r['final_reward_std']:.1f}, "
      f"last3 {r['final_reward_last3']:.1f}, {r['total_steps']} steps, {r['wall_seconds']:.0f} s", file=sys.stderr)
PROGRESS
    done
  done
  echo "sweep: $((SECONDS - sweep_start)) s" >&2
fi

# summary.md and summary.json from runs.jsonl; beside them our PPO's seeds from results/table3, when there.
"$PY" - "$RUNS" "$OUT" "$ROOT/results/table3/runs.jsonl" "$SEEDS" "$ENVS" <<'EOF'
import json, os, statistics, sys

runs_path, out, ours_path, seeds, envs = sys.argv[1:6]
seeds, envs = [int(s) for s in seeds.split()], envs.split()
runs = [json.loads(line) for line in open(runs_path) if line.strip()]
# Our PPO runs of the same env and seed: final reward, and the mean of the last 3 evaluations
# from its curve (the points that carry eval_reward_mean).
ours = {}
if os.path.exists(ours_path):
    for line in open(ours_path):
        r = json.loads(line)
        if r.get("variant") != "ppo":
            continue
        curve = os.path.join(os.path.dirname(ours_path), "curves", r["id"] + ".jsonl")
        evals = []
        if os.path.exists(curve):
            evals = [p["eval_reward_mean"] for p in map(json.loads, open(curve))
                     if p.get("eval_reward_mean") is not None]
        ours[r["env"], r["seed"]] = {"final_reward": r["final_reward"],
                                     "final_reward_last3": statistics.mean(evals[-3:]) if evals else None}

def stats(values):
    return {"mean": statistics.mean(values),
            "std": statistics.stdev(values) if len(values) > 1 else 0.0, "n": len(values)}

def fmt(s):
    if s is None:
        return "n/a"
    return f"{s['mean']:.1f} ± {s['std']:.1f}" if s["n"] > 1 else f"{s['mean']:.1f}"

def num(x):
    return "n/a" if x is None else f"{x:.1f}"

summary, md_rows, seed_rows = {}, [], []
versions = set()
for env in envs:
    rs = sorted((r for r in runs if r["env"] == env and r["seed"] in seeds), key=lambda r: r["seed"])
    if not rs:
        continue
    versions |= {(r["sb3_version"], r["torch_version"], r["gymnasium_version"]) for r in rs}
    o = [ours.get((env, r["seed"])) for r in rs]
    entry = {
        "seeds": [r["seed"] for r in rs],
        "total_steps": sorted({r["total_steps"] for r in rs}),
        "final_reward": stats([r["final_reward"] for r in rs]),
        "final_reward_last3": stats([r["final_reward_last3"] for r in rs]),
        "per_seed": {str(r["seed"]): {"final_reward": r["final_reward"],
                                      "final_reward_std": r["final_reward_std"],
                                      "final_reward_last3": r["final_reward_last3"],
                                      "wall_seconds": r["wall_seconds"]} for r in rs},
        "wall_seconds_total": sum(r["wall_seconds"] for r in rs),
        "ours_ppo_final_reward": None,
        "ours_ppo_final_reward_last3": None,
    }
    # Ours beside only when every seed has its twin, so both sides average the same seeds.
    if all(o):
        entry["ours_ppo_final_reward"] = stats([x["final_reward"] for x in o])
        if all(x["final_reward_last3"] is not None for x in o):
            entry["ours_ppo_final_reward_last3"] = stats([x["final_reward_last3"] for x in o])
    summary[env] = entry
    md_rows.append(f"| {env} | {fmt(entry['final_reward'])} | {fmt(entry['final_reward_last3'])} | "
                   f"{fmt(entry['ours_ppo_final_reward'])} | {fmt(entry['ours_ppo_final_reward_last3'])} | "
                   f"{len(rs)} | {'/'.join(map(str, entry['total_steps']))} |")
    for r, our in zip(rs, o):
        seed_rows.append(f"| {env} | {r['seed']} | {r['final_reward']:.1f} ± {r['final_reward_std']:.1f} | "
                         f"{r['final_reward_last3']:.1f} | {num(our and our['final_reward'])} | "
                         f"{num(our and our['final_reward_last3'])} |")

version_text = "; ".join(f"stable-baselines3 {s}, torch {t}, gymnasium {g}" for s, t, g in sorted(versions))
total_wall = sum(e["wall_seconds_total"] for e in summary.values())
with open(os.path.join(out, "summary.json"), "w") as f:
    json.dump({"versions": version_text, "wall_seconds_total": total_wall, "envs": summary}, f, indent=1)
    f.write("\n")
seed_list = " ".join(map(str, seeds))
md = f"""# Stable-Baselines3 PPO on the Table 2 presets, evaluated with our protocol

Generated by `benches/sb3_learning.sh` from {sum(len(e['seeds']) for e in summary.values())} run(s) in `runs.jsonl` \
(curves in `curves/<id>.jsonl`, per-env numbers in `summary.json`).
Reproduce: `benches/sb3_compare.sh --setup-only && benches/sb3_learning.sh --seeds "{seed_list}" --envs "{' '.join(envs)}"`
(delete `runs.jsonl` first to rerun; otherwise finished runs are skipped).

Versions: {version_text}. One core (`taskset -c 1`), torch and BLAS at one thread, device cpu.
Wall time, sum over runs: {total_wall:.0f} s.

| Environment | SB3 final reward | SB3 last3 | ours PPO final reward | ours PPO last3 | seeds | steps |
| --- | --- | --- | --- | --- | --- | --- |
""" + "\n".join(md_rows) + """

Per seed (final reward ± its std over the 10 episodes; last3: mean of the last 3 evaluations' means):

| Environment | seed | SB3 final reward | SB3 last3 | ours PPO final reward | ours PPO last3 |
| --- | --- | --- | --- | --- | --- |
""" + "\n".join(seed_rows) + """

Notes:
- mean ± std over seeds, std the sample standard deviation (n - 1). last3: the mean of the last 3 evaluations' means.
- ours PPO: `results/table3/runs.jsonl` (and its curves) as it stood when this summary was written, variant ppo,
  the same seeds; n/a when absent. Regenerate with `benches/sb3_learning.sh --summary-only` after table3 changes.
- Protocol as our trainer (paper 5.1): 20 evaluations, one after each PPO update that crosses a multiple of
  total_steps // 20 and one after the last update; each 10 episodes of the deterministic policy on a separate
  `gymnasium.make(env)` (default TimeLimit), episode i reset with 1000000 + seed * 2^20 + i (each seed its own block), undiscounted return.
  Final reward: the last evaluation's mean.
- SB3 model: `benches/sb3_ppo.py` `make_model` (Table 2 preset, clip 0.2, vf_coef 0.5, max_grad_norm 0.5,
  normalized advantages, separate 64x64 Tanh actor and critic); training envs `make_vec_env(env, n_envs, seed)`.
- Same seed numbers as ours, not the same random streams: the two implementations draw differently, so
  only the distributions over seeds compare.
"""
with open(os.path.join(out, "summary.md"), "w") as f:
    f.write(md)
print(md)
EOF
