#!/usr/bin/env bash
# Throughput and latency of POST /predict (single-state requests), with idle workers and while
# every worker trains, and of GET /jobs/{id} while every worker trains, against a real `cp-ppo serve` on loopback, measured with wrk.
#
#   benches/predict_load.sh [SECONDS] [CONNECTIONS]     (defaults: 10 s, 16 connections)
#
# Needs wrk (`apt-get install wrk`) and a release build (`cargo build --release`).
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-10}"
conns="${2:-16}"
bin="${CP_PPO_BIN:-target/release/cp-ppo}"
command -v wrk >/dev/null || { echo "wrk is missing: apt-get install wrk" >&2; exit 1; }
[ -x "$bin" ] || { echo "$bin is missing: cargo build --release" >&2; exit 1; }

dir="$(mktemp -d)"
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
base="http://127.0.0.1:$port"
"$bin" serve --addr "127.0.0.1:$port" --database "sqlite://$dir/bench.db" --workers 2 >"$dir/server.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; rm -rf "$dir"' EXIT
until curl -sf "$base/health" >/dev/null; do sleep 0.1; done

post() { curl -sf -X POST "$base/jobs" -H 'content-type: application/json' -d "$1"; }
# A short job gives the model to predict with; two long ones keep both workers busy meanwhile.
id=$(post '{"env": "CartPole-v1", "total_steps": 4096, "n_evaluations": 1}' | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
until curl -sf "$base/jobs/$id" | grep -q '"status":"succeeded"'; do sleep 0.2; done
cat >"$dir/predict.lua" <<LUA
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '{"job_id": $id, "states": [[0.01, -0.02, 0.03, 0.04]]}'
LUA
echo "== POST /predict, 1 state per request, $conns connections, workers idle"
wrk -t2 -c"$conns" -d"${secs}s" --latency -s "$dir/predict.lua" "$base/predict"

post '{"env": "CartPole-v1", "total_steps": 50000000}' >/dev/null
post '{"env": "Pendulum-v1", "total_steps": 50000000}' >/dev/null
sleep 1
echo "== POST /predict, 1 state per request, $conns connections, both workers training"
wrk -t2 -c"$conns" -d"${secs}s" --latency -s "$dir/predict.lua" "$base/predict"
echo "== GET /jobs/$id while both workers train"
wrk -t2 -c"$conns" -d"${secs}s" --latency "$base/jobs/$id"
