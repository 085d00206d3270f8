#!/usr/bin/env bash
# Scale-out, measured on this machine against a throwaway PostgreSQL cluster (and SQLite beside
# it where both apply), with the real binary:
#   1. throughput: JOBS identical jobs through one API process (`serve --workers 0`) and 1, then
#      2, `cp-ppo worker` processes of one worker each: jobs per hour, and the ratio, beside
#      the ratio two plain `cp-ppo train` processes reach on this machine;
#   2. idle cost: the CPU an idle worker process takes (claim polling, reaper) over 30 s;
#   3. reads: POST /predict and GET /jobs/{id} requests/s and p99 with wrk, on SQLite and on
#      PostgreSQL, in the same run.
#
#   benches/scale_out.sh [JOBS] [SECONDS]     (defaults: 8 jobs, 10 s per wrk run)
#
# Needs a release build (`cargo build --release`), the PostgreSQL server (initdb, pg_ctl; as
# root it runs them as the `postgres` user) and wrk (`apt-get install wrk`).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="${1:-8}"
secs="${2:-10}"
bin="$(realpath "${CP_PPO_BIN:-${CARGO_TARGET_DIR:-target}/release/cp-ppo}")"
[ -x "$bin" ] || { echo "$bin is missing: cargo build --release" >&2; exit 1; }
command -v wrk > /dev/null || { echo "wrk is missing: apt-get install wrk" >&2; exit 1; }
pgbin="$(dirname "$(realpath "$(command -v initdb || ls /usr/lib/postgresql/*/bin/initdb | tail -1)")")"
owner=()
[ "$(id -u)" = 0 ] && owner=(runuser -u postgres --)
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

dir="$(mktemp -d)"
[ "$(id -u)" = 0 ] && chown postgres: "$dir"
pids=()
cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2> /dev/null || true; done
    (cd "$dir" && "${owner[@]}" "$pgbin/pg_ctl" -D "$dir/pg" stop -m fast > /dev/null 2>&1) || true
    rm -rf "$dir"
}
trap cleanup EXIT
pgport=$(free_port)
# From a folder the postgres user can enter: PostgreSQL's programs return to it.
(cd "$dir" && "${owner[@]}" "$pgbin/initdb" -D "$dir/pg" -U postgres --auth=trust --locale=C > /dev/null)
(cd "$dir" && "${owner[@]}" "$pgbin/pg_ctl" -D "$dir/pg" -l "$dir/pg.log" -w \
    -o "-p $pgport -k $dir -c listen_addresses=127.0.0.1" start > /dev/null)
new_database() {  # prints a fresh PostgreSQL database's URL (called in a subshell)
    local name="bench_$(date +%s%N)"
    "$pgbin/createdb" -h 127.0.0.1 -p "$pgport" -U postgres "$name"
    echo "postgres://postgres@127.0.0.1:$pgport/$name"
}

serve_api() {  # serve_api DB WORKERS: starts a server, prints its base URL
    local port
    port=$(free_port)
    RUST_LOG=warn "$bin" serve --addr "127.0.0.1:$port" --database "$1" --workers "$2" \
        > "$dir/serve-$port.log" 2>&1 &
    pids+=($!)
    until curl -sf "http://127.0.0.1:$port/health" > /dev/null; do sleep 0.1; done
    echo "http://127.0.0.1:$port"
}
post() { curl -sf -X POST "$1/jobs" -H 'content-type: application/json' -d "$2"; }
id_of() { python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])'; }
all_done() {  # all_done BASE: true once no job is queued or running
    curl -sf "$1/jobs?limit=200" | python3 -c '
import json, sys
jobs = json.load(sys.stdin)["jobs"]
sys.exit(0 if all(j["status"] in ("succeeded", "failed", "cancelled") for j in jobs) else 1)'
}

