#!/usr/bin/env bash
# POST /predict against its floor, with wrk on loopback against a real `cp-ppo serve` with a
# finished (certified) CartPole job, on SQLite and on PostgreSQL (a throwaway cluster), in one
# run. The floor is a route that does nothing: an unknown route's 404, through the same
# middleware (request log, body limit, origin and token checks). Per engine it prints:
#   - single-state /predict requests/s and p99, the floor's, and the two ratios
#     (goals: throughput >= 0.80 of the floor's, p99 <= 2x the floor's);
#   - the server's CPU time per request (user + system, from /proc) of each: where wrk and the
#     server share the cores, the part of the cost that is the server's own;
#   - a 1,000-state /predict: requests/s and states/s;
#   - /predict with an alpha that is not the job's (served from the certified scores).
#
#   benches/predict_load.sh [SECONDS] [CONNECTIONS] [ENGINES] [ROUNDS]
#       defaults: 4 s per wrk run, 32 connections, "sqlite postgres", 7 rounds
#
# wrk and the server share the machine's cores, and on a shared host one run's numbers move by
# tens of percent over tens of seconds: each engine alternates the floor and /predict ROUNDS
# times, and the ratios are taken within each round (the floor and /predict measured back to
# back) and reported as their median and range, with the medians of the rounds' numbers.
#
# Needs a release build (`cargo build --release`), wrk (`apt-get install wrk`) and, for
# PostgreSQL, its server (initdb, pg_ctl; as root they run as the `postgres` user).
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-4}"
conns="${2:-32}"
engines="${3:-sqlite postgres}"
rounds="${4:-7}"
bin="$(realpath "${CP_PPO_BIN:-${CARGO_TARGET_DIR:-target}/release/cp-ppo}")"
[ -x "$bin" ] || { echo "$bin is missing: cargo build --release" >&2; exit 1; }
command -v wrk > /dev/null || { echo "wrk is missing: apt-get install wrk" >&2; exit 1; }
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
owner=()
[ "$(id -u)" = 0 ] && owner=(runuser -u postgres --)

dir="$(mktemp -d)"
[ "$(id -u)" = 0 ] && chown postgres: "$dir"
pids=()
pgbin=""
cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2> /dev/null || true; done
    if [ -n "$pgbin" ]; then
        (cd "$dir" && "${owner[@]}" "$pgbin/pg_ctl" -D "$dir/pg" stop -m fast > /dev/null 2>&1) || true
    fi
    rm -rf "$dir"
}
trap cleanup EXIT

database_for() {  # database_for ENGINE: a fresh database's URL
    case "$1" in
        sqlite) echo "sqlite://$dir/bench.db" ;;
        postgres)
            pgbin="$(dirname "$(realpath "$(command -v initdb || ls /usr/lib/postgresql/*/bin/initdb | tail -1)")")"
            local pgport
            pgport=$(free_port)
            (cd "$dir" && "${owner[@]}" "$pgbin/initdb" -D "$dir/pg" -U postgres --auth=trust --locale=C > /dev/null)
            (cd "$dir" && "${owner[@]}" "$pgbin/pg_ctl" -D "$dir/pg" -l "$dir/pg.log" -w \
                -o "-p $pgport -k $dir -c listen_addresses=127.0.0.1" start > /dev/null)
            "$pgbin/createdb" -h 127.0.0.1 -p "$pgport" -U postgres bench
            echo "postgres://postgres@127.0.0.1:$pgport/bench"
            ;;
        *) echo "unknown engine $1 (sqlite or postgres)" >&2; exit 1 ;;
    esac
}

lua() {  # lua FILE BODY: a wrk script that POSTs BODY
    cat > "$1" << LUA
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '$2'
LUA
}

# The server's CPU ticks so far (user + system, /proc/PID/stat fields 14 and 15).
cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }

# measure NAME URL SCRIPT: one wrk run against the server SERVER_PID; prints
# "requests/s p99_ms non_2xx server_cpu_us_per_request"
measure() {
    local out before after
    before=$(cpu_ticks "$server_pid")
    out=$(wrk -t2 -c"$conns" -d"${secs}s" --latency -s "$3" "$2")
    after=$(cpu_ticks "$server_pid")
    echo "$out" > "$dir/wrk-$1.txt"
    python3 - "$dir/wrk-$1.txt" "$((after - before))" "$(getconf CLK_TCK)" << 'PY'
import re, sys
text = open(sys.argv[1]).read()
ticks, hz = int(sys.argv[2]), int(sys.argv[3])
rps = float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1))
requests = int(re.search(r"(\d+) requests in", text).group(1))
value, unit = re.search(r"99%\s+([\d.]+)(us|ms|s)", text).groups()
p99 = float(value) * {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit]
codes = re.search(r"Non-2xx or 3xx responses: (\d+)", text)
print(f"{rps} {p99} {codes.group(1) if codes else 0} {ticks / hz * 1e6 / max(requests, 1):.2f}")
PY
}

