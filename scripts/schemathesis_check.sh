#!/usr/bin/env bash
# Schemathesis over openapi/openapi.json against a real `cp-ppo serve`: the document must say
# what the server does. Its checks: no 5xx (not_a_server_error), every status documented
# (status_code_conformance), every content type documented (content_type_conformance), and
# requests outside the schema refused with a 4xx (negative_data_rejection).
#
# A server with a worker trains one short job first, so that the routes of a job, its
# checkpoints, calibrations and /predict reach their logic instead of a 404; then an API-only
# server (--workers 0) on the same database takes the fuzzing, so that the jobs schemathesis
# posts stay queued instead of training.
#
#   CP_PPO_BIN      the binary under test;  CP_PPO_PY_VENV  a venv with schemathesis
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
dir="$(mktemp -d)"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
base="http://127.0.0.1:$port"
server=""
stop_server() {
    if [ -n "$server" ]; then
        kill "$server" 2> /dev/null || true
        wait "$server" 2> /dev/null || true
        server=""
    fi
}
trap 'stop_server; rm -rf "$dir"' EXIT

serve() {
    "$CP_PPO_BIN" serve --addr "127.0.0.1:$port" --database "sqlite://$dir/fuzz.db" --workers "$1" \
        >> "$dir/server.log" 2>&1 &
    server=$!
    for _ in $(seq 100); do
        curl -sf "$base/health" > /dev/null && return 0
        sleep 0.1
    done
    echo "the server did not come up" >&2
    return 1
}

serve 1
curl -sf -X POST "$base/jobs" -H 'content-type: application/json' \
    -d '{"env": "CartPole-v1", "total_steps": 2048, "n_steps": 256, "n_epochs": 1,
         "n_evaluations": 2, "eval_episodes": 2, "certify_episodes": 50,
         "certify_test_episodes": 20}' > /dev/null
for _ in $(seq 600); do
    status="$(curl -sf "$base/jobs/1" | python3 -c 'import json, sys; print(json.load(sys.stdin)["status"])')"
    [ "$status" = succeeded ] && break
    sleep 0.1
done
[ "$status" = succeeded ] || { echo "the fixture job ended $status" >&2; exit 1; }
stop_server

serve 0
# Path parameters pinned to the fixture job (1) and its final checkpoint (2).
printf '[parameters]\nid = 1\nn = 2\n' > "$dir/schemathesis.toml"
cd "$dir"
"$CP_PPO_PY_VENV/bin/schemathesis" run "$repo/openapi/openapi.json" --url "$base" \
    --checks not_a_server_error,status_code_conformance,content_type_conformance,negative_data_rejection \
    --max-examples 50 --seed 1 --no-color