# --- 1. Throughput with 1 and 2 worker processes. ---
# CartPole, 160 updates of 512 steps (a few seconds each), no certification: training is
# what the workers share.
job='{"env": "CartPole-v1", "total_steps": 81920, "n_steps": 512, "certify_episodes": 0}'
declare -A per_hour
for workers in 1 2; do
    db=$(new_database)
    base=$(serve_api "$db" 0)
    started=()
    for _ in $(seq "$workers"); do
        RUST_LOG=warn "$bin" worker --database "$db" --workers 1 > /dev/null 2>&1 &
        pids+=($!)
        started+=($!)
    done
    t0=$(date +%s.%N)
    for _ in $(seq "$jobs"); do post "$base" "$job" > /dev/null; done
    until all_done "$base"; do sleep 0.2; done
    t1=$(date +%s.%N)
    failed=$(curl -sf "$base/jobs?limit=200" | python3 -c '
import json, sys; print(sum(j["status"] != "succeeded" for j in json.load(sys.stdin)["jobs"]))')
    spread=$(curl -sf "$base/jobs?limit=200" | python3 -c '
import json, sys, collections
print(dict(collections.Counter(j["worker"].split("/")[0] for j in json.load(sys.stdin)["jobs"])))')
    per_hour[$workers]=$(python3 -c "print(f'{$jobs / ($t1 - $t0) * 3600:.0f}')")
    printf '%d worker process(es): %d jobs in %.1f s = %s jobs/hour (%d not succeeded; per process %s)\n' \
        "$workers" "$jobs" "$(python3 -c "print($t1 - $t0)")" "${per_hour[$workers]}" "$failed" "$spread"
    for pid in "${started[@]}"; do kill "$pid"; done
done
python3 -c "print(f'throughput ratio, 2 processes / 1: {${per_hour[2]} / ${per_hour[1]}:.2f}')"
# The machine's own ceiling for two CPU-bound processes: the same training as the jobs, by the
# CLI, one alone and then two at once.
echo "$job" > "$dir/job.json"
train() { "$bin" train --config "$dir/job.json" --seed "$1" --json > /dev/null; }
t0=$(date +%s.%N); train 1; t1=$(date +%s.%N)
train 1 & train 2 & wait
t2=$(date +%s.%N)
python3 -c "print(f'reference, cp-ppo train: one alone {$t1 - $t0:.2f} s, two at once {$t2 - $t1:.2f} s: ratio {2 * ($t1 - $t0) / ($t2 - $t1):.2f}')"

# --- 2. What an idle worker process costs. ---
db=$(new_database)
RUST_LOG=warn "$bin" worker --database "$db" --workers 1 > /dev/null 2>&1 &
idle=$!
pids+=($idle)
sleep 3
ticks() { awk '{print $14 + $15}' "/proc/$idle/stat"; }
hz=$(getconf CLK_TCK)
before=$(ticks)
sleep 30
after=$(ticks)
python3 -c "print(f'idle worker process: {($after - $before) / $hz:.2f} CPU s in 30 s = {($after - $before) / $hz / 30 * 100:.2f}% of a core')"
kill $idle

# --- 3. Reads on SQLite and PostgreSQL. ---
for engine in sqlite postgres; do
    if [ "$engine" = sqlite ]; then db="sqlite://$dir/bench.db"; else db=$(new_database); fi
    base=$(serve_api "$db" 1)
    id=$(post "$base" '{"env": "CartPole-v1", "total_steps": 4096, "n_evaluations": 1, "certify_episodes": 0}' | id_of)
    until curl -sf "$base/jobs/$id" | grep -qE '"status":"(succeeded|failed)"'; do sleep 0.2; done
    curl -sf "$base/jobs/$id" | grep -q '"status":"succeeded"' || { echo "the model's job failed" >&2; exit 1; }
    cat > "$dir/predict.lua" << LUA
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '{"job_id": $id, "states": [[0.01, -0.02, 0.03, 0.04]]}'
LUA
    echo "== $engine: POST /predict, 1 state per request, 16 connections"
    wrk -t2 -c16 -d"${secs}s" --latency -s "$dir/predict.lua" "$base/predict" \
        | grep -E "Requests/sec|99%"
    echo "== $engine: GET /jobs/$id, 16 connections"
    wrk -t2 -c16 -d"${secs}s" --latency "$base/jobs/$id" | grep -E "Requests/sec|99%"
done
