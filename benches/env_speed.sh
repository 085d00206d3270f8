#!/usr/bin/env bash
# Env steps per second, ours (cargo bench --bench envs) against Gymnasium's
# (benches/gym_env_speed.py), measured in the same run with the same protocol, and their ratio.
#   benches/env_speed.sh [STEPS]       (default 50000 steps per env)
# GYM_PYTHON: a Python with gymnasium[box2d] (default /work/venv-gym/bin/python; set one up with
# `python3 -m venv V && V/bin/pip install "gymnasium[box2d]==1.4.0"`).
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
steps="${1:-50000}"
python="${GYM_PYTHON:-/work/venv-gym/bin/python}"
ours="$(mktemp)"
theirs="$(mktemp)"
trap 'rm -f "$ours" "$theirs"' EXIT
(cd "$repo" && cargo bench --quiet --bench envs -- "$steps") > "$ours"
"$python" "$repo/benches/gym_env_speed.py" "$steps" > "$theirs"
python3 - "$ours" "$theirs" <<'PY'
import json, sys
load = lambda p: {r["env"]: r["steps_per_second"] for r in map(json.loads, open(p))}
ours, theirs = load(sys.argv[1]), load(sys.argv[2])
print(f"{'env':<18} {'cp-ppo steps/s':>15} {'Gymnasium':>12} {'ratio':>8}")
for env, rate in ours.items():
    gym = theirs.get(env)
    ratio = f"{rate / gym:7.1f}x" if gym else "    n/a"
    print(f"{env:<18} {rate:>15,.0f} {gym or float('nan'):>12,.0f} {ratio}")
PY