for engine in $engines; do
    db=$(database_for "$engine")
    port=$(free_port)
    base="http://127.0.0.1:$port"
    # The default log level, as a user runs it: every request is logged.
    "$bin" serve --addr "127.0.0.1:$port" --database "$db" --workers 1 > "$dir/serve-$engine.log" 2>&1 &
    server_pid=$!
    pids+=("$server_pid")
    until curl -sf "$base/health" > /dev/null; do sleep 0.1; done
    id=$(curl -sf -X POST "$base/jobs" -H 'content-type: application/json' \
        -d '{"env": "CartPole-v1", "total_steps": 4096, "n_evaluations": 1, "certify_episodes": 300, "certify_test_episodes": 200}' \
        | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
    until curl -sf "$base/jobs/$id" | grep -q '"status":"succeeded"'; do sleep 0.2; done
    state='[0.01, -0.02, 0.03, 0.04]'
    lua "$dir/one.lua" "{\"job_id\": $id, \"states\": [$state]}"
    lua "$dir/alpha.lua" "{\"job_id\": $id, \"states\": [$state], \"alpha\": 0.05}"
    lua "$dir/floor.lua" "{\"job_id\": $id, \"states\": [$state]}"
    lua "$dir/many.lua" "$(python3 -c "import json; print(json.dumps({'job_id': $id, 'states': [[0.01, -0.02, 0.03, 0.04]] * 1000}))")"
    # Warm both paths (the checkpoint decoded, the certification parsed) before measuring.
    curl -sf -X POST "$base/predict" -H 'content-type: application/json' \
        -d "{\"job_id\": $id, \"states\": [$state], \"alpha\": 0.05}" > /dev/null
    : > "$dir/rounds-$engine.txt"
    for round in $(seq "$rounds"); do
        # Either of the pair goes first, in turn: neither always gets the host's quieter half.
        order="floor one alpha"
        [ $((round % 2)) = 0 ] && order="one floor alpha"
        for what in $order; do
            url="$base/predict"
            [ "$what" = floor ] && url="$base/no-such-route"
            read -r rps p99 codes cpu < <(measure "$engine-$what-$round" "$url" "$dir/$what.lua")
            if [ "$what" != floor ] && [ "$codes" != 0 ]; then
                echo "non-2xx /predict answers: $codes" >&2
                exit 1
            fi
            echo "$what $rps $p99 $cpu" >> "$dir/rounds-$engine.txt"
        done
    done
    read -r many_rps many_p99 many_codes _ < <(measure "$engine-many" "$base/predict" "$dir/many.lua")
    [ "$many_codes" = 0 ] || { echo "non-2xx /predict answers: $many_codes" >&2; exit 1; }
    echo "rounds (what req/s p99_ms server_cpu_us): $(tr '\n' ';' < "$dir/rounds-$engine.txt")"
    python3 - "$engine" "$conns" "$dir/rounds-$engine.txt" "$many_rps" "$many_p99" << 'PY'
import statistics, sys
engine, conns, rounds_file = sys.argv[1:4]
many_rps, many_p99 = map(float, sys.argv[4:6])
rows = [line.split() for line in open(rounds_file)]
runs = {what: [(float(rps), float(p99), float(cpu)) for w, rps, p99, cpu in rows if w == what] for what in ("floor", "one", "alpha")}
median = lambda xs: statistics.median(xs)
def show(label, what):
    rps, p99, cpu = zip(*runs[what])
    print(f"{label}: {median(rps):9.0f} req/s  p99 {median(p99):6.2f} ms  server CPU {median(cpu):5.1f} us/request")
print(f"== {engine}, {conns} connections, medians of {len(runs['floor'])} rounds")
show("unknown route (404), the floor ", "floor")
show("/predict, 1 state              ", "one")
show("/predict, 1 state, alpha 0.05  ", "alpha")
print(f"/predict, 1000 states          : {many_rps:9.0f} req/s  p99 {many_p99:6.2f} ms  ({many_rps * 1000:.0f} states/s)")
# Within a round the floor and /predict ran back to back, under the same load of the host.
throughput = [one[0] / floor[0] for one, floor in zip(runs["one"], runs["floor"])]
tail = [one[1] / floor[1] for one, floor in zip(runs["one"], runs["floor"])]
ok = lambda good: "ok" if good else "MISSED"
t, p = median(throughput), median(tail)
print(f"throughput / floor: {t:.2f} [{min(throughput):.2f}, {max(throughput):.2f}] (goal >= 0.80: {ok(t >= 0.8)});"
      f" p99 / floor: {p:.2f} [{min(tail):.2f}, {max(tail):.2f}] (goal <= 2: {ok(p <= 2)})"
      "  (median of the rounds' ratios [range])")
cpu = [one[2] / floor[2] for one, floor in zip(runs["one"], runs["floor"])]
print(f"server CPU per request / floor's: {median(cpu):.2f} [{min(cpu):.2f}, {max(cpu):.2f}]")
PY
    kill "${pids[-1]}" 2> /dev/null || true
    wait "${pids[-1]}" 2> /dev/null || true
done
