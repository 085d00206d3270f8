#!/usr/bin/env bash
# Training throughput of our PPO against Stable-Baselines3's PPO, same configs, same run (not CI).
# Usage: benches/sb3_compare.sh [--steps N] [--reps R] [--seed S] [--algo ppo|cp-ppo|ppo,cp-ppo]
#        [--envs "CartPole-v1 Pendulum-v1"] [--setup-only]
# Needs target/release/cp-ppo built beforehand (or CP_PPO_BIN); the SB3 venv lives in ${SB3_VENV:-/work/venv-sb3}
# and is created on first use. Prints median training env steps/s (evaluation excluded) per env and ours/SB3.
# Take final numbers on a quiet machine: both sides are pinned to core 0, so any other load skews them.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${SB3_VENV:-/work/venv-sb3}"
BIN="${CP_PPO_BIN:-$ROOT/target/release/cp-ppo}"
STEPS=50000
REPS=3
SEED=0
ALGOS="ppo"
ENVS="CartPole-v1 Pendulum-v1"
SETUP_ONLY=0

while [ $# -gt 0 ]; do
  case "$1" in
    --steps) STEPS="$2"; shift 2 ;;
    --reps) REPS="$2"; shift 2 ;;
    --seed) SEED="$2"; shift 2 ;;
    --algo) ALGOS="${2//,/ }"; shift 2 ;;
    --envs) ENVS="$2"; shift 2 ;;
    --setup-only) SETUP_ONLY=1; shift ;;
    -h|--help) sed -n '2,7p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1" >&2; exit 2 ;;
  esac
done
for algo in $ALGOS; do
  case "$algo" in ppo|cp-ppo) ;; *) echo "--algo takes ppo and/or cp-ppo, not $algo" >&2; exit 2 ;; esac
done

# The venv is checked by importing, not by its folder existing, so an interrupted install is resumed.
# Torch: the default index serves no CPU-only x86_64 wheel (its torch pulls the CUDA libraries), so
# this takes the default wheel, which runs on CPU all the same; sb3_ppo.py forces device="cpu".
PY="$VENV/bin/python"
if ! [ -x "$PY" ] || ! "$PY" -c 'import stable_baselines3, gymnasium, threadpoolctl' 2>/dev/null; then
  echo "setting up $VENV" >&2
  python3 -m venv "$VENV"
  "$PY" -m pip install --quiet --upgrade pip
  "$PY" -m pip install --quiet stable-baselines3 gymnasium threadpoolctl
fi
"$PY" -c 'import stable_baselines3 as s, torch as t, gymnasium as g; print(f"sb3 {s.__version__}, torch {t.__version__}, gymnasium {g.__version__}")' >&2
[ "$SETUP_ONLY" = 1 ] && exit 0

if ! [ -x "$BIN" ]; then
  echo "$BIN not found: build it first with cargo build --release (this script never builds)" >&2
  exit 1
fi

# One core for both sides, so the ratio compares implementations rather than parallelism.
PIN=()
command -v taskset >/dev/null && PIN=(taskset -c 0)

OUT="$(mktemp -d "${TMPDIR:-/tmp}/sb3-compare.XXXXXX")"
RESULTS="$OUT/results.tsv"
: > "$RESULTS"

# Appends "env<TAB>side<TAB>steps_per_second" from the last JSON line of a run's log.
record() {
  local env_id="$1" side="$2" log="$3"
  local sps
  sps="$(tail -n 1 "$log" | "$PY" -c 'import json, sys; print(json.load(sys.stdin)["steps_per_second"])')"
  printf '%s\t%s\t%s\n' "$env_id" "$side" "$sps" >> "$RESULTS"
  echo "  $side: $sps steps/s" >&2
}

# Interleaved (ours, SB3, ours, SB3, ...) so a drift in machine load hits both sides alike.
for rep in $(seq 1 "$REPS"); do
  for env_id in $ENVS; do
    echo "rep $rep/$REPS $env_id" >&2
    for algo in $ALGOS; do
      log="$OUT/ours-$algo-$env_id-$rep.jsonl"
      "${PIN[@]}" "$BIN" train --env "$env_id" --algo "$algo" --seed "$SEED" --total-steps "$STEPS" --json > "$log"
      record "$env_id" "ours-$algo" "$log"
    done
    log="$OUT/sb3-$env_id-$rep.jsonl"
    # The OPENBLAS_* overrides set on some machines slow a current numpy: dropped for SB3's command only.
    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "${PIN[@]}" \
      "$PY" "$ROOT/benches/sb3_ppo.py" --env "$env_id" --seed "$SEED" --total-steps "$STEPS" > "$log"
    record "$env_id" sb3 "$log"
  done
done

echo "raw logs: $OUT" >&2
"$PY" - "$RESULTS" "$ALGOS" "$STEPS" "$REPS" <<'EOF'
import statistics, sys
from collections import defaultdict

path, algos, steps, reps = sys.argv[1], sys.argv[2].split(), sys.argv[3], sys.argv[4]
runs = defaultdict(list)
envs = []
for line in open(path):
    env, side, sps = line.rstrip("\n").split("\t")
    runs[env, side].append(float(sps))
    if env not in envs:
        envs.append(env)

print(f"median of {reps} runs, {steps} steps, one core; SB3 runs PPO in every row")
print(f"{'env':<14} {'ours':<7} {'ours steps/s':>13} {'SB3 steps/s':>12} {'ours/SB3':>9}")
for env in envs:
    sb3 = statistics.median(runs[env, "sb3"])
    for algo in algos:
        ours = statistics.median(runs[env, f"ours-{algo}"])
        print(f"{env:<14} {algo:<7} {ours:>13.0f} {sb3:>12.0f} {ours / sb3:>9.2f}")
EOF
