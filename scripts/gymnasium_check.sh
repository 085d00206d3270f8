#!/usr/bin/env bash
# CI's run of scripts/check_gymnasium_coverage.py: a fresh `cp-ppo serve` on a free port and a
# temporary database, short CartPole and Pendulum jobs (PPO and CP-PPO) at fixed seeds, and the
# check that each certified interval covers the real Gymnasium's return-to-go within three
# binomial standard errors of 1 - alpha; then the same for Gymnasium's Pendulum-v1 served by
# the env server (python -m cp_ppo_client.env_server), a remote env. (The committed numbers in docs/RESULTS.md come from
# full-length jobs at random seeds and alphas.)
#
#   CP_PPO_BIN      the binary under test;  CP_PPO_PY_VENV  a venv with gymnasium and numpy
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
dir="$(mktemp -d)"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"$CP_PPO_BIN" serve --addr "127.0.0.1:$port" --database "sqlite://$dir/check.db" --workers 2 \
    > "$dir/server.log" 2>&1 &
server=$!
trap 'kill "$server" 2> /dev/null; wait "$server" 2> /dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do
    curl -sf "http://127.0.0.1:$port/health" > /dev/null && break
    sleep 0.1
done
"$CP_PPO_PY_VENV/bin/python" "$repo/scripts/check_gymnasium_coverage.py" \
    --server "http://127.0.0.1:$port" --envs CartPole-v1,Pendulum-v1 --total-steps 20480 \
    --episodes 300 --seed 1 && \
"$CP_PPO_PY_VENV/bin/python" "$repo/scripts/check_gymnasium_coverage.py" \
    --server "http://127.0.0.1:$port" --remote-envs Pendulum-v1 --algorithms cp-ppo \
    --total-steps 20480 --episodes 300 --seed 1
